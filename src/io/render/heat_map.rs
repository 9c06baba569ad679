//! The grid field as a heat map, written straight into the pixels: bilinear between nodes.

use super::colours::ColourMap;
use super::layout::FrameLayout;
use super::options::RenderError;
use super::plan::Plan;
use crate::io::vtk_read::GridFrame;

/// Colours the plot's pixels by the grid field (those outside the nodes' span stay as they
/// are).
pub(super) fn draw_heat_map(
    buf: &mut [u8],
    width: u32,
    grid: &GridFrame,
    plan: &Plan,
    lay: &FrameLayout,
) -> Result<(), RenderError> {
    let Some((_, values)) = &plan.field else {
        return Ok(());
    };
    let sampler = Sampler::new(grid, values).map_err(RenderError::Invalid)?;
    let (lo, hi) = plan.field_range;
    for py in lay.top..lay.top + lay.h {
        for px in lay.left..lay.left + lay.w {
            let (x, y) = lay.to_domain(px, py);
            if let Some(v) = sampler.at(x, y) {
                put(
                    buf,
                    width,
                    px,
                    py,
                    ColourMap::Viridis.colour((v - lo) / (hi - lo)),
                );
            }
        }
    }
    Ok(())
}

/// Samples the grid field bilinearly at (x, y); `None` outside the nodes' span.
struct Sampler<'a> {
    xs: Vec<f64>,
    ys: Vec<f64>,
    flip_x: bool,
    flip_y: bool,
    nx: usize,
    v: &'a [f64],
}

impl<'a> Sampler<'a> {
    fn new(g: &GridFrame, v: &'a [f64]) -> Result<Sampler<'a>, String> {
        let axis = |a: &[f64], what: &str| -> Result<(Vec<f64>, bool), String> {
            let up = a.windows(2).all(|w| w[1] > w[0]);
            let down = a.windows(2).all(|w| w[1] < w[0]);
            if !(up || down) || a.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "the grid's {what} coordinates are not finite and strictly monotonic"
                ));
            }
            let mut s = a.to_vec();
            if !up {
                s.reverse();
            }
            Ok((s, !up))
        };
        let (xs, flip_x) = axis(&g.xs, "x")?;
        let (ys, flip_y) = axis(&g.ys, "y")?;
        Ok(Sampler {
            xs,
            ys,
            flip_x,
            flip_y,
            nx: g.nx(),
            v,
        })
    }

    /// (lower index, fraction) of `t` along a sorted axis.
    fn locate(a: &[f64], t: f64) -> Option<(usize, f64)> {
        let (lo, hi) = (a[0], a[a.len() - 1]);
        if !(t >= lo && t <= hi) {
            return None;
        }
        if a.len() == 1 {
            return Some((0, 0.0));
        }
        let k = a.partition_point(|&x| x <= t).clamp(1, a.len() - 1) - 1;
        let f = ((t - a[k]) / (a[k + 1] - a[k])).clamp(0.0, 1.0);
        Some((k, f))
    }

    fn at(&self, x: f64, y: f64) -> Option<f64> {
        let (i, fx) = Self::locate(&self.xs, x)?;
        let (j, fy) = Self::locate(&self.ys, y)?;
        let ny = self.ys.len();
        let node = |i: usize, j: usize| {
            let i = i.min(self.nx - 1);
            let j = j.min(ny - 1);
            let i = if self.flip_x { self.nx - 1 - i } else { i };
            let j = if self.flip_y { ny - 1 - j } else { j };
            self.v[j * self.nx + i]
        };
        let (i1, j1) = (i + 1, j + 1);
        let mut acc = 0.0;
        let mut wsum = 0.0;
        for (ii, jj, w) in [
            (i, j, (1.0 - fx) * (1.0 - fy)),
            (i1, j, fx * (1.0 - fy)),
            (i, j1, (1.0 - fx) * fy),
            (i1, j1, fx * fy),
        ] {
            if w > 0.0 {
                let v = node(ii, jj);
                if !v.is_finite() {
                    return Some(f64::NAN);
                }
                acc += w * v;
                wsum += w;
            }
        }
        Some(if wsum > 0.0 { acc / wsum } else { node(i, j) })
    }
}

fn put(buf: &mut [u8], width: u32, px: i32, py: i32, c: [u8; 3]) {
    let k = 3 * (py as usize * width as usize + px as usize);
    buf[k..k + 3].copy_from_slice(&c);
}
