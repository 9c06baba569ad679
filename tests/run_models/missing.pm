model missing
time { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { load "no_such_file.off" }
