//! Advection-dilution -div(v c) in conservative flux form.
//!
//! Face velocities are the mean of the two nodes' velocities; the face value of c is the
//! upwind node's (first order), the upwind value plus a limited half slope (van Leer or
//! minmod: second order where c is smooth, no new extrema), or the mean of the two nodes
//! (central, the seed's choice, which oscillates once v dx / D exceeds 2). On the domain edge
//! the flux is v c of the edge node itself, and edge nodes own half a control volume, so the
//! total changes only by what crosses the edges.

use super::grid::Grid;
use super::inputs::Velocity;
use crate::ir::model::AdvectionScheme;

/// Van Leer's limited slope: the harmonic mean of the two one-sided differences.
#[inline(always)]
fn van_leer(a: f64, b: f64) -> f64 {
    if a * b > 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}

/// Minmod: the smaller one-sided difference, zero at an extremum.
#[inline(always)]
fn minmod(a: f64, b: f64) -> f64 {
    if a * b > 0.0 {
        if a.abs() < b.abs() { a } else { b }
    } else {
        0.0
    }
}

/// Flux u c_face through the face between nodes `l` and `r`; `ll` and `rr` are their outer
/// neighbours (the node itself where there is none: first order next to an edge).
#[inline(always)]
pub fn face_flux(scheme: AdvectionScheme, u: f64, ll: f64, l: f64, r: f64, rr: f64) -> f64 {
    if scheme == AdvectionScheme::Central {
        return u * 0.5 * (l + r);
    }
    let (uu, up, dn) = if u >= 0.0 { (ll, l, r) } else { (rr, r, l) };
    let slope = match scheme {
        AdvectionScheme::Upwind | AdvectionScheme::Central => 0.0,
        AdvectionScheme::VanLeer => van_leer(up - uu, dn - up),
        AdvectionScheme::Minmod => minmod(up - uu, dn - up),
    };
    u * (up + 0.5 * slope)
}

/// Adds -div(v c) at the nodes of row j to `out` (length nx); `flux` is scratch.
pub fn add_row(
    g: &Grid,
    scheme: AdvectionScheme,
    c: &[f64],
    v: &Velocity,
    j: usize,
    out: &mut [f64],
    flux: &mut Vec<f64>,
) {
    let (nx, ny) = (g.nx, g.ny);
    let (vx, vy) = (v.vx, v.vy);
    let p0 = j * nx;
    // flux[f]: through the west face of node f (f = nx: the east edge).
    flux.resize(nx + 1, 0.0);
    flux[0] = vx[p0] * c[p0];
    for f in 1..nx {
        let (l, r) = (p0 + f - 1, p0 + f);
        let ll = if f >= 2 { c[l - 1] } else { c[l] };
        let rr = if f + 1 < nx { c[r + 1] } else { c[r] };
        flux[f] = face_flux(scheme, 0.5 * (vx[l] + vx[r]), ll, c[l], c[r], rr);
    }
    flux[nx] = vx[p0 + nx - 1] * c[p0 + nx - 1];
    let (inner_x, edge_x) = (1.0 / g.dx, 2.0 / g.dx);
    for i in 0..nx {
        let w = if i == 0 || i == nx - 1 {
            edge_x
        } else {
            inner_x
        };
        out[i] -= (flux[i + 1] - flux[i]) * w;
    }
    // y faces: the north face of row j is computed exactly as the south face of row j + 1.
    let wy = if j == 0 || j == ny - 1 {
        2.0 / g.dy
    } else {
        1.0 / g.dy
    };
    let ynode = |lo: usize| -> f64 {
        // Face between node lo and lo + nx (rows jl and jl + 1).
        let jl = lo / nx;
        let hi = lo + nx;
        let ll = if jl >= 1 { c[lo - nx] } else { c[lo] };
        let rr = if jl + 2 < ny { c[hi + nx] } else { c[hi] };
        face_flux(scheme, 0.5 * (vy[lo] + vy[hi]), ll, c[lo], c[hi], rr)
    };
    for i in 0..nx {
        let p = p0 + i;
        let north = if j == ny - 1 { vy[p] * c[p] } else { ynode(p) };
        let south = if j == 0 { vy[p] * c[p] } else { ynode(p - nx) };
        out[i] -= (north - south) * wy;
    }
}
