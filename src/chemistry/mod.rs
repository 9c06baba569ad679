//! Chemistry on the grid (physics.md section 5): species fields, diffusion, advection,
//! reactions, boundaries, time schemes and the stability guard.
