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
    faces: Faces,
    flux: Vec<f64>,
}

/// The face coefficients of one row for the conservative form (see [`ConservativeLap`]).
#[derive(Debug, Clone, Default)]
struct Faces {
    fx: Vec<f64>,
    fs: Vec<f64>,
    fnorth: Vec<f64>,
    /// (species, row) whose north faces `fnorth` holds.
    north_row: Option<(usize, usize)>,
}

impl Faces {
    /// The x faces of row j of species s and its south and north faces, from the node
    /// diffusivities `d`; kx = 1/dx^2, ky = alpha/dy^2. Each face's harmonic mean is taken
    /// once: the south faces are the previous row's north faces (harmonic() is symmetric to
    /// the bit).
    #[inline(always)]
    fn row(&mut self, s: usize, j: usize, nx: usize, d: &[f64], kx: f64, ky: f64) {
        let p0 = j * nx;
        let drow = &d[p0..p0 + nx];
        self.fx.resize(nx - 1, 0.0);
        for ((f, a), b) in self.fx.iter_mut().zip(&drow[..nx - 1]).zip(&drow[1..]) {
            *f = kx * harmonic(*a, *b);
        }
        self.fs.resize(nx, 0.0);
        if self.north_row == Some((s, j - 1)) {
            std::mem::swap(&mut self.fs, &mut self.fnorth);
        } else {
            let ds = &d[p0 - nx..p0];
            for ((f, a), b) in self.fs.iter_mut().zip(drow).zip(ds) {
                *f = ky * harmonic(*a, *b);
            }
        }
        self.fnorth.resize(nx, 0.0);
        let dn = &d[p0 + nx..p0 + 2 * nx];
        for ((f, a), b) in self.fnorth.iter_mut().zip(drow).zip(dn) {
            *f = ky * harmonic(*a, *b);
        }
        self.north_row = Some((s, j));
    }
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
    /// operations in the same order (no FMA contraction), so the results are identical, and
    /// the explicit pass runs about a third faster than with the baseline's 128-bit vectors
    /// (`cargo bench --bench solver`: diffusion_1024, reaction_diffusion_1024).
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
        block_multiversioned(self, conc, species, reactions, t, rows, outs, sc)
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
        let Scratch {
            rates,
            src,
            h,
            e,
            faces,
            flux,
        } = sc;
        // Face carry-over is valid only within this block and step.
        faces.north_row = None;
        if let Some(r) = reactions {
            block_rates(r, conc, t, rows.start * nx, rows.len() * nx, rates);
        }
        src.resize(nx, 0.0);
        h.resize(nx, 0.0);
        e.resize(nx, 0.0);
        for (s, sp) in species.iter().enumerate() {
            let c = &conc[s][..];
            let op = Operator::new(g, sp, self.schemes.form);
            for j in rows.clone() {
                let p0 = j * nx;
                let local = (j - rows.start) * nx;
                let out = &mut outs[s][local..local + nx];
                let crow = &c[p0..p0 + nx];
                let row_rates = reactions.map(|_| &rates[s][local..local + nx]);
                let src = self.row_source(c, sp, j, row_rates, src, flux);
                let h = self.row_step(sp, p0, h, e);
                if !self.diffuse {
                    sources_only(out, crow, h, src, self.add_c);
                    continue;
                }
                let general = |first| General {
                    op: &op,
                    c,
                    j,
                    first,
                };
                if j == 0 || j == g.ny - 1 {
                    dispatch(out, crow, h, src, general(0), 0..nx);
                    continue;
                }
                dispatch(out, crow, h, src, general(0), 0..1);
                dispatch(out, crow, h, src, general(nx - 1), nx - 1..nx);
                self.interior(s, j, c, sp, &op, (h, src), out, faces);
            }
        }
    }

    /// The sources of row j (R and the advection -div(v c)) into `src`, or `None` when there
    /// are none; `rates` is R on the row.
    #[inline(always)]
    fn row_source<'s>(
        &self,
        c: &[f64],
        sp: &SpeciesInputs,
        j: usize,
        rates: Option<&[f64]>,
        src: &'s mut [f64],
        flux: &mut Vec<f64>,
    ) -> Option<&'s [f64]> {
        if rates.is_none() && !sp.advected {
            return None;
        }
        match rates {
            Some(r) => src.copy_from_slice(r),
            None => src.fill(0.0),
        }
        if sp.advected
            && let Some(v) = &self.velocity
        {
            advection::add_row(&self.grid, self.schemes.advection, c, v, j, src, flux);
        }
        Some(src)
    }

    /// How the row starting at node p0 steps: forward Euler, or the exponential update with
    /// the species' decay rate (per node in `h` and `e`).
    #[inline(always)]
    fn row_step<'s>(
        &self,
        sp: &SpeciesInputs<'s>,
        p0: usize,
        h: &'s mut [f64],
        e: &'s mut [f64],
    ) -> Step<'s> {
        let nx = self.grid.nx;
        let exponential = self.schemes.reaction == ReactionScheme::Exponential;
        match (exponential, sp.decay) {
            (false, _) => Step::Euler(self.dt),
            (true, NodeValues::Uniform(k)) => {
                Step::Exp((-k * self.dt).exp(), k, exponential_step(k, self.dt))
            }
            (true, NodeValues::PerNode(k)) => {
                let k = &k[p0..p0 + nx];
                for ((hi, ei), ki) in h.iter_mut().zip(e.iter_mut()).zip(k) {
                    *hi = exponential_step(*ki, self.dt);
                    *ei = (-ki * self.dt).exp();
                }
                Step::ExpRow(e, k, h)
            }
        }
    }

    /// The interior nodes 1 .. nx - 1 of row j (not on the first or last row) with the flat
    /// loop of the species' diffusion variant; `c` is the whole field.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn interior(
        &self,
        s: usize,
        j: usize,
        c: &[f64],
        sp: &SpeciesInputs,
        op: &Operator,
        (h, src): (Step, Option<&[f64]>),
        out: &mut [f64],
        faces: &mut Faces,
    ) {
        let g = &self.grid;
        let nx = g.nx;
        let p0 = j * nx;
        let crow = &c[p0..p0 + nx];
        // Every neighbour row sliced to length m.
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
                faces.row(s, j, nx, d, kx, ky);
                let (fw, fe) = (&faces.fx[..m], &faces.fx[1..m + 1]);
                let (fs, fnn) = (&faces.fs[1..m + 1], &faces.fnorth[1..m + 1]);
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

/// The reaction rates of every species at the nodes `first .. first + len` into `rates`.
#[inline(always)]
fn block_rates(
    r: &dyn Reactions,
    conc: &[Vec<f64>],
    t: f64,
    first: usize,
    len: usize,
    rates: &mut Vec<Vec<f64>>,
) {
    rates.resize_with(conc.len(), Vec::new);
    let cs: Vec<&[f64]> = conc.iter().map(|c| &c[first..first + len]).collect();
    let mut out: Vec<&mut [f64]> = rates
        .iter_mut()
        .map(|v| {
            v.resize(len, 0.0);
            &mut v[..]
        })
        .collect();
    r.rates(t, first, &cs, &mut out);
}

/// The pass without diffusion: c + h S (`add_c`), or h S alone (ADI with forward-Euler
/// reactions).
#[inline(always)]
fn sources_only(out: &mut [f64], crow: &[f64], h: Step, src: Option<&[f64]>, add_c: bool) {
    if add_c {
        dispatch(out, crow, h, src, NoLap, 0..crow.len());
        return;
    }
    let src = src.unwrap_or(&[]);
    for (i, o) in out.iter_mut().enumerate() {
        let hi = match h {
            Step::Euler(h) | Step::Exp(_, _, h) => h,
            Step::ExpRow(_, _, h) => h[i],
        };
        *o = hi * src.get(i).copied().unwrap_or(0.0);
    }
}

/// [`Pass::block`] compiled for the baseline and, on x86-64, again with AVX2 (chosen at run
/// time by the processor's features; `multiversion` does the detection and the call).
#[multiversion::multiversion(targets("x86_64+avx2"))]
#[allow(clippy::too_many_arguments)]
fn block_multiversioned(
    pass: &Pass,
    conc: &[Vec<f64>],
    species: &[SpeciesInputs],
    reactions: Option<&dyn Reactions>,
    t: f64,
    rows: Range<usize>,
    outs: &mut [&mut [f64]],
    sc: &mut Scratch,
) {
    pass.block_any(conc, species, reactions, t, rows, outs, sc)
}
