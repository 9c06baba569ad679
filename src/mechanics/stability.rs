//! The largest stable time step of each stiffness the mechanics integrates (physics.md
//! section 4, "Stable time steps"): `check` prints and enforces them, and a run can name the
//! stiffness to lower when a cell blows up.
//!
//! Semi-implicit Euler with viscous damping c on a mode of angular frequency w
//! (x'' = -w^2 x - c x') is stable while w^2 dt^2 + 2 c dt <= 4: the largest stable step is
//! [`stable_dt`]. Each term's w^2 is the largest eigenvalue of its stiffness per unit vertex
//! mass, bounded with the shortest edge lmin (remeshing merges shorter ones) and the longest
//! lmax; the terms act on the same vertices, so their w^2 add up for the step of all of them
//! at once.

use super::params::MechParams;

/// The stiffnesses of one model's cells, each the largest any starting cell has (a rule
/// evaluated over the starting tissue, or the `mechanics` constant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffnesses {
    /// Area elasticity ka.
    pub area: f64,
    /// Edge contractility kl.
    pub contractility: f64,
    /// Line tension gamma.
    pub line_tension: f64,
    /// Bending stiffness kb.
    pub bending: f64,
    /// Adhesion kh (the largest of the contact rule).
    pub adhesion: f64,
    /// The longest cell perimeter L the area elasticity acts on.
    pub perimeter: f64,
}

/// One term's bound.
#[derive(Debug, Clone, PartialEq)]
pub struct StepBound {
    /// The term, as physics.md names it.
    pub term: &'static str,
    /// The setting (or rule) whose value sets it.
    pub setting: &'static str,
    /// Its largest squared angular frequency w^2 (per unit vertex mass).
    pub omega2: f64,
    /// The damping c that acts on its mode.
    pub damping: f64,
    /// The largest stable dt.
    pub dt_max: f64,
}

/// The largest dt for which semi-implicit Euler is stable on x'' = -w2 x - c x': the
/// positive root of w2 dt^2 + 2 c dt = 4 (2 / sqrt(w2) undamped, 2 / c without stiffness).
pub fn stable_dt(omega2: f64, damping: f64) -> f64 {
    4.0 / (damping + (damping * damping + 4.0 * omega2).sqrt())
}

fn bound(term: &'static str, setting: &'static str, omega2: f64, damping: f64) -> StepBound {
    StepBound {
        term,
        setting,
        omega2,
        damping,
        dt_max: stable_dt(omega2, damping),
    }
}

/// Each stiff term's bound (those that are on), then all of them at once (`term` "all
/// together").
///
/// - area elasticity: E = ka/2 (A - A0)^2 has the rank-one Hessian ka grad A grad A^T at
///   A = A0, whose eigenvalue ka sum |n_i|^2 / 4 <= ka sum l_i^2 <= ka L lmax (the cell
///   breathing as a whole);
/// - line tension: a string of tension gamma, w^2 <= 2 gamma (1/l1 + 1/l2) <= 4 gamma / lmin
///   (the zigzag of neighbouring vertices);
/// - contractility: a spring of stiffness kl s / l0 on each edge, which is kl / l for an edge
///   at its target length l0 / s: w^2 <= 4 kl / lmin;
/// - bending: E = kb/2 sum kappa^2 ds, whose zigzag mode has w^2 = 16 kb / lmin^3;
/// - contact: a vertex between an edge's reaction and two contacts feels up to about 2 kr,
///   so w^2 <= 4 max(kr, kd, kh, kh sh / ss) (the repulsion, the walls, the adhesion and its
///   softening slope), damped by cv and the collision damping on both sides, 4 cc.
pub fn step_bounds(p: &MechParams, k: &Stiffnesses) -> Vec<StepBound> {
    let cv = p.cv;
    let mut out = Vec::new();
    if k.area > 0.0 {
        out.push(bound(
            "area elasticity",
            "area_stiffness",
            k.area * k.perimeter * p.lmax,
            cv,
        ));
    }
    if k.line_tension > 0.0 {
        out.push(bound(
            "line tension",
            "line_tension",
            4.0 * k.line_tension / p.lmin,
            cv,
        ));
    }
    if k.contractility > 0.0 {
        out.push(bound(
            "edge contractility",
            "contractility",
            4.0 * k.contractility / p.lmin,
            cv,
        ));
    }
    if k.bending > 0.0 {
        out.push(bound(
            "bending",
            "bending_stiffness",
            16.0 * k.bending / p.lmin.powi(3),
            cv,
        ));
    }
    let adhesion = k.adhesion * (p.sh / p.ss).max(1.0);
    let (contact, setting) = if adhesion > p.kr.max(p.kd) {
        (adhesion, "adhesion")
    } else if p.kd > p.kr {
        (p.kd, "wall_stiffness")
    } else {
        (p.kr, "repulsion_stiffness")
    };
    if contact > 0.0 {
        out.push(bound("contact", setting, 4.0 * contact, cv + 4.0 * p.cc));
    }
    if out.len() > 1 {
        let omega2 = out.iter().map(|b| b.omega2).sum();
        let damping = out.iter().map(|b| b.damping).fold(cv, f64::max);
        let largest = out
            .iter()
            .max_by(|a, b| a.omega2.total_cmp(&b.omega2))
            .map_or("", |b| b.setting);
        out.push(bound("all together", largest, omega2, damping));
    }
    out
}
