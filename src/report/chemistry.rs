//! The chemistry's numbers that `check` prints: each species' explicit-scheme stability
//! numbers with a verdict, the cell Peclet number of an advected species, and what only the
//! starting tissue shows (a diffusivity given by an expression that is negative in a cell).

use super::start::{Origin, StartingCells};
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::*;
use crate::jit::interp;
use crate::lang::diagnostics::Diagnostic;
use crate::text::sig3;
use std::fmt::Write;

// The limits and the numbers are the grid solver's (one definition for `check` and the run).
pub use crate::chemistry::stability::{DECAY_LIMIT, DIFFUSION_LIMIT};
use crate::chemistry::stability::{SpeciesBounds, diffusion_number};

/// Above this cell Peclet number |v| dx / D the central advection scheme oscillates.
pub const PECLET_CENTRAL: f64 = 2.0;

/// One species' explicit-scheme numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeciesStability {
    pub species: String,
    /// Diffusion number D dt (1/dx^2 + alpha/dy^2) at the typical D (background or mean).
    pub diffusion_typical: f64,
    pub d_typical: f64,
    /// The same at the largest D the model can produce.
    pub diffusion_max: f64,
    pub d_max: f64,
    /// Whether `d_max` is a hard bound (a cap or a constant) or a one-in-a-million quantile.
    pub d_max_bounded: bool,
    /// Whether `d_max` is the largest over the starting cells of an expression (which may
    /// grow in the run).
    pub d_from_cells: bool,
    /// Largest linear decay rate -dR/dc found, and rate times dt.
    pub decay_rate: f64,
    pub decay_number: f64,
    pub diffusion_ok: bool,
    pub decay_ok: bool,
}

/// The values a coefficient takes: typical, largest, whether the largest is a hard bound,
/// and whether it comes from the starting cells (an expression).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoefficientRange {
    pub typical: f64,
    pub max: f64,
    pub bounded: bool,
    pub from_cells: bool,
}

/// The (typical, largest, bounded) values a coefficient can take in the run, an expression
/// evaluated for a round cell with the attributes at their means.
pub fn coefficient_range(ir: &ModelIr, c: &Coefficient) -> (f64, f64, bool) {
    let r = coefficient_range_over(ir, c, &StartingCells::at_means(ir));
    (r.typical, r.max, r.bounded)
}

/// The values a coefficient can take in the run: a distribution's mean and cap (or its
/// one-in-a-million draw), an expression's mean and largest value over the starting cells.
pub fn coefficient_range_over(
    ir: &ModelIr,
    c: &Coefficient,
    start: &StartingCells,
) -> CoefficientRange {
    match &c.inside {
        CellValue::Sampled(d) => {
            let (hi, bounded) = d.upper();
            let typical = if matches!(ir.tissue, Tissue::None) {
                c.outside
            } else {
                d.mean().max(c.outside)
            };
            CoefficientRange {
                typical,
                max: hi.max(c.outside),
                bounded,
                from_cells: false,
            }
        }
        CellValue::Expr(h) => match start.extent(ir, *h) {
            Some(e) => CoefficientRange {
                typical: e.mean.max(c.outside),
                max: e.max.max(c.outside),
                bounded: false,
                from_cells: true,
            },
            None => CoefficientRange {
                typical: c.outside,
                max: c.outside,
                bounded: true,
                from_cells: false,
            },
        },
    }
}

/// Each species' numbers, expressions evaluated for a round cell at the attributes' means.
pub fn stability(ir: &ModelIr) -> Vec<SpeciesStability> {
    stability_over(ir, &StartingCells::at_means(ir))
}

/// Whether a reaction reads a cell's attributes (beyond its type): then its decay rate is
/// searched over every starting cell, else over one.
fn reads_cells(ir: &ModelIr, s: &Species) -> bool {
    ir.arena.inputs(&[s.reaction]).iter().any(|i| {
        matches!(i, Input::Cell(_, a) if *a != CellAttr::Type) || matches!(i, Input::Kinetic(_))
    })
}

/// Each species' numbers, coefficients given by expressions evaluated over `start`.
pub fn stability_over(ir: &ModelIr, start: &StartingCells) -> Vec<SpeciesStability> {
    let d = &ir.domain;
    let dt = ir.numerics.chemistry_dt;
    let kinetic_max: Vec<f64> = ir
        .kinetics
        .iter()
        .map(|k| coefficient_range_over(ir, k, start).max)
        .collect();
    let mut out = Vec::new();
    for (si, s) in ir.species.iter().enumerate() {
        let range = coefficient_range_over(ir, &s.diffusivity, start);
        // The number per unit D.
        let factor = diffusion_number(d.dx, d.dy, 1.0, s.anisotropy, dt);
        // Largest decay rate over the places a reaction can be evaluated: outside, and inside
        // every starting cell (one, unless the reaction reads the cells' attributes) for every
        // cell type, kinetic coefficients at their largest values, concentrations 0 and 1.
        let mut rate: f64 = 0.0;
        let cells: Vec<_> = if reads_cells(ir, s) {
            start.sample().collect()
        } else {
            start.sample().take(1).collect()
        };
        let mut places: Vec<Option<(usize, &super::start::StartCell)>> = vec![None];
        places.extend(cells.into_iter().map(Some));
        for place in places {
            for ty in 0..ir.cell_types.len().max(1) {
                for c in [0.0, 1.0] {
                    let env = |i: Input| -> f64 {
                        match (i, place) {
                            (Input::Inside, p) => f64::from(u8::from(p.is_some())),
                            (Input::Species(_), _) => c,
                            (Input::Kinetic(k), Some(_)) => kinetic_max[k as usize],
                            (Input::Kinetic(k), None) => ir.kinetics[k as usize].outside,
                            (Input::Cell(CellRef::This, CellAttr::Type), Some(_)) => ty as f64,
                            (Input::Cell(CellRef::This, CellAttr::Index), None) => -1.0,
                            (Input::Cell(CellRef::This, CellAttr::Type), None) => -1.0,
                            (Input::Time, _) => 0.0,
                            (other, Some((p, cell))) => start.input(ir, cell, p, ty, c, other),
                            (Input::Param(k), None) => ir.params[k as usize].value,
                            _ => 0.0,
                        }
                    };
                    let (_, dr) =
                        interp::derivative(&ir.arena, s.reaction, Input::Species(si as u32), &env);
                    if dr.is_finite() {
                        rate = rate.max(-dr);
                    }
                }
            }
        }
        let diffusion_max = range.max * factor;
        let implicit = ir.numerics.diffusion != DiffusionScheme::Explicit;
        let exponential = ir.numerics.reaction == ReactionScheme::Exponential;
        out.push(SpeciesStability {
            species: s.name.clone(),
            diffusion_typical: range.typical * factor,
            d_typical: range.typical,
            diffusion_max,
            d_max: range.max,
            d_max_bounded: range.bounded,
            d_from_cells: range.from_cells,
            decay_rate: rate,
            decay_number: rate * dt,
            diffusion_ok: implicit || diffusion_max <= DIFFUSION_LIMIT,
            decay_ok: exponential || rate * dt <= DECAY_LIMIT,
        });
    }
    out
}

/// What the solver's stability guard needs per species, from the same search as `check`
/// (largest D and decay rate; the speed is only known while running, so 0 here).
pub fn species_bounds(ir: &ModelIr) -> Vec<SpeciesBounds> {
    stability(ir)
        .into_iter()
        .zip(&ir.species)
        .map(|(st, s)| SpeciesBounds {
            species: st.species,
            d_max: st.d_max,
            anisotropy: s.anisotropy,
            speed_max: 0.0,
            decay_max: st.decay_rate,
        })
        .collect()
}

/// The errors only the starting tissue shows: a diffusivity given by an expression that is
/// negative (or not a number) in a starting cell. Each points at the diffusivity.
pub fn coefficient_errors(ir: &ModelIr, start: &StartingCells) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for s in &ir.species {
        let CellValue::Expr(h) = s.diffusivity.inside else {
            continue;
        };
        let Some(e) = start.extent(ir, h) else {
            continue;
        };
        if e.min >= 0.0 {
            continue;
        }
        let (p, ty) = e.min_at;
        let ty_name = ir.cell_types.get(ty).map_or("", String::as_str);
        let place = match start.origin {
            Origin::Drawn { seed } => format!(
                "in starting cell {p} (as a cell of type `{ty_name}`, attributes drawn with seed {seed})"
            ),
            Origin::Means => {
                format!("in a cell of type `{ty_name}` with its attributes at their means")
            }
        };
        let value = if e.min.is_nan() {
            "not a number".to_string()
        } else {
            sig3(e.min)
        };
        out.push(
            Diagnostic::error(
                "pm::out-of-range",
                format!(
                    "the diffusivity of `{}` is {value} {place}: a diffusivity must be 0 or more",
                    s.name
                ),
            )
            .at(s.diffusivity.span, "negative in a starting cell")
            .help("a negative D makes diffusion run backwards and blow up: keep the expression at 0 or more, e.g. `max(0, ...)`"),
        );
    }
    out
}

/// The numerics and each species' stability numbers with the verdict; whether they are
/// stable (or sub-stepped).
pub(super) fn write_stability(
    o: &mut String,
    ir: &ModelIr,
    stab: &[SpeciesStability],
    start: &StartingCells,
) -> bool {
    let n = &ir.numerics;
    let mut stable = true;
    if stab.is_empty() {
        return true;
    }
    let scheme = match n.diffusion {
        DiffusionScheme::Explicit => "explicit Euler",
        DiffusionScheme::Lod => "LOD (implicit, stable for any dt)",
        DiffusionScheme::Adi => "ADI (implicit, stable for any dt)",
    };
    let _ = writeln!(o, "{}", numerics_words(ir));
    let _ = writeln!(o, "stability  {scheme}, chemistry dt = {}", n.chemistry_dt);
    for s in stab {
        stable &= write_species_stability(o, n, s);
    }
    if stab.iter().any(|s| s.d_from_cells) {
        let _ = writeln!(
            o,
            "  {:<10} a diffusivity given by an expression is evaluated {}; it may grow in the run, where the solver checks it every step",
            "",
            start.words()
        );
    }
    if ir.species.iter().any(|s| s.advection) {
        let _ = writeln!(
            o,
            "  advection  CFL number max|v| dt / dx depends on the tissue's motion: checked every step while running"
        );
    }
    let verdict = if stable {
        "stable".to_string()
    } else if n.substep {
        stable = true;
        "unstable at this dt, sub-stepped automatically (numerics.substep = on)".to_string()
    } else {
        "UNSTABLE: reduce dt (or numerics.chemistry_dt), or use `numerics { diffusion = lod }` / `reaction = exponential`, or allow `substep = on`".to_string()
    };
    let _ = writeln!(o, "  verdict    {verdict}");
    stable
}

/// The numerics in the model's own words, so a `numerics` block's effect is visible.
fn numerics_words(ir: &ModelIr) -> String {
    let n = &ir.numerics;
    let mut words = format!(
        "numerics   diffusion = {}, diffusion_form = {}, reaction = {}, chemistry_dt = {}, substep = {}",
        n.diffusion.word(),
        n.diffusion_form.word(),
        n.reaction.word(),
        n.chemistry_dt,
        if n.substep { "on" } else { "off" }
    );
    if ir.species.iter().any(|s| s.advection) {
        let _ = write!(
            words,
            ", advection = {}, velocity_outside = {}",
            n.advection.word(),
            n.velocity_outside.word()
        );
        match (n.velocity_outside, n.idw_radius) {
            (VelocityOutside::Idw, Some(r)) => {
                let _ = write!(words, ", idw_radius = {r}");
            }
            (VelocityOutside::Idw, None) => {
                let _ = write!(
                    words,
                    ", idw_radius = {} (default: 4 sqrt(mean max_area))",
                    sig3(ir.idw_radius())
                );
            }
            _ => {}
        }
    }
    if !ir.states.is_empty() {
        let _ = write!(
            words,
            ", cell_method = {}, cell_dt = {}",
            n.cell_method.word(),
            n.cell_dt
        );
    }
    words
}

/// One species' diffusion and decay numbers against their limits; whether both hold, and
/// together too.
fn write_species_stability(o: &mut String, n: &Numerics, s: &SpeciesStability) -> bool {
    let cap = if s.d_from_cells {
        "at the largest over the starting cells,"
    } else if s.d_max_bounded {
        "at the cap"
    } else {
        "at the one-in-a-million draw"
    };
    let dline = if s.d_max > s.d_typical {
        let typical = if s.d_from_cells {
            "at the mean D"
        } else {
            "at D"
        };
        format!(
            "diffusion number D dt (1/dx^2 + alpha/dy^2) = {} {typical} = {}, {} {cap} D = {}",
            sig3(s.diffusion_typical),
            sig3(s.d_typical),
            sig3(s.diffusion_max),
            sig3(s.d_max)
        )
    } else {
        format!(
            "diffusion number D dt (1/dx^2 + alpha/dy^2) = {} at D = {}",
            sig3(s.diffusion_max),
            sig3(s.d_max)
        )
    };
    let limit = if n.diffusion == DiffusionScheme::Explicit {
        format!("limit {DIFFUSION_LIMIT}")
    } else {
        "no limit".into()
    };
    let _ = writeln!(
        o,
        "  {:<10} {dline}; {limit}: {}",
        s.species,
        if s.diffusion_ok { "ok" } else { "UNSTABLE" }
    );
    let dlimit = if n.reaction == ReactionScheme::Explicit {
        format!("limit {DECAY_LIMIT}")
    } else {
        "exponential update, no limit".into()
    };
    let _ = writeln!(
        o,
        "  {:<10} decay number k dt = {} (largest decay rate k = {}); {dlimit}: {}",
        "",
        sig3(s.decay_number),
        sig3(s.decay_rate),
        if s.decay_ok { "ok" } else { "UNSTABLE" }
    );
    let mut stable = s.diffusion_ok && s.decay_ok;
    // Both act in one forward-Euler update: their numbers over their limits add up
    // (chemistry::stability). Shown only when that alone breaks the step.
    if n.diffusion == DiffusionScheme::Explicit
        && n.reaction == ReactionScheme::Explicit
        && s.diffusion_ok
        && s.decay_ok
    {
        let combined = s.diffusion_max / DIFFUSION_LIMIT + s.decay_number / DECAY_LIMIT;
        if combined > 1.0 {
            let _ = writeln!(
                o,
                "  {:<10} diffusion number / {DIFFUSION_LIMIT} + decay number / \
                 {DECAY_LIMIT} = {}; limit 1: UNSTABLE",
                "",
                sig3(combined)
            );
            stable = false;
        }
    }
    stable
}
