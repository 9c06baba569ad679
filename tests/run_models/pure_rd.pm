// Reaction-diffusion without a tissue: a spot of u spreading and decaying.
model pure_rd
time   { dt = 1e-3; end = 0.2; frames = 10 }
domain { x = -2 .. 2; y = -1 .. 1; dx = 0.05; dy = 0.1 }
species u {
  diffusivity = 0.1
  anisotropy = 0.5
  initial = exp(-(x * x + y * y) / 0.1)
  reaction = -u
}
