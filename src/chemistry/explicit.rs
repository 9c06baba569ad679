//! The explicit pass: next = c + h (L c + A c + R), one fused pass per species and row.
//!
//! Interior rows run a flat loop over the interior nodes (one of three diffusion variants,
//! monomorphised, no boundary branches); the two edge nodes of each row and the first and
//! last rows take the general per-node path of [`super::operator`].

use super::advection;
use super::grid::{Grid, NodeValues};
use super::inputs::{Reactions, Schemes, SpeciesInputs, Velocity};
use super::operator::{Operator, harmonic};
use crate::ir::model::ReactionScheme;
use std::ops::Range;

/// A per-node factor that is either one number or a row of values.
trait Field: Copy {
    fn at(self, i: usize) -> f64;
    /// The first m values (a slice of known length lets the loop drop its bounds checks).
    fn fit(self, m: usize) -> Self;
}

impl Field for f64 {
    #[inline(always)]
    fn at(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn fit(self, _: usize) -> f64 {
        self
    }
}

impl Field for &[f64] {
    #[inline(always)]
    fn at(self, i: usize) -> f64 {
        self[i]
    }
    #[inline(always)]
    fn fit(self, m: usize) -> Self {
        &self[..m]
    }
}

/// L c at the nodes of a row segment, by index from the segment's start. Structs, not
/// closures, so that the body is inlined into the update loop and vectorised.
trait Lap {
    fn at(&self, i: usize) -> f64;
}

/// No diffusion (the source-only passes of the implicit schemes).
struct NoLap;

impl Lap for NoLap {
    #[inline(always)]
    fn at(&self, _: usize) -> f64 {
        0.0
    }
}

/// Any node, boundaries included (the general path).
struct General<'a> {
    op: &'a Operator<'a>,
    c: &'a [f64],
    j: usize,
    first: usize,
}

impl Lap for General<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        let i = self.first + i;
        self.op.apply_x(self.c, i, self.j) + self.op.apply_y(self.c, i, self.j)
    }
}

/// Interior neighbours of a segment: west, centre, east, south, north rows.
#[derive(Clone, Copy)]
struct Stencil<'a> {
    w: &'a [f64],
    c: &'a [f64],
    e: &'a [f64],
    s: &'a [f64],
    n: &'a [f64],
}

struct UniformLap<'a> {
    st: Stencil<'a>,
    ax: f64,
    ay: f64,
}

impl Lap for UniformLap<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        let st = &self.st;
        let ci = st.c[i];
        self.ax * (st.w[i] + st.e[i] - 2.0 * ci) + self.ay * (st.s[i] + st.n[i] - 2.0 * ci)
    }
}

struct PointwiseLap<'a> {
    st: Stencil<'a>,
    d: &'a [f64],
    kx: f64,
    ky: f64,
}

impl Lap for PointwiseLap<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        let st = &self.st;
        let ci = st.c[i];
        self.d[i]
            * (self.kx * (st.w[i] + st.e[i] - 2.0 * ci) + self.ky * (st.s[i] + st.n[i] - 2.0 * ci))
    }
}

/// Face coefficients (D_face / h^2, alpha on y) of the west, east, south and north faces.
struct ConservativeLap<'a> {
    st: Stencil<'a>,
    fw: &'a [f64],
    fe: &'a [f64],
    fs: &'a [f64],
    fnn: &'a [f64],
}

impl Lap for ConservativeLap<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        let st = &self.st;
        let ci = st.c[i];
        self.fe[i] * (st.e[i] - ci) - self.fw[i] * (ci - st.w[i]) + self.fnn[i] * (st.n[i] - ci)
            - self.fs[i] * (ci - st.s[i])
    }
}

/// out = c + h (L c + src), all rows starting at the same node; `lap(i)` is L c there.
#[inline(always)]
fn update<H: Field, S: Field, L: Lap>(out: &mut [f64], c: &[f64], h: H, src: S, lap: L) {
    let m = out.len();
    let (c, h, src) = (&c[..m], h.fit(m), src.fit(m));
    for i in 0..m {
        out[i] = c[i] + h.at(i) * (lap.at(i) + src.at(i));
    }
}

/// The exponential update c e^{-k dt} + h (L c + src + k c), h = (1 - e^{-k dt}) / k: exact
/// for linear decay (src = -k c) whatever k dt.
#[inline(always)]
fn update_exp<E: Field, K: Field, S: Field, L: Lap>(
    out: &mut [f64],
    c: &[f64],
    (e, k, h): (E, K, E),
    src: S,
    lap: L,
) {
    let m = out.len();
    let (c, e, k, h, src) = (&c[..m], e.fit(m), k.fit(m), h.fit(m), src.fit(m));
    for i in 0..m {
        let ci = c[i];
        out[i] = ci * e.at(i) + h.at(i) * (lap.at(i) + src.at(i) + k.at(i) * ci);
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

/// Updates the nodes `range` of a row (`out`, `c`, `src` and `h` are whole rows); `lap` takes
/// the index relative to `range.start`.
#[inline(always)]
fn dispatch<L: Lap>(
    out: &mut [f64],
    c: &[f64],
    h: Step,
    src: Option<&[f64]>,
    lap: L,
    range: Range<usize>,
) {
    let out = &mut out[range.clone()];
    let c = &c[range.clone()];
    let src = src.map(|s| &s[range.clone()]);
    let r = range;
    match (h, src) {
        (Step::Euler(h), None) => update(out, c, h, 0.0, lap),
        (Step::Euler(h), Some(s)) => update(out, c, h, s, lap),
        (Step::Exp(e, k, h), None) => update_exp(out, c, (e, k, h), 0.0, lap),
        (Step::Exp(e, k, h), Some(s)) => update_exp(out, c, (e, k, h), s, lap),
        (Step::ExpRow(e, k, h), s) => {
            let ekh = (&e[r.clone()], &k[r.clone()], &h[r]);
            match s {
                None => update_exp(out, c, ekh, 0.0, lap),
                Some(s) => update_exp(out, c, ekh, s, lap),
            }
        }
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

#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    rates: Vec<Vec<f64>>,
    src: Vec<f64>,
    h: Vec<f64>,
    e: Vec<f64>,
    fx: Vec<f64>,
    fs: Vec<f64>,
    fnorth: Vec<f64>,
    /// (species, row) whose north faces `fnorth` holds.
    north_row: Option<(usize, usize)>,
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
    ///
    /// On x86-64 with AVX2 the same code is compiled for 256-bit vectors: the same IEEE
    /// operations in the same order (no FMA contraction), so the results are identical.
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
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            unsafe { self.block_avx2(conc, species, reactions, t, rows, outs, sc) };
            return;
        }
        self.block_any(conc, species, reactions, t, rows, outs, sc)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block_avx2(
        &self,
        conc: &[Vec<f64>],
        species: &[SpeciesInputs],
        reactions: Option<&dyn Reactions>,
        t: f64,
        rows: Range<usize>,
        outs: &mut [&mut [f64]],
        sc: &mut Scratch,
    ) {
        self.block_any(conc, species, reactions, t, rows, outs, sc)
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn block_any(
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
        // Face carry-over is valid only within this block and step.
        sc.north_row = None;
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
                        dispatch(out, crow, h, src, NoLap, 0..nx);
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
                if j == 0 || j == g.ny - 1 {
                    let general = General {
                        op: &op,
                        c,
                        j,
                        first: 0,
                    };
                    dispatch(out, crow, h, src, general, 0..nx);
                    continue;
                }
                let west = General {
                    op: &op,
                    c,
                    j,
                    first: 0,
                };
                dispatch(out, crow, h, src, west, 0..1);
                let east = General {
                    op: &op,
                    c,
                    j,
                    first: nx - 1,
                };
                dispatch(out, crow, h, src, east, nx - 1..nx);
                // The interior nodes 1 .. nx - 1: every neighbour row sliced to length m.
                let m = nx - 2;
                let (cw, cc, ce) = (&crow[..m], &crow[1..m + 1], &crow[2..m + 2]);
                let cs = &c[p0 - nx + 1..p0 - nx + 1 + m];
                let cn = &c[p0 + nx + 1..p0 + nx + 1 + m];
                let st = Stencil {
                    w: cw,
                    c: cc,
                    e: ce,
                    s: cs,
                    n: cn,
                };
                let kx = 1.0 / (g.dx * g.dx);
                let ky = sp.anisotropy / (g.dy * g.dy);
                let inner = 1..nx - 1;
                match sp.diffusivity {
                    NodeValues::Uniform(d) => {
                        let (ax, ay) = (d * kx, d * ky);
                        let lap = UniformLap { st, ax, ay };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                    NodeValues::PerNode(d) if !op.conservative => {
                        let dc = &d[p0 + 1..p0 + 1 + m];
                        let lap = PointwiseLap { st, d: dc, kx, ky };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                    NodeValues::PerNode(d) => {
                        let drow = &d[p0..p0 + nx];
                        // Face diffusivities of the row, each face's harmonic mean once; the
                        // south faces are the previous row's north faces (harmonic() is
                        // symmetric to the bit).
                        sc.fx.resize(nx - 1, 0.0);
                        for ((f, a), b) in sc.fx.iter_mut().zip(&drow[..nx - 1]).zip(&drow[1..]) {
                            *f = kx * harmonic(*a, *b);
                        }
                        sc.fs.resize(nx, 0.0);
                        if sc.north_row == Some((s, j - 1)) {
                            std::mem::swap(&mut sc.fs, &mut sc.fnorth);
                        } else {
                            let ds = &d[p0 - nx..p0];
                            for ((f, a), b) in sc.fs.iter_mut().zip(drow).zip(ds) {
                                *f = ky * harmonic(*a, *b);
                            }
                        }
                        sc.fnorth.resize(nx, 0.0);
                        let dn = &d[p0 + nx..p0 + 2 * nx];
                        for ((f, a), b) in sc.fnorth.iter_mut().zip(drow).zip(dn) {
                            *f = ky * harmonic(*a, *b);
                        }
                        sc.north_row = Some((s, j));
                        let (fw, fe) = (&sc.fx[..m], &sc.fx[1..m + 1]);
                        let (fs, fnn) = (&sc.fs[1..m + 1], &sc.fnorth[1..m + 1]);
                        let lap = ConservativeLap {
                            st,
                            fw,
                            fe,
                            fs,
                            fnn,
                        };
                        dispatch(out, crow, h, src, lap, inner);
                    }
                }
            }
        }
    }
}
