//! The forces of one cell on its own vertices (physics.md section 2), each term in one place
//! and named as there. All are accelerations (per unit vertex mass). A term whose coefficient
//! is zero for the whole tissue is skipped.

use super::params::{CellInputs, MechParams};
use super::tissue::Tissue;

/// Which optional terms are on for this step (decided once per step, not per vertex).
#[derive(Debug, Clone, Copy)]
pub struct Terms {
    pub area: bool,
    pub contractility: bool,
    pub line_tension: bool,
    pub bending: bool,
    pub gravity: bool,
    pub hydrostatics: bool,
    pub drag: bool,
    pub damping: bool,
}

impl Terms {
    pub fn new(inputs: &CellInputs, p: &MechParams) -> Self {
        Terms {
            area: !inputs.area_stiffness.is_zero(),
            contractility: !inputs.contractility.is_zero(),
            line_tension: !inputs.line_tension.is_zero(),
            bending: !inputs.bending_stiffness.is_zero(),
            gravity: p.gl != 0.0,
            hydrostatics: p.rho * p.g != 0.0,
            drag: p.rho * p.cd != 0.0,
            damping: p.cv != 0.0,
        }
    }
}

/// The rectangle that walls keep the vertices in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walls {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

/// Writes the accelerations of cell `p`'s vertices into `ax`, `ay` (its vertex range) and
/// returns the cell's longest edge (0 for a cell without vertices).
#[allow(clippy::too_many_arguments)]
pub fn cell_forces(
    t: &Tissue,
    p: usize,
    area: f64,
    inputs: &CellInputs,
    params: &MechParams,
    terms: Terms,
    walls: Option<Walls>,
    ax: &mut [f64],
    ay: &mut [f64],
) -> f64 {
    let r = t.range(p);
    let (x, y) = (&t.x[r.clone()], &t.y[r.clone()]);
    let (vx, vy) = (&t.vx[r.clone()], &t.vy[r.clone()]);
    let rest = &t.rest[r];
    let n = x.len();
    if n == 0 {
        return 0.0;
    }
    let (ax, ay) = (&mut ax[..n], &mut ay[..n]);
    let (vx, vy, rest) = (&vx[..n], &vy[..n], &rest[..n]);
    let ka = inputs.area_stiffness.get(p);
    let kl = inputs.contractility.get(p);
    let gamma = inputs.line_tension.get(p);
    let kb = inputs.bending_stiffness.get(p);
    let a0 = t.target_area[p];
    let pressure = 0.5 * ka * (area - a0);
    // Inverse stretch ratio s = L0 / sqrt(4 pi A0 / C).
    let s = if terms.contractility {
        let l0: f64 = rest.iter().sum();
        l0 / (4.0 * std::f64::consts::PI * a0 / params.shape_factor).sqrt()
    } else {
        0.0
    };
    let hydro = params.rho * params.g / 6.0 * (2.0 * f64::from(t.phase[p]) - 1.0);
    let (cell_ax, cell_ay) = match inputs.acceleration {
        Some((gx, gy)) => (gx[p], gy[p]),
        None => (0.0, 0.0),
    };
    // Each edge's vector, length, contractility coefficient s / l0 - 1 / l and direction
    // e / l serve as those of e2 at its first vertex and as those of e1 at the next one (the
    // same operations on the same values: computed once).
    let (mut e1x, mut e1y) = (x[0] - x[n - 1], y[0] - y[n - 1]);
    let mut l1 = (e1x * e1x + e1y * e1y).sqrt();
    let mut c1 = 0.0;
    if terms.contractility {
        c1 = s / rest[n - 1] - 1.0 / l1;
    }
    let (mut u1x, mut u1y) = (0.0, 0.0);
    if terms.line_tension {
        (u1x, u1y) = (e1x / l1, e1y / l1);
    }
    let mut longest = 0.0;
    for i in 0..n {
        let im = if i == 0 { n - 1 } else { i - 1 };
        let ip = if i + 1 == n { 0 } else { i + 1 };
        let (e2x, e2y) = (x[ip] - x[i], y[ip] - y[i]);
        let l2 = (e2x * e2x + e2y * e2y).sqrt();
        longest = f64::max(longest, l2);
        // Unnormalised inward normal n = rot(e1 + e2), rot(x, y) = (-y, x).
        let (nx, ny) = (-(e1y + e2y), e1x + e2x);
        let mut fx = cell_ax;
        let mut fy = cell_ay - params.gl;
        if terms.area {
            fx += pressure * nx;
            fy += pressure * ny;
        }
        if terms.contractility {
            let c2 = s / rest[i] - 1.0 / l2;
            fx -= kl * (c1 * e1x - c2 * e2x);
            fy -= kl * (c1 * e1y - c2 * e2y);
            c1 = c2;
        }
        if terms.line_tension {
            let (u2x, u2y) = (e2x / l2, e2y / l2);
            fx -= gamma * (u1x - u2x);
            fy -= gamma * (u1y - u2y);
            (u1x, u1y) = (u2x, u2y);
        }
        if terms.hydrostatics {
            let ysum = y[im] + y[i] + y[ip];
            let cross = e1x * e2y - e1y * e2x;
            fx += hydro * ysum * nx;
            fy += hydro * (ysum * ny - cross);
        }
        if terms.bending && kb != 0.0 {
            let imm = if im == 0 { n - 1 } else { im - 1 };
            let ipp = if ip + 1 == n { 0 } else { ip + 1 };
            let (e0x, e0y) = (x[im] - x[imm], y[im] - y[imm]);
            let (e3x, e3y) = (x[ipp] - x[ip], y[ipp] - y[ip]);
            let l0 = (e0x * e0x + e0y * e0y).sqrt();
            let l3 = (e3x * e3x + e3y * e3y).sqrt();
            let b0 = l0 * l1 + e0x * e1x + e0y * e1y;
            let b1 = l1 * l2 + e1x * e2x + e1y * e2y;
            let b2 = l2 * l3 + e2x * e3x + e2y * e3y;
            // a_m = tan of half the turning angle at vertex i - 1, i, i + 1.
            let tan_prev = (e0x * e1y - e0y * e1x) / b0;
            let tan_here = (e1x * e2y - e1y * e2x) / b1;
            let tan_next = (e2x * e3y - e2y * e3x) / b2;
            let w_prev = tan_prev / ((l0 + l1) * b0);
            let w_here = tan_here / ((l1 + l2) * b1);
            let w_next = tan_next / ((l2 + l3) * b2);
            // rot(e0) - a_0 e0, n - a_1 (e1 - e2), rot(e3) + a_2 e3
            let bx = w_prev * (-e0y - tan_prev * e0x) - w_here * (nx - tan_here * (e1x - e2x))
                + w_next * (-e3y + tan_next * e3x);
            let by = w_prev * (e0x - tan_prev * e0y) - w_here * (ny - tan_here * (e1y - e2y))
                + w_next * (e3x + tan_next * e3y);
            fx -= 8.0 * kb * bx;
            fy -= 8.0 * kb * by;
        }
        if terms.damping || terms.drag {
            let mut c = params.cv;
            if terms.drag {
                c += params.rho * params.cd / 4.0 * (vx[i] * nx + vy[i] * ny).abs();
            }
            fx -= c * vx[i];
            fy -= c * vy[i];
        }
        if let Some(w) = walls {
            let kd = params.kd;
            if x[i] < w.x0 {
                fx += kd * (w.x0 - x[i]);
            } else if x[i] > w.x1 {
                fx -= kd * (x[i] - w.x1);
            }
            if y[i] < w.y0 {
                fy += kd * (w.y0 - y[i]);
            } else if y[i] > w.y1 {
                fy -= kd * (y[i] - w.y1);
            }
        }
        ax[i] = fx;
        ay[i] = fy;
        (e1x, e1y, l1) = (e2x, e2y, l2);
    }
    longest
}
