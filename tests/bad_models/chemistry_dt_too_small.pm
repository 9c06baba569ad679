// Wrong on purpose: a chemistry step so much smaller than dt that each step would take
// forever.
model chemistry_dt_too_small

time   { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { none }

species c1 { diffusivity = 1; reaction = -c1 + 1 }
numerics { chemistry_dt = 1e-300 }
