// Wrong on purpose: the chemistry steps every 30 steps but frames come every 10, so frames
// would show the chemistry of an earlier time.
model chemistry_dt_not_dividing_frames

time   { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { none }

species c1 { diffusivity = 1; reaction = -c1 + 1 }
numerics { chemistry_dt = 3e-3 }
