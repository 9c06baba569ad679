//! The `time` and `domain` blocks: the steps and frames of the run, and the grid.

use super::state::{Checker, err};
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind, Setting, Span};
use crate::text::{digits, plural, short};
use std::collections::HashMap;

/// A grid spacing close to `h` that divides `width` into a whole number of cells and is short
/// to write (0.3125 rather than 0.30303...), with that number of cells.
fn nice_spacing(width: f64, h: f64) -> (f64, u64) {
    let n = (width / h).round().clamp(1.0, 1e12) as u64;
    // Short when it has at most four significant digits.
    let short_enough = |cells: u64| {
        let g = width / cells as f64;
        let shortened: f64 = format!("{g:.3e}").parse().unwrap_or(f64::NAN);
        ((shortened - g).abs() <= 1e-12 * g.abs()).then_some((g, cells))
    };
    // The nearest cell counts first, a bounded search either side.
    for d in 0..=n.min(1000) {
        let below = n.checked_sub(d).filter(|&c| c >= 1).and_then(short_enough);
        let above = short_enough(n + d);
        match (below, above) {
            (Some(x), Some(y)) => {
                return if (x.0 - h).abs() <= (y.0 - h).abs() {
                    x
                } else {
                    y
                };
            }
            (Some(x), None) | (None, Some(x)) => return x,
            (None, None) => {}
        }
    }
    (width / n as f64, n)
}

/// The divisor of `n` nearest to `d` (the smaller on a tie), searched a bounded distance
/// either side; `n` itself when `d` exceeds it, 1 when nothing is near.
pub(super) fn nearest_divisor(n: u64, d: u64) -> u64 {
    if d >= n {
        return n.max(1);
    }
    for k in 0..=100_000u64 {
        if let Some(lo) = d
            .checked_sub(k)
            .filter(|&lo| lo >= 1 && n.is_multiple_of(lo))
        {
            return lo;
        }
        let hi = d + k;
        if hi <= n && n.is_multiple_of(hi) {
            return hi;
        }
    }
    1
}

impl Checker<'_> {
    pub(super) fn time(
        &mut self,
        item: Option<&ast::Item>,
        output: Option<&ast::Item>,
    ) -> Option<Time> {
        let Some(item) = item else {
            self.report(
                err("pm::missing-block", "the model has no `time` block")
                    .at(self.model_span, "this model has no `time` block")
                    .help("add e.g. `time { dt = 1e-4; end = 10; frames = 100 }`"),
            );
            return None;
        };
        let ItemKind::Time(settings) = &item.kind else {
            return None;
        };
        let s = self.settings(settings, &["dt", "end", "steps", "frames"], "time");
        let suggested = std::mem::take(&mut self.suggested);
        let dt = self.const_setting(s.get("dt"));
        if s.get("dt").is_none() && !suggested.iter().any(|k| k == "dt") {
            self.report(
                err(
                    "pm::missing-setting",
                    "`time` does not set the time step `dt`",
                )
                .at(item.head, "in this block")
                .help("add e.g. `dt = 1e-4`"),
            );
        }
        let dt = self.positive(
            dt,
            "the time step `dt`",
            "use a small positive time step, e.g. `dt = 1e-4`",
        )?;
        let steps = self.steps(&s, item.head, dt, &suggested)?;
        let (frames, every) = self.frames(&s, output, steps)?;
        Some(Time {
            dt,
            end: steps as f64 * dt,
            steps,
            frames,
            every,
        })
    }

    /// The number of steps: `steps`, or `end` when it is a whole number of steps dt.
    fn steps(
        &mut self,
        s: &HashMap<String, &Setting>,
        head: Span,
        dt: f64,
        suggested: &[String],
    ) -> Option<u64> {
        let end = self.const_setting(s.get("end"));
        let steps_v = self.const_setting(s.get("steps"));
        let steps = match (end, steps_v) {
            (Some(_), Some(_)) => {
                self.report(
                    err("pm::conflict", "`time` sets both `end` and `steps`")
                        .at(s["steps"].key.span, "the number of steps")
                        .also(s["end"].key.span, "the end time")
                        .help("give either the end time or the number of steps"),
                );
                return None;
            }
            (Some((e, span)), None) => {
                if e <= 0.0 || !e.is_finite() {
                    let d = err(
                        "pm::out-of-range",
                        format!("the end time must be positive, but it is {}", short(e)),
                    )
                    .at(span, "not positive")
                    .help("simulations run forward from t = 0, e.g. `end = 10`");
                    let d = self.with_param_origin(d, span);
                    self.report(d);
                    return None;
                }
                let n = e / dt;
                let r = n.round();
                if (n - r).abs() > 1e-6 * r.max(1.0) || r < 1.0 {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!(
                                "the end time {} is not a whole number of time steps dt = {}: it is {}",
                                short(e),
                                short(dt),
                                plural(digits(n, 8), "step")
                            ),
                        )
                        .at(span, "not a multiple of dt")
                        .help(format!(
                            "use `end = {}` or `steps = {}`",
                            short(r.max(1.0) * dt),
                            r.max(1.0)
                        )),
                    );
                    return None;
                }
                if r > 1e15 {
                    self.report(
                        err("pm::out-of-range", format!("{r} time steps are too many"))
                            .at(span, "here"),
                    );
                    return None;
                }
                r as u64
            }
            (None, Some(_)) => self.whole(steps_v, "`steps`")?,
            (None, None) => {
                if suggested.iter().any(|k| k == "end" || k == "steps") {
                    return None;
                }
                self.report(
                    err(
                        "pm::missing-setting",
                        "`time` gives neither `end` nor `steps`",
                    )
                    .at(head, "in this block")
                    .help("add e.g. `end = 10`"),
                );
                return None;
            }
        };
        Some(steps)
    }

    /// The frames and the steps between them, from `time.frames` or `output.every`, or both
    /// when they agree; 100 frames when they divide the steps, else 1.
    fn frames(
        &mut self,
        s: &HashMap<String, &Setting>,
        output: Option<&ast::Item>,
        steps: u64,
    ) -> Option<(u64, u64)> {
        let frames = s.get("frames").and_then(|_| {
            let v = self.const_setting(s.get("frames"));
            self.whole(v, "`frames`")
                .map(|f| (f, s["frames"].value.span))
        });
        let every = output.and_then(|o| match &o.kind {
            ItemKind::Output { settings, .. } => settings.iter().find(|s| s.key.name == "every"),
            _ => None,
        });
        let every = every.and_then(|e| {
            let v = self
                .const_expr(&e.value, "`every`")
                .map(|v| (v, e.value.span));
            self.whole(v, "`every`").map(|n| (n, e.value.span))
        });
        let (frames, every) = match (frames, every) {
            (Some((f, fspan)), Some((e, espan))) => {
                if f.checked_mul(e) != Some(steps) {
                    self.report(
                        err(
                            "pm::conflict",
                            format!(
                                "{} every {} do not make the {} of the run",
                                plural(f, "frame"),
                                plural(e, "step"),
                                plural(steps, "step")
                            ),
                        )
                        .at(fspan, "frames")
                        .also(espan, "every")
                        .help("give only one of `time.frames` and `output.every`, or make frames x every = steps"),
                    );
                    return None;
                }
                (f, e)
            }
            (Some((f, span)), None) => {
                if steps % f != 0 {
                    self.report(
                        err(
                            "pm::conflict",
                            format!(
                                "{} cannot be split into {f} equal frames",
                                plural(steps, "step")
                            ),
                        )
                        .at(span, "frames")
                        .help("choose a number of frames that divides the number of steps"),
                    );
                    return None;
                }
                (f, steps / f)
            }
            (None, Some((e, span))) => {
                if !steps.is_multiple_of(e) {
                    // The divisor of `steps` nearest to `e` (below it first), for the hint.
                    let near = nearest_divisor(steps, e);
                    let why = if e > steps {
                        format!(
                            "`every = {e}` is more than the {} of the run",
                            plural(steps, "step")
                        )
                    } else {
                        format!(
                            "`every = {e}` does not divide the {} of the run",
                            plural(steps, "step")
                        )
                    };
                    self.report(
                        err("pm::conflict", why)
                            .at(span, "steps between frames")
                            .help(format!(
                                "choose a number of steps between frames that divides the number of steps, e.g. `every = {near}` ({}), or give `time.frames` instead",
                                plural(steps / near, "frame")
                            )),
                    );
                    return None;
                }
                (steps / e, e)
            }
            (None, None) => {
                let f = if steps % 100 == 0 { 100 } else { 1 };
                (f, steps / f)
            }
        };
        Some((frames, every))
    }

    pub(super) fn domain(&mut self, item: Option<&ast::Item>) -> Option<Domain> {
        let Some(item) = item else {
            self.report(
                err("pm::missing-block", "the model has no `domain` block")
                    .at(self.model_span, "this model has no `domain` block")
                    .help("add e.g. `domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }`"),
            );
            return None;
        };
        let ItemKind::Domain { ranges, settings } = &item.kind else {
            return None;
        };
        let (xr, yr) = self.domain_ranges(ranges);
        let s = self.settings(settings, &["dx", "dy"], "domain");
        let suggested = std::mem::take(&mut self.suggested);
        let x = self.axis_range(xr, "x", item.head);
        let y = self.axis_range(yr, "y", item.head);
        if s.get("dx").is_none() && !suggested.iter().any(|k| k == "dx") {
            self.report(
                err(
                    "pm::missing-setting",
                    "`domain` does not set the grid spacing `dx`",
                )
                .at(item.head, "in this block")
                .help("add e.g. `dx = 0.3`"),
            );
        }
        let dxv = self.const_setting(s.get("dx"));
        let dx = self.positive(
            dxv,
            "the grid spacing `dx`",
            "use a positive spacing, e.g. `dx = 0.3`",
        );
        let dy = match s.get("dy") {
            Some(_) => {
                let v = self.const_setting(s.get("dy"));
                self.positive(
                    v,
                    "the grid spacing `dy`",
                    "use a positive spacing, or leave `dy` out to use `dx`",
                )
            }
            None => dx,
        };
        let (x, y, dx, dy) = (x?, y?, dx?, dy?);
        let dy_given = s.contains_key("dy");
        let dx_span = s.get("dx").map(|s| s.value.span).unwrap_or(item.head);
        let dy_span = s.get("dy").map(|s| s.value.span).unwrap_or(dx_span);
        // Without `dy`, a width and a height that dx fails alike are one mistake, reported once
        // for both.
        let same = !dy_given && ((x.1 - x.0) - (y.1 - y.0)).abs() <= 1e-12 * (x.1 - x.0).abs();
        let x_axis = if same { "width and height" } else { "width" };
        let nx = self.grid_nodes(x, dx, (x_axis, "dx"), dx_span, dy_given);
        let ny = if nx.is_none() && same {
            None
        } else {
            let name = if dy_given { "dy" } else { "dx" };
            self.grid_nodes(y, dy, ("height", name), dy_span, dy_given)
        };
        let (Some(nx), Some(ny)) = (nx, ny) else {
            return None;
        };
        if (nx as f64) * (ny as f64) > 1e9 {
            self.report(
                err(
                    "pm::out-of-range",
                    format!("the grid of {nx} x {ny} nodes is too large"),
                )
                .at(dx_span, "too fine")
                .help("use a coarser spacing"),
            );
            return None;
        }
        Some(Domain {
            x0: x.0,
            x1: x.1,
            y0: y.0,
            y1: y.1,
            dx,
            dy,
            nx,
            ny,
        })
    }

    /// The `x` and `y` ranges of the domain, each given once.
    fn domain_ranges<'r>(
        &mut self,
        ranges: &'r [ast::RangeSetting],
    ) -> (Option<&'r ast::RangeSetting>, Option<&'r ast::RangeSetting>) {
        let mut xr = None;
        let mut yr = None;
        for r in ranges {
            let slot = match r.key.name.as_str() {
                "x" => &mut xr,
                "y" => &mut yr,
                other => {
                    let d = err(
                        "pm::unknown-setting",
                        format!("`{other}` is not a range of `domain`"),
                    )
                    .at(r.key.span, "unknown range")
                    .help("the domain has the ranges `x = lo .. hi` and `y = lo .. hi`");
                    self.report(d);
                    continue;
                }
            };
            if slot.is_some() {
                self.report(
                    err(
                        "pm::duplicate-setting",
                        format!("the `{}` range is given twice", r.key.name),
                    )
                    .at(r.key.span, "given again here"),
                );
                continue;
            }
            *slot = Some(r);
        }
        (xr, yr)
    }

    /// One range of the domain, `lo .. hi` with lo below hi.
    fn axis_range(
        &mut self,
        r: Option<&ast::RangeSetting>,
        axis: &str,
        head: Span,
    ) -> Option<(f64, f64)> {
        let Some(r) = r else {
            self.report(
                err(
                    "pm::missing-setting",
                    format!("`domain` does not give the {axis} range"),
                )
                .at(head, "in this block")
                .help(format!("add e.g. `{axis} = -15 .. 15`")),
            );
            return None;
        };
        let lo = self.const_expr(&r.lo, "a domain bound");
        let hi = self.const_expr(&r.hi, "a domain bound");
        let (lo, hi) = (lo?, hi?);
        if hi <= lo {
            self.report(
                err(
                    "pm::out-of-range",
                    format!("the {axis} range {lo} .. {hi} is empty"),
                )
                .at(r.span, "the upper bound must exceed the lower")
                .help(format!(
                    "write it as `{axis} = {} .. {}`",
                    lo.min(hi),
                    lo.max(hi).max(lo.min(hi) + 1.0)
                )),
            );
            return None;
        }
        Some((lo, hi))
    }

    /// The grid nodes along one side, `(lo, hi)`, when the spacing `h` divides it; `axis` and
    /// `name` say which side and spacing (`("width", "dx")`).
    fn grid_nodes(
        &mut self,
        (lo, hi): (f64, f64),
        h: f64,
        (axis, name): (&str, &str),
        span: Span,
        dy_given: bool,
    ) -> Option<usize> {
        let w = hi - lo;
        let n = w / h;
        let r = n.round();
        if (n - r).abs() > 1e-6 * r.max(1.0) || r < 1.0 {
            let (good, cells) = nice_spacing(w, h);
            let shared = if axis == "height" && !dy_given {
                " (`dy` is `dx` when not given)"
            } else {
                ""
            };
            let (is, it) = if axis.contains(" and ") {
                ("are", "each is")
            } else {
                ("is", "it is")
            };
            self.report(
                    err(
                        "pm::out-of-range",
                        format!(
                            "the domain's {axis} {} {is} not a whole number of grid spacings {name} = {}{shared}: {it} {}",
                            short(w),
                            short(h),
                            plural(digits(n, 6), "spacing")
                        ),
                    )
                    .at(span, "does not divide the domain")
                    .help(format!(
                        "use e.g. `{name} = {}` ({}), or change the domain",
                        short(good),
                        plural(cells, "spacing")
                    )),
                );
            return None;
        }
        Some(r as usize + 1)
    }
}
