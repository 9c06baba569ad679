// Wrong on purpose: a no-break space (pasted from a PDF) between a number and the end of
// the line.
model invisible_character

time   { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
param K = 1 + 2
