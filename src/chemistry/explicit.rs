//! The explicit pass: next = c + h (L c + A c + R), one fused pass per species and row.
//!
//! Interior rows run a flat loop over the interior nodes (one of three diffusion variants,
//! monomorphised, no boundary branches); the two edge nodes of each row and the first and
//! last rows take the general per-node path of [`super::operator`].

use super::operator::{Operator, harmonic};
use super::{Grid, NodeValues, Reactions, Schemes, SpeciesInputs, Velocity, advection};
use crate::ir::model::ReactionScheme;
use std::ops::Range;

/// A per-node factor that is either one number or a row of values.
trait Field: Copy {
    fn at(self, i: usize) -> f64;
}

impl Field for f64 {
    #[inline(always)]
    fn at(self, _: usize) -> f64 {
        self
    }
}

impl Field for &[f64] {
    #[inline(always)]
    fn at(self, i: usize) -> f64 {
        self[i]
    }
}

/// c + h (L c + src) over `range`.
#[inline(always)]
fn update<H: Field, S: Field, L: Fn(usize) -> f64>(
    out: &mut [f64],
    c: &[f64],
    h: H,
    src: S,
    lap: L,
    range: Range<usize>,
) {
    for i in range {
        out[i] = c[i] + h.at(i) * (lap(i) + src.at(i));
    }
}

/// The exponential update c e^{-k dt} + h (L c + src + k c), h = (1 - e^{-k dt}) / k: exact
/// for linear decay (src = -k c) whatever k dt.
#[inline(always)]
fn update_exp<E: Field, K: Field, S: Field, L: Fn(usize) -> f64>(
    out: &mut [f64],
    c: &[f64],
    (e, k, h): (E, K, E),
    src: S,
    lap: L,
    range: Range<usize>,
) {
    for i in range {
        let ci = c[i];
        out[i] = ci * e.at(i) + h.at(i) * (lap(i) + src.at(i) + k.at(i) * ci);
    }
}

/// How the increment is applied: forward Euler, or the exponential update with one decay
/// rate or a row of them (e^{-k dt}, k, h).
#[derive(Clone, Copy)]
enum Step<'a> {
    Euler(f64),
    Exp(f64, f64, f64),
    ExpRow(&'a [f64], &'a [f64], &'a [f64]),
}

#[inline(always)]
fn dispatch<L: Fn(usize) -> f64 + Copy>(
    out: &mut [f64],
    c: &[f64],
    h: Step,
    src: Option<&[f64]>,
    lap: L,
    range: Range<usize>,
) {
    match (h, src) {
        (Step::Euler(h), None) => update(out, c, h, 0.0, lap, range),
        (Step::Euler(h), Some(s)) => update(out, c, h, s, lap, range),
        (Step::Exp(e, k, h), None) => update_exp(out, c, (e, k, h), 0.0, lap, range),
        (Step::Exp(e, k, h), Some(s)) => update_exp(out, c, (e, k, h), s, lap, range),
        (Step::ExpRow(e, k, h), None) => update_exp(out, c, (e, k, h), 0.0, lap, range),
        (Step::ExpRow(e, k, h), Some(s)) => update_exp(out, c, (e, k, h), s, lap, range),
    }
}

/// dt (1 - e^{-k dt}) / (k dt): the exponential update's step for decay rate k.
#[inline]
pub(crate) fn exponential_step(k: f64, dt: f64) -> f64 {
    let z = k * dt;
    if z.abs() < 1e-10 {
        dt * (1.0 - 0.5 * z)
    } else {
        -(-z).exp_m1() / k
    }
}

#[derive(Default)]
pub(crate) struct Scratch {
    rates: Vec<Vec<f64>>,
    src: Vec<f64>,
    h: Vec<f64>,
    e: Vec<f64>,
    fx: Vec<f64>,
    fs: Vec<f64>,
    fnorth: Vec<f64>,
    flux: Vec<f64>,
}

pub(crate) struct Pass<'a> {
    pub grid: Grid,
    pub schemes: Schemes,
    pub dt: f64,
    /// Whether L c is part of this pass (explicit scheme) or left to the implicit sweeps.
    pub diffuse: bool,
    /// Without diffusion: whether the output is c + h S or h S alone.
    pub add_c: bool,
    pub velocity: Option<Velocity<'a>>,
}

impl Pass<'_> {
    /// Rows `rows` of every species; `outs[s]` holds those rows of species s's next field.
    #[allow(clippy::too_many_arguments)]
    pub fn block(
        &self,
        conc: &[Vec<f64>],
        species: &[SpeciesInputs],
        reactions: Option<&dyn Reactions>,
        t: f64,
        rows: Range<usize>,
        outs: &mut [&mut [f64]],
        sc: &mut Scratch,
    ) {
        let g = &self.grid;
        let nx = g.nx;
        let first = rows.start * nx;
        let len = rows.len() * nx;
        if let Some(r) = reactions {
            sc.rates.resize_with(conc.len(), Vec::new);
            let cs: Vec<&[f64]> = conc.iter().map(|c| &c[first..first + len]).collect();
            let mut out: Vec<&mut [f64]> = sc
                .rates
                .iter_mut()
                .map(|v| {
                    v.resize(len, 0.0);
                    &mut v[..]
                })
                .collect();
            r.rates(t, first, &cs, &mut out);
        }
        sc.src.resize(nx, 0.0);
        sc.h.resize(nx, 0.0);
        sc.e.resize(nx, 0.0);
        for (s, sp) in species.iter().enumerate() {
            let c = &conc[s][..];
            let op = Operator::new(g, sp, self.schemes.form);
            let exponential = self.schemes.reaction == ReactionScheme::Exponential;
            for j in rows.clone() {
                let p0 = j * nx;
                let local = (j - rows.start) * nx;
                let out = &mut outs[s][local..local + nx];
                let crow = &c[p0..p0 + nx];
                let has_src = reactions.is_some() || sp.advected;
                if has_src {
                    match reactions {
                        Some(_) => sc.src.copy_from_slice(&sc.rates[s][local..local + nx]),
                        None => sc.src.fill(0.0),
                    }
                    if sp.advected
                        && let Some(v) = &self.velocity
                    {
                        advection::add_row(
                            g,
                            self.schemes.advection,
                            c,
                            v,
                            j,
                            &mut sc.src,
                            &mut sc.flux,
                        );
                    }
                }
                let h = match (exponential, sp.decay) {
                    (false, _) => Step::Euler(self.dt),
                    (true, NodeValues::Uniform(k)) => {
                        Step::Exp((-k * self.dt).exp(), k, exponential_step(k, self.dt))
                    }
                    (true, NodeValues::PerNode(k)) => {
                        let k = &k[p0..p0 + nx];
                        for ((hi, ei), ki) in sc.h.iter_mut().zip(sc.e.iter_mut()).zip(k) {
                            *hi = exponential_step(*ki, self.dt);
                            *ei = (-ki * self.dt).exp();
                        }
                        Step::ExpRow(&sc.e, k, &sc.h)
                    }
                };
                let src = if has_src { Some(&sc.src[..]) } else { None };
                if !self.diffuse {
                    if self.add_c {
                        dispatch(out, crow, h, src, |_| 0.0, 0..nx);
                    } else {
                        // The sources alone (ADI with forward-Euler reactions): h S.
                        let src = src.unwrap_or(&[]);
                        for (i, o) in out.iter_mut().enumerate() {
                            let hi = match h {
                                Step::Euler(h) | Step::Exp(_, _, h) => h,
                                Step::ExpRow(_, _, h) => h[i],
                            };
                            *o = hi * src.get(i).copied().unwrap_or(0.0);
                        }
                    }
                    continue;
                }
                let general = |i: usize| op.apply_x(c, i, j) + op.apply_y(c, i, j);
                if j == 0 || j == g.ny - 1 {
                    dispatch(out, crow, h, src, general, 0..nx);
                    continue;
                }
                dispatch(out, crow, h, src, general, 0..1);
                dispatch(out, crow, h, src, general, nx - 1..nx);
                let cs = &c[p0 - nx..p0];
                let cn = &c[p0 + nx..p0 + 2 * nx];
                let kx = 1.0 / (g.dx * g.dx);
                let ky = sp.anisotropy / (g.dy * g.dy);
                let inner = 1..nx - 1;
                match sp.diffusivity {
                    NodeValues::Uniform(d) => {
                        let (ax, ay) = (d * kx, d * ky);
                        let lap = |i: usize| {
                            let ci = crow[i];
                            ax * (crow[i - 1] + crow[i + 1] - 2.0 * ci)
                                + ay * (cs[i] + cn[i] - 2.0 * ci)
                        };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                    NodeValues::PerNode(d) if !op.conservative => {
                        let drow = &d[p0..p0 + nx];
                        let lap = |i: usize| {
                            let ci = crow[i];
                            drow[i]
                                * (kx * (crow[i - 1] + crow[i + 1] - 2.0 * ci)
                                    + ky * (cs[i] + cn[i] - 2.0 * ci))
                        };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                    NodeValues::PerNode(d) => {
                        let drow = &d[p0..p0 + nx];
                        let ds = &d[p0 - nx..p0];
                        let dn = &d[p0 + nx..p0 + 2 * nx];
                        // Face diffusivities of the row, each face's harmonic mean once.
                        sc.fx.clear();
                        sc.fx
                            .extend(drow.windows(2).map(|w| kx * harmonic(w[0], w[1])));
                        sc.fs.clear();
                        sc.fs
                            .extend(drow.iter().zip(ds).map(|(a, b)| ky * harmonic(*a, *b)));
                        sc.fnorth.clear();
                        sc.fnorth
                            .extend(drow.iter().zip(dn).map(|(a, b)| ky * harmonic(*a, *b)));
                        let (fx, fs, fnn) = (&sc.fx[..], &sc.fs[..], &sc.fnorth[..]);
                        let lap = |i: usize| {
                            let ci = crow[i];
                            fx[i] * (crow[i + 1] - ci) - fx[i - 1] * (ci - crow[i - 1])
                                + fnn[i] * (cn[i] - ci)
                                - fs[i] * (ci - cs[i])
                        };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                }
            }
        }
    }
}
