// A tissue "file" that is a device and never ends: refused, not read forever (tests/run.rs).
model device_tissue
time { dt = 1e-4; end = 0.001; frames = 1 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { load "/dev/zero" }
