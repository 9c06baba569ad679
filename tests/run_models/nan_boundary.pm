// A boundary value that is not a number at t = 0: log(0) = -inf on the west side.
model nan_boundary
time   { dt = 0.01; steps = 10; frames = 1 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 0.25 }
tissue { none }
species b { diffusivity = 1; boundary west = dirichlet(log(t)) }
