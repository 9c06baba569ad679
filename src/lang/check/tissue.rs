//! The `tissue` block: a loaded `.off` file or a generated circle or hexagonal sheet, held
//! against the domain and the size a run can hold.

use super::state::{Checker, err, suggest};
use crate::io::off;
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind, Span};
use crate::lang::diagnostics::Diagnostic;
use crate::text::{digits, short};
use std::path::{Path, PathBuf};

/// The most vertices a generated tissue may start with (60 B each and more in the mechanics'
/// buffers: some 10 GB).
const MAX_VERTICES: f64 = 1e8;

/// An optional centre coordinate of a generated tissue (an argument not given is NaN): 0 by
/// default.
fn centre(v: f64) -> f64 {
    if v.is_nan() { 0.0 } else { v }
}

impl Checker<'_> {
    pub(super) fn tissue(
        &mut self,
        item: Option<&ast::Item>,
        domain: Option<&Domain>,
    ) -> Option<Tissue> {
        let Some(item) = item else {
            return Some(Tissue::None);
        };
        let ItemKind::Tissue(source) = &item.kind else {
            return None;
        };
        let Some(source) = source else {
            self.report(
                err("pm::missing-setting", "the `tissue` block is empty")
                    .at(item.span, "empty")
                    .help("write `load \"file.off\"`, `circle(radius: 1, vertices: 40)`, `hexagonal(rows: 4, cols: 4, size: 1)` or `none`"),
            );
            return None;
        };
        match source {
            ast::TissueSource::None(_) => Some(Tissue::None),
            ast::TissueSource::Load { path, span } => self.load_tissue(path, *span, domain),
            ast::TissueSource::Generator(call) => self.generated_tissue(call, domain),
        }
    }

    /// A tissue loaded from an `.off` file, relative to the model file's folder.
    fn load_tissue(&mut self, path: &str, span: Span, domain: Option<&Domain>) -> Option<Tissue> {
        let base = self.file.parent().unwrap_or(Path::new(""));
        let full: PathBuf = base.join(path);
        match off::read_off(&full) {
            Ok((t, warnings)) => {
                for w in warnings {
                    self.report(
                        Diagnostic::warning(
                            "pm::tissue-file",
                            format!("{}:{}: {}", full.display(), w.line, w.message),
                        )
                        .at(span, "in this file"),
                    );
                }
                if let Some(d) = domain {
                    let out =
                        t.x.iter()
                            .zip(&t.y)
                            .position(|(&x, &y)| x < d.x0 || x > d.x1 || y < d.y0 || y > d.y1);
                    if let Some(i) = out {
                        self.report(
                            err(
                                "pm::tissue-outside",
                                format!(
                                    "the tissue in `{}` reaches outside the domain: vertex ({}, {}) is not in {} .. {} x {} .. {}",
                                    path, t.x[i], t.y[i], d.x0, d.x1, d.y0, d.y1
                                ),
                            )
                            .at(span, "this tissue")
                            .help("enlarge the domain or move the tissue"),
                        );
                        return None;
                    }
                }
                Some(Tissue::Load {
                    path: full,
                    cells: t.cell_count(),
                    vertices: t.vertex_count(),
                })
            }
            Err(e) if e.line == 0 => {
                // The file cannot be read at all: say so in the model's terms, with
                // the folder the path was resolved against (the reader knows only the
                // path it was given).
                let folder = if base.as_os_str().is_empty() {
                    "(the current folder)".to_string()
                } else {
                    format!("`{}`", base.display())
                };
                let d = if !full.exists() {
                    err(
                        "pm::tissue-file",
                        format!("the tissue file `{path}` does not exist"),
                    )
                    .at(span, "no such file")
                    .help(format!(
                        "looked for `{}`: the path is relative to the model file's folder {folder}",
                        full.display()
                    ))
                } else {
                    let reason = e.message.rsplit(": ").next().unwrap_or(&e.message);
                    err(
                        "pm::tissue-file",
                        format!("cannot read the tissue file `{path}`: {reason}"),
                    )
                    .at(span, "cannot be read")
                    .help_opt(e.help.clone())
                };
                self.report(d);
                None
            }
            Err(e) => {
                let d = err("pm::tissue-file", e.to_string())
                    .at(span, "this file is invalid")
                    .help_opt(e.help.clone());
                self.report(d);
                None
            }
        }
    }

    /// A tissue that the engine generates: `circle(...)` or `hexagonal(...)`.
    fn generated_tissue(&mut self, call: &ast::Call, domain: Option<&Domain>) -> Option<Tissue> {
        let gens = ["circle", "hexagonal"];
        match call.name.name.as_str() {
            "circle" => self.circle(call, domain),
            "hexagonal" => self.hexagonal(call, domain),
            other => {
                let d = err(
                    "pm::unknown-name",
                    format!("unknown tissue generator `{other}`"),
                )
                .at(call.name.span, "not a generator")
                .help_opt(suggest(other, &gens, "the generators are"));
                self.report(d);
                None
            }
        }
    }

    /// One round cell, `circle(radius, vertices, x, y)`.
    fn circle(&mut self, call: &ast::Call, domain: Option<&Domain>) -> Option<Tissue> {
        let a = self.const_args(call, &["radius", "vertices", "x", "y"], 2)?;
        let radius = self.positive(
            Some(a[0]),
            "the circle's radius",
            "e.g. `circle(radius: 1, vertices: 40)`",
        );
        let n = self.whole(Some(a[1]), "the circle's vertex count");
        let (radius, n) = (radius?, n?);
        if n < 3 {
            self.report(
                err("pm::out-of-range", "a circle needs at least 3 vertices")
                    .at(a[1].1, "too few")
                    .help("e.g. `circle(radius: 1, vertices: 40)`"),
            );
            return None;
        }
        let (x, y) = (centre(a[2].0), centre(a[3].0));
        // The vertices lie on the circle: its bounding box is the centre
        // plus or minus the radius.
        let extent = [x - radius, x + radius, y - radius, y + radius];
        let what = format!("the circle of radius {}", short(radius));
        self.generated_inside(domain, extent, &what, (x, y), call.span)?;
        Some(Tissue::Circle {
            radius,
            vertices: n as usize,
            x,
            y,
        })
    }

    /// A sheet of hexagons, `hexagonal(rows, cols, size, x, y)`.
    fn hexagonal(&mut self, call: &ast::Call, domain: Option<&Domain>) -> Option<Tissue> {
        let a = self.const_args(call, &["rows", "cols", "size", "x", "y"], 3)?;
        let rows = self.whole(Some(a[0]), "`rows`");
        let cols = self.whole(Some(a[1]), "`cols`");
        let size = self.positive(
            Some(a[2]),
            "the cell size",
            "the size is the hexagon's circumradius, e.g. `size: 1`",
        );
        let (rows, cols, size) = (rows? as usize, cols? as usize, size?);
        let (x, y) = (centre(a[3].0), centre(a[4].0));
        // The sheet's outline as the engine generates it (the hexagons
        // touching, gap 0: the cells shrunk by the edge thickness lie inside).
        let extent = crate::mechanics::Tissue::hexagonal_extent(rows, cols, size, x, y, 0.0);
        let what = format!(
            "the hexagonal sheet of {rows} x {cols} cells of size {}",
            short(size)
        );
        self.generated_inside(domain, extent, &what, (x, y), call.span)?;
        Some(Tissue::Hexagonal {
            rows,
            cols,
            size,
            x,
            y,
        })
    }

    /// Refuses a tissue that remeshing would fill with more vertices than a run can hold:
    /// every edge is cut to at most max_edge_length before the first step.
    pub(super) fn tissue_size(&mut self, t: &Tissue, m: &Mechanics, span: Span) {
        let lmax = m.get("max_edge_length");
        if matches!(t, Tissue::None | Tissue::Load { .. }) {
            return;
        }
        let vertices = t.remeshed_vertices(lmax);
        if vertices > MAX_VERTICES {
            self.report(
                err(
                    "pm::out-of-range",
                    format!(
                        "this tissue would have about {} vertices once its edges are cut to max_edge_length = {}, more than the {MAX_VERTICES:e} a run can hold",
                        crate::text::sig3(vertices),
                        short(lmax)
                    ),
                )
                .at(span, "here")
                .help("use fewer or smaller cells, or a longer `max_edge_length` in `mechanics`"),
            );
        }
    }

    /// Whether a generated tissue's bounding box `[x0, x1, y0, y1]` lies in the domain (its
    /// edges included, as for a loaded tissue); reports it if not.
    pub(super) fn generated_inside(
        &mut self,
        domain: Option<&Domain>,
        [x0, x1, y0, y1]: [f64; 4],
        what: &str,
        (cx, cy): (f64, f64),
        span: Span,
    ) -> Option<()> {
        let Some(d) = domain else {
            return Some(());
        };
        let tol = 1e-9 * (d.x1 - d.x0).max(d.y1 - d.y0);
        if x0 >= d.x0 - tol && x1 <= d.x1 + tol && y0 >= d.y0 - tol && y1 <= d.y1 + tol {
            return Some(());
        }
        let fits = x1 - x0 <= d.x1 - d.x0 && y1 - y0 <= d.y1 - d.y0;
        let help = if fits {
            format!(
                "move it with the centre arguments `x:` and `y:` (e.g. `x: {}, y: {}`, the middle of the domain), make it smaller, or enlarge the domain",
                short((d.x0 + d.x1) / 2.0),
                short((d.y0 + d.y1) / 2.0)
            )
        } else {
            "make it smaller or enlarge the domain: it is larger than the domain".to_string()
        };
        self.report(
            err(
                "pm::tissue-outside",
                format!(
                    "{what} centred at ({}, {}) reaches outside the domain: it spans {} .. {} x {} .. {}, and the domain is {} .. {} x {} .. {}",
                    short(cx),
                    short(cy),
                    digits(x0, 4),
                    digits(x1, 4),
                    digits(y0, 4),
                    digits(y1, 4),
                    short(d.x0),
                    short(d.x1),
                    short(d.y0),
                    short(d.y1)
                ),
            )
            .at(span, "this tissue")
            .help(help),
        );
        None
    }
}
