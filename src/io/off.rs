//! Reader and writer for Object File Format (`.off`) tissue files, the tissue
//! input of the PolyMorph / PolyHoop C++ programs.
//!
//! # Format
//!
//! ```text
//! # comment lines (and blank lines) may appear anywhere; `#` starts a comment
//! OFF
//! nv nf ne            # ne (edge count) is ignored and may be 0 or omitted
//! x y z               # nv vertex lines; z is the phase (0 or 1)
//! ...
//! k i1 i2 ... ik      # nf face lines, 0-based vertex indices
//! ...
//! ```
//!
//! Every face becomes one cell polygon. A polygon's phase is the z of its first
//! vertex, rounded (it must round to 0 or 1). Vertices are copied per polygon:
//! a vertex shared by two faces is duplicated, so that every polygon owns its
//! vertices, as PolyHoop does. Faces given clockwise are re-oriented to
//! counter-clockwise (keeping their first vertex first) with a warning.
//!
//! The reader validates thoroughly: every problem is reported as an
//! [`OffError`] naming the 1-based line and the reason, with a hint where one
//! helps. Polygons must have at least 3 distinct vertices, a non-zero area and
//! no self-intersections (two non-adjacent edges that cross or touch).
//!
//! Numbering in messages: vertices and faces are numbered from 0, in file
//! order, like the vertex indices in the face lines; line numbers start at 1.

use super::atomic::ReplaceError;
use std::fmt::{self, Write as _};
use std::io::{self, Write as _};
use std::path::Path;

mod tissue;

pub use tissue::{OffError, OffTissue, OffWarning};

/// A polygon whose |signed area| is at most this times the square of its
/// bounding-box size (the larger of width and height) counts as zero-area.
pub const ZERO_AREA_TOLERANCE: f64 = 1e-14;

/// What is wrong with a polygon (see [`check_polygon`]). Vertex and edge
/// numbers are positions within the polygon; edge `i` runs from vertex `i` to
/// vertex `(i + 1) % n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PolygonDefect {
    TooFewVertices { count: usize },
    NonFinite { vertex: usize },
    CoincidentVertices { a: usize, b: usize },
    SelfIntersection { edge_a: usize, edge_b: usize },
    ZeroArea { area: f64, size: f64 },
}

impl fmt::Display for PolygonDefect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PolygonDefect::TooFewVertices { count } => {
                write!(f, "polygon has {count} vertices; at least 3 are needed")
            }
            PolygonDefect::NonFinite { vertex } => {
                write!(f, "vertex {vertex} has a non-finite coordinate")
            }
            PolygonDefect::CoincidentVertices { a, b } => {
                write!(f, "vertices {a} and {b} are at the same position")
            }
            PolygonDefect::SelfIntersection { edge_a, edge_b } => {
                write!(
                    f,
                    "edges {edge_a} and {edge_b} cross or touch (self-intersecting polygon)"
                )
            }
            PolygonDefect::ZeroArea { area, size } => {
                write!(
                    f,
                    "polygon has zero area (|area| = {}, bounding box size {})",
                    short_num(area.abs()),
                    short_num(size)
                )
            }
        }
    }
}

/// A number for messages: plain for ordinary magnitudes, else scientific.
fn short_num(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// The reader's name for [`crate::geometry::polygon_area`].
pub use crate::geometry::polygon_area as signed_area;

/// Checks that a polygon is a valid cell: at least 3 vertices, finite
/// coordinates, no two vertices at the same position, no two non-adjacent
/// edges crossing or touching, and a non-zero area (|area| >
/// [`ZERO_AREA_TOLERANCE`] × bounding-box size²). Returns the signed area
/// (negative for clockwise polygons, which are otherwise accepted).
///
/// The self-intersection test is O(n²) per polygon with a bounding-box reject.
pub fn check_polygon(x: &[f64], y: &[f64]) -> Result<f64, PolygonDefect> {
    PolygonChecker::default().check(x, y)
}

/// [`check_polygon`] with reusable scratch buffers.
#[derive(Default)]
struct PolygonChecker {
    order: Vec<usize>,
    boxes: Vec<[f64; 4]>,
}

impl PolygonChecker {
    fn check(&mut self, x: &[f64], y: &[f64]) -> Result<f64, PolygonDefect> {
        assert_eq!(
            x.len(),
            y.len(),
            "polygon x and y must have the same length"
        );
        let n = x.len();
        if n < 3 {
            return Err(PolygonDefect::TooFewVertices { count: n });
        }
        if let Some(vertex) = (0..n).find(|&i| !x[i].is_finite() || !y[i].is_finite()) {
            return Err(PolygonDefect::NonFinite { vertex });
        }

        // Coincident vertices: sort by position, compare neighbours.
        // (`+ 0.0` maps -0.0 to 0.0 so that the two zeros sort together.)
        self.order.clear();
        self.order.extend(0..n);
        self.order.sort_unstable_by(|&a, &b| {
            (x[a] + 0.0)
                .total_cmp(&(x[b] + 0.0))
                .then((y[a] + 0.0).total_cmp(&(y[b] + 0.0)))
        });
        for w in self.order.windows(2) {
            let (a, b) = (w[0], w[1]);
            if x[a] == x[b] && y[a] == y[b] {
                return Err(PolygonDefect::CoincidentVertices {
                    a: a.min(b),
                    b: a.max(b),
                });
            }
        }

        // Self-intersection: every pair of non-adjacent edges.
        self.boxes.clear();
        for i in 0..n {
            let j = if i + 1 == n { 0 } else { i + 1 };
            self.boxes.push([
                x[i].min(x[j]),
                x[i].max(x[j]),
                y[i].min(y[j]),
                y[i].max(y[j]),
            ]);
        }
        for i in 0..n {
            let bi = self.boxes[i];
            let i1 = if i + 1 == n { 0 } else { i + 1 };
            // Edge n-1 is adjacent to edge 0.
            let last = if i == 0 { n - 1 } else { n };
            for j in (i + 2)..last {
                let bj = self.boxes[j];
                if bj[0] > bi[1] || bj[1] < bi[0] || bj[2] > bi[3] || bj[3] < bi[2] {
                    continue;
                }
                let j1 = if j + 1 == n { 0 } else { j + 1 };
                if segments_touch((x[i], y[i]), (x[i1], y[i1]), (x[j], y[j]), (x[j1], y[j1])) {
                    return Err(PolygonDefect::SelfIntersection {
                        edge_a: i,
                        edge_b: j,
                    });
                }
            }
        }

        let area = signed_area(x, y);
        let (mut x_min, mut x_max, mut y_min, mut y_max) = (x[0], x[0], y[0], y[0]);
        for (&xi, &yi) in x.iter().zip(y) {
            x_min = x_min.min(xi);
            x_max = x_max.max(xi);
            y_min = y_min.min(yi);
            y_max = y_max.max(yi);
        }
        let size = (x_max - x_min).max(y_max - y_min);
        if area.abs() <= ZERO_AREA_TOLERANCE * size * size {
            return Err(PolygonDefect::ZeroArea { area, size });
        }
        Ok(area)
    }
}

type Pt = (f64, f64);

/// Twice the signed area of triangle (a, b, c): > 0 if c is left of a→b.
fn orient(a: Pt, b: Pt, c: Pt) -> f64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

/// Whether p, known to be collinear with segment a-b, lies on it.
fn within(a: Pt, b: Pt, p: Pt) -> bool {
    p.0 >= a.0.min(b.0) && p.0 <= a.0.max(b.0) && p.1 >= a.1.min(b.1) && p.1 <= a.1.max(b.1)
}

/// Whether closed segments p1-p2 and p3-p4 intersect (cross, touch or overlap).
fn segments_touch(p1: Pt, p2: Pt, p3: Pt, p4: Pt) -> bool {
    let d1 = orient(p3, p4, p1);
    let d2 = orient(p3, p4, p2);
    let d3 = orient(p1, p2, p3);
    let d4 = orient(p1, p2, p4);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && within(p3, p4, p1))
        || (d2 == 0.0 && within(p3, p4, p2))
        || (d3 == 0.0 && within(p1, p2, p3))
        || (d4 == 0.0 && within(p1, p2, p4))
}

/// Non-blank lines with comments (from `#` to the end of the line) removed.
struct Records<'a> {
    lines: std::str::Lines<'a>,
    /// Number of the last line read (1-based); after the end, the line count.
    line: usize,
}

impl<'a> Records<'a> {
    fn new(text: &'a str) -> Self {
        Records {
            lines: text.lines(),
            line: 0,
        }
    }

    /// The next line with content: (1-based line number, content).
    fn next_record(&mut self) -> Option<(usize, &'a str)> {
        for raw in self.lines.by_ref() {
            self.line += 1;
            let content = match raw.find('#') {
                Some(i) => &raw[..i],
                None => raw,
            };
            if !content.trim().is_empty() {
                return Some((self.line, content));
            }
        }
        None
    }

    /// Line number to report for an unexpected end of file (at least 1).
    fn last_line(&self) -> usize {
        self.line.max(1)
    }
}

/// "1 vertex", "2 vertices": `n` and the singular or plural word.
fn count(n: usize, singular: &str, plural: &str) -> String {
    if n == 1 {
        format!("{n} {singular}")
    } else {
        format!("{n} {plural}")
    }
}

fn header_error(path: &str, line: usize, found: &str) -> OffError {
    // The file may be anything (a path in a model can name any file): its content is shown
    // only when it is a short word, never a line of someone's secrets.
    let word = found.len() <= 12
        && found
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_.+-".contains(&b));
    let err = if word {
        OffError::new(
            path,
            line,
            format!("expected `OFF` header, found `{found}`"),
        )
    } else {
        OffError::new(
            path,
            line,
            "expected `OFF` header: this is not a tissue file (its first line is not shown)",
        )
    };
    if found.eq_ignore_ascii_case("off") {
        err.with_help("the header keyword is case-sensitive: write `OFF`")
    } else if found.ends_with("OFF") {
        err.with_help(
            "only plain `OFF` files are supported (no colours, normals, texture coordinates or 4D vertices)",
        )
    } else if found.parse::<f64>().is_ok() {
        err.with_help("the file must start with a line `OFF` (before the counts `nv nf ne`)")
    } else {
        err.with_help(
            "a tissue file starts with a line `OFF`, then `nv nf ne`, vertex lines and face lines",
        )
    }
}

/// Parses the counts line `nv nf [ne]` into (nv, nf).
fn parse_counts(path: &str, line: usize, tokens: &[&str]) -> Result<(usize, usize), OffError> {
    const NAMES: [&str; 3] = ["vertex count nv", "face count nf", "edge count ne"];
    const FORMAT_HELP: &str = "after `OFF` comes a line `nv nf ne`: the numbers of vertices, faces and edges \
                               (the edge count is ignored and may be 0)";
    if tokens.first() == Some(&"BINARY") {
        return Err(
            OffError::new(path, line, "binary OFF files are not supported")
                .with_help("save the tissue as a text (ASCII) .off file"),
        );
    }
    let mut counts = [0usize; 3];
    for (k, tok) in tokens.iter().enumerate() {
        if k == 3 {
            return Err(OffError::new(
                path,
                line,
                format!("unexpected `{tok}` after the counts `nv nf ne`"),
            )
            .with_help(FORMAT_HELP));
        }
        counts[k] = tok.parse::<usize>().map_err(|_| {
            OffError::new(
                path,
                line,
                format!("bad {}: `{tok}` is not a non-negative integer", NAMES[k]),
            )
            .with_help(FORMAT_HELP)
        })?;
    }
    if tokens.len() < 2 {
        return Err(OffError::new(
            path,
            line,
            "missing face count nf: expected a line `nv nf ne`",
        )
        .with_help(FORMAT_HELP));
    }
    Ok((counts[0], counts[1]))
}

/// Parses the text of a .off tissue file. `path` is only used in errors.
pub fn parse_off(text: &str, path: &str) -> Result<(OffTissue, Vec<OffWarning>), OffError> {
    parse_faces(text, path).map(|(t, w, _)| (t, w))
}

/// [`parse_off`], and then the file as a tissue: no cell may lie on another (see
/// [`overlapping_cells`]). [`read_off`] reads files this way.
pub fn parse_tissue(text: &str, path: &str) -> Result<(OffTissue, Vec<OffWarning>), OffError> {
    let (tissue, warnings, face_lines) = parse_faces(text, path)?;
    if let Some((p, q)) = overlapping_cells(&tissue) {
        return Err(OffError::new(
            path,
            face_lines[q],
            format!(
                "face {q} overlaps face {p} (on line {}): the centre of one lies inside the other",
                face_lines[p]
            ),
        )
        .with_help(
            "cells are separate polygons side by side; remove the duplicated face or move it",
        ));
    }
    Ok((tissue, warnings))
}

/// [`parse_off`] with the line of every face.
fn parse_faces(
    text: &str,
    path: &str,
) -> Result<(OffTissue, Vec<OffWarning>, Vec<usize>), OffError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = Records::new(text);
    let (nv, nf) = parse_header(&mut records, path)?;
    let vertices = parse_vertices(&mut records, path, nv, text.len())?;
    let faces = parse_polygons(&mut records, path, &vertices, nf, text.len())?;
    if let Some((line, content)) = records.next_record() {
        let tok = content.split_whitespace().next().unwrap_or_default();
        return Err(OffError::new(
            path,
            line,
            format!("unexpected `{tok}` after the last face"),
        )
        .with_help(format!(
            "the header declares nf = {nf} faces; remove the extra lines or correct the face count"
        )));
    }
    Ok(faces)
}

/// The `OFF` header and the counts (on its line or the next): (nv, nf).
fn parse_header(records: &mut Records, path: &str) -> Result<(usize, usize), OffError> {
    let Some((header_line, content)) = records.next_record() else {
        return Err(OffError::new(
            path,
            records.last_line(),
            "tissue file is empty: expected an `OFF` header",
        )
        .with_help(
            "a tissue file starts with a line `OFF`, then `nv nf ne`, vertex lines and face lines",
        ));
    };
    let mut tokens = content.split_whitespace();
    let first = tokens.next().unwrap_or_default();
    if first != "OFF" {
        return Err(header_error(path, header_line, first));
    }
    let rest: Vec<&str> = tokens.collect();
    let (counts_line, count_tokens) = if rest.is_empty() {
        match records.next_record() {
            Some((line, content)) => (line, content.split_whitespace().collect()),
            None => {
                return Err(OffError::new(
                    path,
                    records.last_line(),
                    "file ends after the `OFF` header: expected the counts `nv nf ne`",
                )
                .with_help(
                    "after `OFF` comes a line `nv nf ne`: the numbers of vertices, faces and edges",
                ));
            }
        }
    } else {
        (header_line, rest)
    };
    parse_counts(path, counts_line, &count_tokens)
}

/// The vertex lines: coordinates and the phase (z) of each vertex.
struct Vertices {
    x: Vec<f64>,
    y: Vec<f64>,
    phase: Vec<u8>,
}

/// The `nv` vertex lines after the counts.
fn parse_vertices(
    records: &mut Records,
    path: &str,
    nv: usize,
    text_len: usize,
) -> Result<Vertices, OffError> {
    let capacity = nv.min(text_len / 6 + 1);
    let mut v = Vertices {
        x: Vec::with_capacity(capacity),
        y: Vec::with_capacity(capacity),
        phase: Vec::with_capacity(capacity),
    };
    for i in 0..nv {
        let Some((line, content)) = records.next_record() else {
            return Err(OffError::new(path, records.last_line(), format!("file ends after {i} of {nv} vertices"))
                .with_help(format!("the header declares nv = {nv} vertices; add the missing vertex lines or correct the count")));
        };
        let (x, y, phase) = parse_vertex(path, line, content, i, nv)?;
        v.x.push(x);
        v.y.push(y);
        v.phase.push(phase);
    }
    Ok(v)
}

/// Vertex line `i`, `x y z`: its coordinates and its phase (z, 0 or 1).
fn parse_vertex(
    path: &str,
    line: usize,
    content: &str,
    i: usize,
    nv: usize,
) -> Result<(f64, f64, u8), OffError> {
    let mut tokens = content.split_whitespace();
    let mut coords = [0.0f64; 3];
    for (c, name) in ["x", "y", "z"].into_iter().enumerate() {
        let Some(tok) = tokens.next() else {
            return Err(OffError::new(
                path,
                line,
                format!(
                    "vertex {i} has only {}: expected `x y z`",
                    count(c, "coordinate", "coordinates")
                ),
            )
            .with_help("every vertex line is `x y z`, where z is the cell phase (0 or 1)"));
        };
        let value: f64 = tok.parse().map_err(|_| {
            OffError::new(
                path,
                line,
                format!("`{tok}` is not a number ({name} coordinate of vertex {i})"),
            )
        })?;
        if !value.is_finite() {
            return Err(OffError::new(
                path,
                line,
                format!("{name} coordinate of vertex {i} is `{tok}`, which is not finite"),
            )
            .with_help("coordinates must be finite numbers (no NaN or infinity)"));
        }
        coords[c] = value;
    }
    if let Some(extra) = tokens.next() {
        return Err(OffError::new(path, line, format!("unexpected `{extra}` after the coordinates of vertex {i}"))
            .with_help(format!(
                "a vertex line is exactly `x y z`; if this is a face line, the header's vertex count nv = {nv} is too large"
            )));
    }
    let z = coords[2].round();
    let phase = if z == 0.0 {
        0
    } else if z == 1.0 {
        1
    } else {
        return Err(OffError::new(
            path,
            line,
            format!(
                "vertex {i} has z = {}; z is the cell phase and must be 0 or 1",
                coords[2]
            ),
        )
        .with_help("a polygon takes its phase from the z of its first vertex, rounded to 0 or 1"));
    };
    Ok((coords[0], coords[1], phase))
}

/// The `nf` face lines after the vertices, as cells: the tissue, its warnings and the line
/// of every face.
fn parse_polygons(
    records: &mut Records,
    path: &str,
    vertices: &Vertices,
    nf: usize,
    text_len: usize,
) -> Result<(OffTissue, Vec<OffWarning>, Vec<usize>), OffError> {
    let nv = vertices.x.len();
    let mut tissue = OffTissue::new();
    tissue.phase.reserve(nf.min(text_len / 8 + 1));
    tissue.offsets.reserve(nf.min(text_len / 8 + 1));
    let mut warnings = Vec::new();
    let mut indices: Vec<usize> = Vec::new();
    let mut used_by: Vec<usize> = vec![usize::MAX; nv]; // last face that used each vertex
    let mut checker = PolygonChecker::default();
    let mut face_lines: Vec<usize> = Vec::new();
    let range_text = if nv == 0 {
        "the file has no vertices".to_string()
    } else {
        format!(
            "indices run from 0 to {} (the file has {})",
            nv - 1,
            count(nv, "vertex", "vertices")
        )
    };
    for f in 0..nf {
        let Some((line, content)) = records.next_record() else {
            return Err(OffError::new(path, records.last_line(), format!("file ends after {f} of {nf} faces"))
                .with_help(format!("the header declares nf = {nf} faces; add the missing face lines or correct the count")));
        };
        let face = FaceLine { path, line, f, nv };
        face.indices(content, &range_text, &mut used_by, &mut indices)?;
        face.push(&mut tissue, &mut warnings, &mut checker, vertices, &indices)?;
        face_lines.push(line);
    }
    Ok((tissue, warnings, face_lines))
}

/// Face `f` of a file with `nv` vertices, on `line`.
struct FaceLine<'a> {
    path: &'a str,
    line: usize,
    f: usize,
    nv: usize,
}

impl FaceLine<'_> {
    /// Reads the line `k i1 ... ik` into `indices`; `used_by` holds the last face that used
    /// each vertex, so a vertex used twice by one face is found in one pass.
    fn indices(
        &self,
        content: &str,
        range_text: &str,
        used_by: &mut [usize],
        indices: &mut Vec<usize>,
    ) -> Result<(), OffError> {
        let FaceLine { path, line, f, nv } = *self;
        let mut tokens = content.split_whitespace();
        let k_tok = tokens.next().unwrap_or_default();
        let k: usize = k_tok.parse().map_err(|_| {
            let err = OffError::new(
                path,
                line,
                format!("bad vertex count `{k_tok}` for face {f}: expected a non-negative integer"),
            );
            if k_tok.parse::<f64>().is_ok() {
                err.with_help(format!(
                    "a face line is `k i1 ... ik`; if this is a vertex line, the header's vertex count nv = {nv} is too small"
                ))
            } else {
                err.with_help("a face line is `k i1 ... ik`: the number of vertices, then their 0-based indices")
            }
        })?;
        if k < 3 {
            return Err(OffError::new(
                path,
                line,
                format!(
                    "face {f} has {}; a polygon needs at least 3",
                    count(k, "vertex", "vertices")
                ),
            )
            .with_help("every face is a cell polygon with at least 3 vertices"));
        }
        indices.clear();
        for j in 0..k {
            let Some(tok) = tokens.next() else {
                return Err(OffError::new(
                    path,
                    line,
                    format!("face {f} declares {k} vertices but lists only {j}"),
                )
                .with_help(
                    "a face line is `k i1 ... ik`: k must equal the number of indices that follow",
                ));
            };
            let v = self.index(tok, range_text)?;
            if used_by[v] == f {
                return Err(
                    OffError::new(path, line, format!("face {f} uses vertex {v} twice"))
                        .with_help("a polygon must visit each of its vertices exactly once"),
                );
            }
            used_by[v] = f;
            indices.push(v);
        }
        if let Some(extra) = tokens.next() {
            let n_extra = 1 + tokens.count();
            return Err(OffError::new(
                path,
                line,
                format!(
                    "face {f} has {} after its {k} vertex indices, starting with `{extra}`",
                    count(n_extra, "extra token", "extra tokens")
                ),
            )
            .with_help("per-face colours and other data are not supported; remove them (or correct the face's vertex count k)"));
        }
        Ok(())
    }

    /// One vertex index of the face, checked against the vertex count.
    fn index(&self, tok: &str, range_text: &str) -> Result<usize, OffError> {
        let FaceLine { path, line, f, nv } = *self;
        let out_of_range = |v: &dyn fmt::Display| {
            OffError::new(
                path,
                line,
                format!("vertex index {v} of face {f} is out of range: {range_text}"),
            )
            .with_help("vertex indices are 0-based: the first vertex line is vertex 0")
        };
        match tok.parse::<usize>() {
            Ok(v) if v >= nv => Err(out_of_range(&v)),
            Ok(v) => Ok(v),
            Err(_) if tok.parse::<i128>().is_ok() => Err(out_of_range(&tok)),
            Err(_) => Err(OffError::new(
                path,
                line,
                format!(
                    "`{tok}` is not a vertex index (face {f}): expected a non-negative integer"
                ),
            )),
        }
    }

    /// Appends the face with vertices `indices` to the tissue as a counter-clockwise cell that
    /// takes the phase of its first vertex; a clockwise face is turned, with a warning.
    fn push(
        &self,
        tissue: &mut OffTissue,
        warnings: &mut Vec<OffWarning>,
        checker: &mut PolygonChecker,
        v: &Vertices,
        indices: &[usize],
    ) -> Result<(), OffError> {
        let FaceLine { path, line, f, .. } = *self;
        let start = tissue.x.len();
        for &i in indices {
            tissue.x.push(v.x[i]);
            tissue.y.push(v.y[i]);
        }
        let phase = v.phase[indices[0]];
        if let Some(&other) = indices.iter().find(|&&i| v.phase[i] != phase) {
            warnings.push(OffWarning {
                line,
                message: format!(
                    "face {f} mixes phases: its first vertex {} has phase {phase} but vertex {other} has phase {}; \
                     the cell takes phase {phase}",
                    indices[0], v.phase[other]
                ),
            });
        }
        let area = match checker.check(&tissue.x[start..], &tissue.y[start..]) {
            Ok(area) => area,
            Err(defect) => return Err(face_error(path, line, f, indices, &v.x, &v.y, defect)),
        };
        if area < 0.0 {
            tissue.x[start + 1..].reverse();
            tissue.y[start + 1..].reverse();
            warnings.push(OffWarning {
                line,
                message: format!("face {f} is clockwise; re-oriented to counter-clockwise"),
            });
        }
        tissue.offsets.push(tissue.x.len());
        tissue.phase.push(phase);
        Ok(())
    }
}

/// The first pair of cells (p < q, by q then p) of which one's centroid lies inside the
/// other: a duplicated face or cells stacked on each other. Candidates come from a sweep over
/// the bounding boxes sorted by their left edge, so a sheet costs about its neighbour pairs.
fn overlapping_cells(t: &OffTissue) -> Option<(usize, usize)> {
    let n = t.cell_count();
    let boxes: Vec<[f64; 4]> = (0..n)
        .map(|p| {
            let (x, y) = t.polygon(p);
            let fold = |v: &[f64]| {
                v.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                        (lo.min(a), hi.max(a))
                    })
            };
            let ((x0, x1), (y0, y1)) = (fold(x), fold(y));
            [x0, x1, y0, y1]
        })
        .collect();
    let centre = |p: usize| {
        let (x, y) = t.polygon(p);
        let m = x.len();
        let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for i in 0..m {
            let j = (i + 1) % m;
            let w = x[i] * y[j] - x[j] * y[i];
            a += w;
            cx += (x[i] + x[j]) * w;
            cy += (y[i] + y[j]) * w;
        }
        (cx / (3.0 * a), cy / (3.0 * a))
    };
    let inside = |p: usize, (px, py): (f64, f64)| {
        let (x, y) = t.polygon(p);
        let m = x.len();
        let mut odd = false;
        for i in 0..m {
            let j = (i + 1) % m;
            if (y[i] > py) != (y[j] > py) && px < x[i] + (py - y[i]) * (x[j] - x[i]) / (y[j] - y[i])
            {
                odd = !odd;
            }
        }
        odd
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]).then(a.cmp(&b)));
    let mut first: Option<(usize, usize)> = None;
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if boxes[b][0] > boxes[a][1] {
                break;
            }
            if boxes[b][2] > boxes[a][3] || boxes[a][2] > boxes[b][3] {
                continue;
            }
            if inside(a, centre(b)) || inside(b, centre(a)) {
                let pair = (a.min(b), a.max(b));
                if first.is_none_or(|f| (pair.1, pair.0) < (f.1, f.0)) {
                    first = Some(pair);
                }
            }
        }
    }
    first
}

/// An error for a face whose polygon is invalid, naming file vertex indices.
fn face_error(
    path: &str,
    line: usize,
    f: usize,
    indices: &[usize],
    vx: &[f64],
    vy: &[f64],
    defect: PolygonDefect,
) -> OffError {
    let n = indices.len();
    let edge = |e: usize| format!("{}-{}", indices[e], indices[(e + 1) % n]);
    match defect {
        PolygonDefect::CoincidentVertices { a, b } => {
            let (ia, ib) = (indices[a], indices[b]);
            OffError::new(
                path,
                line,
                format!(
                    "face {f} has two vertices at the same position: vertices {ia} and {ib} are both at ({}, {})",
                    vx[ia], vy[ia]
                ),
            )
            .with_help("remove the duplicate vertex from the face")
        }
        PolygonDefect::SelfIntersection { edge_a, edge_b } => OffError::new(
            path,
            line,
            format!(
                "face {f} is self-intersecting: its edges {} and {} cross or touch",
                edge(edge_a),
                edge(edge_b)
            ),
        )
        .with_help("list the vertices in order around the cell boundary; a polygon must not cross or touch itself"),
        PolygonDefect::ZeroArea { area, size } => OffError::new(
            path,
            line,
            format!(
                "face {f} has zero area (|area| = {} for a bounding box of size {})",
                short_num(area.abs()),
                short_num(size)
            ),
        )
        .with_help("its vertices are (nearly) collinear"),
        // Ruled out while parsing (k >= 3, finite coordinates).
        other => OffError::new(path, line, format!("face {f}: {other}")),
    }
}

/// Removes the " (os error N)" suffix of an I/O error message.
fn io_reason(e: &io::Error) -> String {
    let s = e.to_string();
    match s.rfind(" (os error ") {
        Some(i) if s.ends_with(')') => s[..i].to_string(),
        _ => s,
    }
}

/// Reads and parses a .off tissue file. A missing or unreadable file gives an
/// [`OffError`] with line 0.
pub fn read_off(path: &Path) -> Result<(OffTissue, Vec<OffWarning>), OffError> {
    let shown = path.display().to_string();
    let bytes = super::read_input(path).map_err(|e| {
        let err = OffError::new(
            &shown,
            0,
            format!("cannot read tissue file {shown}: {}", io_reason(&e)),
        );
        match e.kind() {
            io::ErrorKind::NotFound => {
                err.with_help("check the file name and the folder it is looked for in")
            }
            io::ErrorKind::PermissionDenied => err.with_help("check the file's permissions"),
            io::ErrorKind::IsADirectory => {
                err.with_help("the path names a folder, not a .off file")
            }
            _ => err,
        }
    })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..valid]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        OffError::new(&shown, line, "tissue file is not valid UTF-8 text")
            .with_help("a .off tissue file must be plain text (binary OFF is not supported)")
    })?;
    parse_tissue(&text, &shown)
}

/// Writes a tissue as .off text: each polygon's vertices in order (a vertex
/// line `x y phase` per polygon vertex, floats in shortest round-trip form),
/// then one face line per polygon. Parsing the result gives back an identical
/// tissue, provided the tissue is valid (phases 0 or 1; polygons simple,
/// counter-clockwise, with non-zero area). Only the vertices referenced by
/// `offsets` are written.
pub fn write_off(t: &OffTissue) -> String {
    let cells = t.cell_count();
    let nv = t.offsets.last().map_or(0, |&end| end - t.offsets[0]);
    let mut s = String::with_capacity(64 + 48 * nv + 8 * cells);
    let _ = writeln!(
        s,
        "# PolyMorph tissue: {}, {} (each cell owns its vertices)",
        count(cells, "cell", "cells"),
        count(nv, "vertex", "vertices")
    );
    s.push_str("OFF\n");
    let _ = writeln!(s, "{nv} {cells} 0");
    for p in 0..cells {
        let z = t.phase[p];
        for v in t.offsets[p]..t.offsets[p + 1] {
            let _ = writeln!(s, "{:?} {:?} {z}", t.x[v], t.y[v]);
        }
    }
    let base = t.offsets.first().copied().unwrap_or(0);
    for p in 0..cells {
        let (a, b) = (t.offsets[p], t.offsets[p + 1]);
        let _ = write!(s, "{}", b - a);
        for v in a..b {
            let _ = write!(s, " {}", v - base);
        }
        s.push('\n');
    }
    s
}

/// Writes [`write_off`]'s text to `path` atomically: the text goes to a
/// temporary file in the same folder, which is then renamed over `path`.
pub fn write_off_file(t: &OffTissue, path: &Path) -> io::Result<()> {
    let written = super::atomic::replace(path, |w| w.write_all(write_off(t).as_bytes()));
    written.map_err(|e| match e {
        ReplaceError::NoFileName => io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "cannot write tissue file {}: not a file path",
                path.display()
            ),
        ),
        ReplaceError::Io(e) => io::Error::new(
            e.kind(),
            format!(
                "cannot write tissue file {}: {}",
                path.display(),
                io_reason(&e)
            ),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use std::ffi::OsString;

    const SQUARE: &str = "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";

    fn parse(text: &str) -> (OffTissue, Vec<OffWarning>) {
        match parse_off(text, "t.off") {
            Ok(r) => r,
            Err(e) => panic!("unexpected error: {e} (help: {:?})", e.help),
        }
    }

    #[track_caller]
    fn assert_err(text: &str, line: usize, needle: &str) -> OffError {
        let err = match parse_off(text, "t.off") {
            Ok(_) => panic!("expected an error containing {needle:?}, but the file parsed"),
            Err(e) => e,
        };
        assert_eq!(err.path, "t.off");
        assert!(
            err.message.contains(needle),
            "message {:?} lacks {needle:?}",
            err.message
        );
        assert_eq!(err.line, line, "wrong line for {:?}", err.message);
        assert_eq!(err.to_string(), format!("t.off:{line}: {}", err.message));
        err
    }

    fn circle_off(n: usize, r: f64, cx: f64, cy: f64) -> String {
        let mut s = format!("OFF\n{n} 1 0\n");
        for i in 0..n {
            let a = 2.0 * PI * i as f64 / n as f64;
            s += &format!("{:?} {:?} 0\n", cx + r * a.cos(), cy + r * a.sin());
        }
        s += &n.to_string();
        for i in 0..n {
            s += &format!(" {i}");
        }
        s + "\n"
    }

    #[test]
    fn parses_square() {
        let (t, w) = parse(SQUARE);
        assert!(w.is_empty());
        assert_eq!(t.cell_count(), 1);
        assert_eq!(t.vertex_count(), 4);
        assert_eq!(t.offsets, vec![0, 4]);
        assert_eq!(t.phase, vec![0]);
        let (x, y) = t.polygon(0);
        assert_eq!(x, &[0.0, 1.0, 1.0, 0.0]);
        assert_eq!(y, &[0.0, 0.0, 1.0, 1.0]);
        assert_eq!(signed_area(x, y), 1.0);
    }

    #[test]
    fn rejects_missing_header() {
        let e = assert_err("4 1 0\n0 0 0\n", 1, "expected `OFF` header, found `4`");
        assert!(e.help.unwrap().contains("start with a line `OFF`"));
        assert_err("# a comment\n\n4 1 0\n", 3, "expected `OFF` header");
    }

    #[test]
    fn rejects_incorrect_header() {
        let e = assert_err("COFF\n3 1 0\n", 1, "found `COFF`");
        assert!(e.help.unwrap().contains("plain `OFF`"));
        let e = assert_err("off\n3 1 0\n", 1, "found `off`");
        assert!(e.help.unwrap().contains("case-sensitive"));
        assert_err("PLY\n", 1, "found `PLY`");
        assert_err("OFF BINARY\n", 1, "binary OFF files are not supported");
    }

    #[test]
    fn rejects_empty_file() {
        assert_err("", 1, "tissue file is empty");
        assert_err("# nothing\n\n   \n", 3, "tissue file is empty");
    }

    #[test]
    fn rejects_bad_counts() {
        assert_err(
            "OFF\n4 x 0\n",
            2,
            "bad face count nf: `x` is not a non-negative integer",
        );
        assert_err("OFF\n-4 1 0\n", 2, "bad vertex count nv: `-4`");
        assert_err("OFF\n4 1.5 0\n", 2, "`1.5`");
        assert_err("OFF\n4 1 e\n", 2, "bad edge count ne: `e`");
        assert_err("OFF\n4 1 0 7\n", 2, "unexpected `7` after the counts");
    }

    #[test]
    fn rejects_missing_counts() {
        assert_err("OFF\n", 1, "file ends after the `OFF` header");
        assert_err("# c\nOFF\n# more\n", 3, "file ends after the `OFF` header");
        assert_err("OFF\n4\n", 2, "missing face count nf");
    }

    #[test]
    fn rejects_non_numbers() {
        let text = "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n";
        assert_err(text, 4, "`zero` is not a number (y coordinate of vertex 1)");
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 p\n3 0 1 2\n",
            5,
            "`p` is not a number (z coordinate of vertex 2)",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 one 2\n",
            6,
            "`one` is not a vertex index (face 0)",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1.0 2\n",
            6,
            "`1.0` is not a vertex index",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\nthree 0 1 2\n",
            6,
            "bad vertex count `three` for face 0",
        );
    }

    #[test]
    fn rejects_short_vertex_lines() {
        let e = assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
            4,
            "vertex 1 has only 2 coordinates",
        );
        assert!(e.help.unwrap().contains("phase"));
        assert_err(
            "OFF\n3 1 0\n0 0 0 0\n",
            3,
            "unexpected `0` after the coordinates of vertex 0",
        );
    }

    #[test]
    fn rejects_missing_vertices() {
        assert_err(
            "OFF\n4 1 0\n0 0 0\n1 0 0\n# end\n",
            5,
            "file ends after 2 of 4 vertices",
        );
        assert_err("OFF\n4 1 0\n", 2, "file ends after 0 of 4 vertices");
        // Too many vertices declared: the face line is read as a vertex.
        let e = assert_err(
            "OFF\n5 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
            7,
            "unexpected `2` after the coordinates",
        );
        assert!(e.help.unwrap().contains("nv = 5 is too large"));
    }

    #[test]
    fn rejects_missing_faces() {
        let text = SQUARE.replace("4 1 0", "4 2 0");
        assert_err(&text, 7, "file ends after 1 of 2 faces");
        assert_err(
            &format!("{text}# trailing comment\n\n"),
            9,
            "file ends after 1 of 2 faces",
        );
        // Too few vertices declared: a vertex line is read as a face.
        assert_err(
            &SQUARE.replace("4 1 0", "3 1 0"),
            6,
            "face 0 has 0 vertices",
        );
        let e = assert_err(
            "OFF\n2 1 0\n0 0 0\n1 0 0\n0.5 1 0\n3 0 1 2\n",
            5,
            "bad vertex count `0.5`",
        );
        assert!(e.help.unwrap().contains("nv = 2 is too small"));
    }

    #[test]
    fn rejects_non_finite_coordinates() {
        assert_err(
            "OFF\n3 1 0\n0 0 0\nNaN 0 0\n0 1 0\n3 0 1 2\n",
            4,
            "x coordinate of vertex 1 is `NaN`, which is not finite",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n",
            4,
            "is `inf`, which is not finite",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n-infinity 1 0\n3 0 1 2\n",
            5,
            "not finite",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 1e999 0\n0 1 0\n3 0 1 2\n",
            4,
            "`1e999`, which is not finite",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n",
            4,
            "z coordinate of vertex 1",
        );
    }

    #[test]
    fn rejects_bad_phase() {
        let e = assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 2\n0 1 0\n3 0 1 2\n",
            4,
            "vertex 1 has z = 2; z is the cell phase and must be 0 or 1",
        );
        assert!(e.help.is_some());
        assert_err("OFF\n3 1 0\n0 0 -1\n1 0 0\n0 1 0\n3 0 1 2\n", 3, "z = -1");
        // z is rounded.
        let (t, w) = parse("OFF\n3 1 0\n0 0 0.9\n1 0 1.2\n0 1 1\n3 0 1 2\n");
        assert_eq!(t.phase, vec![1]);
        assert!(w.is_empty());
    }

    #[test]
    fn phase_from_first_vertex_with_mixed_warning() {
        let (t, w) = parse("OFF\n3 1 0\n0 0 1\n1 0 0\n0 1 1\n3 0 1 2\n");
        assert_eq!(t.phase, vec![1]);
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].line, 6);
        assert!(
            w[0].message.contains("face 0 mixes phases"),
            "{}",
            w[0].message
        );
    }

    #[test]
    fn rejects_face_with_fewer_than_3_vertices() {
        let e = assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n",
            6,
            "face 0 has 2 vertices; a polygon needs at least 3",
        );
        assert!(e.help.is_some());
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1 0\n",
            6,
            "face 0 has 1 vertex;",
        );
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n0\n",
            6,
            "face 0 has 0 vertices;",
        );
    }

    #[test]
    fn rejects_face_listing_too_few_indices() {
        assert_err(
            "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2\n",
            7,
            "face 0 declares 4 vertices but lists only 3",
        );
    }

    #[test]
    fn rejects_index_out_of_range() {
        let e = assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 7"),
            7,
            "vertex index 7 of face 0 is out of range",
        );
        assert!(e.message.contains("from 0 to 3"), "{}", e.message);
        assert!(e.help.unwrap().contains("0-based"));
        assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 4"),
            7,
            "from 0 to 3 (the file has 4 vertices)",
        );
        assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 -1 1 2 3"),
            7,
            "vertex index -1 of face 0 is out of range",
        );
        assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 99999999999999999999999"),
            7,
            "out of range",
        );
        assert_err("OFF\n0 1 0\n3 0 1 2\n", 3, "the file has no vertices");
    }

    #[test]
    fn rejects_repeated_vertex() {
        let e = assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 1"),
            7,
            "face 0 uses vertex 1 twice",
        );
        assert!(e.help.is_some());
        // The same vertex in two different faces is fine.
        let (t, _) = parse("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
        assert_eq!(t.cell_count(), 2);
    }

    #[test]
    fn rejects_coincident_vertices() {
        let text = "OFF\n5 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n1 0 0\n5 0 1 4 2 3\n";
        assert_err(
            text,
            8,
            "face 0 has two vertices at the same position: vertices 1 and 4 are both at (1, 0)",
        );
    }

    #[test]
    fn rejects_zero_area() {
        let e = assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n",
            6,
            "face 0 has zero area",
        );
        assert!(e.help.unwrap().contains("collinear"));
        // Nearly collinear relative to the bounding box.
        assert_err(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n2 1e-15 0\n3 0 1 2\n",
            6,
            "zero area",
        );
        // A thin sliver is still a polygon; so is a tiny (but well-shaped) one.
        parse("OFF\n3 1 0\n0 0 0\n1 0 0\n0.5 1e-6 0\n3 0 1 2\n");
        parse("OFF\n3 1 0\n0 0 0\n1e-100 0 0\n0 1e-100 0\n3 0 1 2\n");
    }

    #[test]
    fn rejects_overlapping_faces_and_keeps_touching_ones() {
        // Two unit squares sharing an edge: fine (cells may touch).
        let side = "OFF\n6 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n4 0 1 2 3\n4 1 4 5 2\n";
        assert_eq!(parse(side).0.cell_count(), 2);
        assert_eq!(parse_tissue(side, "t.off").unwrap().0.cell_count(), 2);
        // The same face twice.
        let twice = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n4 0 1 2 3\n";
        assert_eq!(parse(twice).0.cell_count(), 2, "as a format it is valid");
        let e = parse_tissue(twice, "t.off").unwrap_err();
        assert_eq!(e.line, 8);
        assert!(
            e.message.contains("face 1 overlaps face 0 (on line 7)"),
            "{e}"
        );
        assert!(e.help.as_deref().unwrap().contains("duplicated face"));
        // A small square inside a large one, listed first.
        let nested = "OFF\n8 2 0\n0.4 0.4 0\n0.6 0.4 0\n0.6 0.6 0\n0.4 0.6 0\n\
                      0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n4 4 5 6 7\n";
        let e = parse_tissue(nested, "t.off").unwrap_err();
        assert!(
            e.line == 12 && e.message.contains("face 1 overlaps face 0"),
            "{e}"
        );
    }

    #[test]
    fn rejects_self_intersection() {
        // Bow tie: edges 0-1 and 2-3 cross at (0.5, 0.5).
        let text = "OFF\n4 1 0\n0 0 0\n1 1 0\n1 0 0\n0 1 0\n4 0 1 2 3\n";
        let e = assert_err(
            text,
            7,
            "face 0 is self-intersecting: its edges 0-1 and 2-3 cross or touch",
        );
        assert!(e.help.is_some());
        // Vertex 3 touches the non-adjacent edge 0-1.
        let text = "OFF\n4 1 0\n0 0 0\n2 0 0\n2 2 0\n1 0 0\n4 0 1 2 3\n";
        assert_err(
            text,
            7,
            "face 0 is self-intersecting: its edges 0-1 and 2-3",
        );
        // Second face of the file, with file vertex indices in the message.
        let text = "OFF\n8 2 0\n0 0 0\n1 0 0\n0 1 0\n5 5 0\n7 7 0\n5 7 0\n7 5 0\n9 9 0\n3 0 1 2\n4 3 4 6 5\n";
        assert_err(
            text,
            12,
            "face 1 is self-intersecting: its edges 3-4 and 6-5",
        );
        // Collinear overlap of non-adjacent edges (a fold back).
        let text = "OFF\n4 1 0\n0 0 0\n3 0 0\n1 0 0\n1 1 0\n4 0 1 2 3\n";
        assert_err(text, 7, "self-intersecting");
    }

    #[test]
    fn rejects_trailing_junk() {
        let e = assert_err(
            &format!("{SQUARE}junk\n"),
            8,
            "unexpected `junk` after the last face",
        );
        assert!(e.help.unwrap().contains("nf = 1"));
        assert_err(
            &format!("{SQUARE}# ok\n\n3 0 1 2\n"),
            10,
            "unexpected `3` after the last face",
        );
    }

    #[test]
    fn rejects_extra_tokens_after_face() {
        let e = assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 3 255 0 0"),
            7,
            "face 0 has 3 extra tokens after its 4 vertex indices, starting with `255`",
        );
        assert!(e.help.unwrap().contains("colours"));
        assert_err(
            &SQUARE.replace("4 0 1 2 3", "4 0 1 2 3 x"),
            7,
            "1 extra token after",
        );
    }

    #[test]
    fn reorients_clockwise_faces() {
        let text = "OFF\n4 2 0\n0 0 0\n0 1 0\n1 1 0\n1 0 0\n# second face is clockwise\n3 0 3 2\n4 0 1 2 3\n";
        let (t, w) = parse(text);
        assert_eq!(
            w,
            vec![OffWarning {
                line: 9,
                message: "face 1 is clockwise; re-oriented to counter-clockwise".into()
            }]
        );
        let (x, y) = t.polygon(1);
        assert_eq!(x, &[0.0, 1.0, 1.0, 0.0]);
        assert_eq!(y, &[0.0, 0.0, 1.0, 1.0]);
        assert_eq!(signed_area(x, y), 1.0);
        let (x, y) = t.polygon(0);
        assert_eq!((x, y), (&[0.0, 1.0, 1.0][..], &[0.0, 0.0, 1.0][..]));
    }

    #[test]
    fn round_trip() {
        let mut text = String::from("OFF\n11 3 0\n");
        for (x, y, z) in [
            (0.1, 1.0 / 3.0, 0),
            (2.5e17, -7.0, 0),
            (-1e-7, 123456.789, 0),
            (5.0, 5.0, 1),
            (6.0, 5.0, 1),
            (6.0, 6.000000000000001, 1),
            (5.0, 6.0, 1),
            (-0.0, 1e-160, 0),
            (1e-150, 1e-160, 0),
            (0.0, 1e-150, 0),
            (0.0, 0.0, 0),
        ] {
            text += &format!("{x:e} {y:e} {z}\n");
        }
        text += "3 0 1 2\n4 6 5 4 3\n3 7 8 9\n";
        let (t, w) = parse(&text);
        assert_eq!(w.len(), 1); // face 1 is clockwise
        assert_eq!(t.cell_count(), 3);
        assert_eq!(t.phase, vec![0, 1, 0]);
        let written = write_off(&t);
        let (t2, w2) = parse(&written);
        assert!(w2.is_empty());
        assert_eq!(t2, t);
        assert_eq!(write_off(&t2), written);
        // Bit-exact coordinates.
        assert!(
            t.x.iter()
                .zip(&t2.x)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        // The empty tissue too.
        let (e, _) = parse(&write_off(&OffTissue::new()));
        assert_eq!(e, OffTissue::new());
    }

    #[test]
    fn unit_circle_40() {
        let (t, w) = parse(&circle_off(40, 1.0, 0.0, 0.0));
        assert!(w.is_empty());
        assert_eq!((t.cell_count(), t.vertex_count()), (1, 40));
        let (x, y) = t.polygon(0);
        let expected = 40.0 / 2.0 * (2.0 * PI / 40.0).sin();
        assert!(
            (signed_area(x, y) - expected).abs() < 1e-12,
            "{}",
            signed_area(x, y)
        );
        assert_eq!((x[0], y[0]), (1.0, 0.0));
    }

    #[test]
    fn model_single_cell() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/single_cell.off");
        let (t, w) = read_off(&path).unwrap();
        assert!(w.is_empty());
        assert_eq!(
            (t.cell_count(), t.vertex_count(), t.phase.clone()),
            (1, 40, vec![0])
        );
        let (x, y) = t.polygon(0);
        assert_eq!((x[0], y[0]), (1.0, 0.0));
        for (xi, yi) in x.iter().zip(y) {
            assert!((xi.hypot(*yi) - 1.0).abs() < 1e-15);
        }
        let expected = 20.0 * (2.0 * PI / 40.0).sin();
        assert!((signed_area(x, y) - expected).abs() < 1e-12);
    }

    #[test]
    fn accepts_comments_blank_lines_and_any_whitespace() {
        let text = "\u{feff}# tissue\n\n  # indented comment\nOFF # header\n\n# counts next\n4\t1   0\r\n\
                    0 0 0 # origin\r\n\n1\t0\t0\n  1 1 0  \n# between vertices\n0 1 0\n\n# the face\n4 0 1\t2 3 # ccw\n\n# end\n";
        let (t, w) = parse(text);
        assert!(w.is_empty());
        let (t2, _) = parse(SQUARE);
        assert_eq!(t, t2);
        // Counts on the header line.
        let (t3, _) = parse(&SQUARE.replace("OFF\n4 1 0", "OFF 4 1 0"));
        assert_eq!(t3, t2);
        // Edge count may be omitted.
        let (t4, _) = parse(&SQUARE.replace("4 1 0", "4 1"));
        assert_eq!(t4, t2);
    }

    #[test]
    fn empty_tissue_and_unreferenced_vertices() {
        let (t, w) = parse("OFF\n0 0 0\n");
        assert!(w.is_empty());
        assert_eq!(t, OffTissue::new());
        assert_eq!((t.cell_count(), t.vertex_count()), (0, 0));
        let (t, _) = parse("OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n");
        assert_eq!(t.cell_count(), 0);
        let (t, _) = parse("OFF\n5 1 0\n9 9 1\n0 0 0\n1 0 0\n0 1 0\n7 7 2e-1\n3 1 2 3\n");
        assert_eq!((t.cell_count(), t.vertex_count()), (1, 3));
    }

    #[test]
    fn shared_vertices_are_duplicated() {
        let (t, _) = parse("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 1\n0 1 0\n3 0 1 2\n3 2 3 0\n");
        assert_eq!(t.offsets, vec![0, 3, 6]);
        assert_eq!(t.x, vec![0.0, 1.0, 1.0, 1.0, 0.0, 0.0]);
        assert_eq!(t.y, vec![0.0, 0.0, 1.0, 1.0, 1.0, 0.0]);
        assert_eq!(t.phase, vec![0, 1]);
    }

    #[test]
    fn read_missing_file() {
        let err = read_off(Path::new("/nonexistent/dir/tissue.off")).unwrap_err();
        assert_eq!(err.line, 0);
        assert_eq!(err.path, "/nonexistent/dir/tissue.off");
        assert_eq!(
            err.message,
            "cannot read tissue file /nonexistent/dir/tissue.off: No such file or directory"
        );
        // The reader does not know which folder a caller resolved the path against, so its
        // help names none (the model checker names the model's folder).
        let help = err.help.unwrap();
        assert!(!help.contains("current directory"), "{help}");
        assert!(help.contains("folder"), "{help}");
    }

    fn temp_dir(tag: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("polymorph-off-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn write_and_read_file() {
        let dir = temp_dir("rw");
        let path = dir.join("tissue.off");
        let (t, _) = parse(&circle_off(12, 2.5, 1.0 / 3.0, -4.0));
        write_off_file(&t, &path).unwrap();
        write_off_file(&t, &path).unwrap(); // overwrites
        let (t2, w) = read_off(&path).unwrap();
        assert!(w.is_empty());
        assert_eq!(t2, t);
        let entries: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            entries,
            vec![OsString::from("tissue.off")],
            "temporary file left behind"
        );
        // Writing into a missing folder fails and names the file.
        let err = write_off_file(&t, &dir.join("missing/tissue.off")).unwrap_err();
        assert!(
            err.to_string().contains("cannot write tissue file"),
            "{err}"
        );
        // Invalid UTF-8 is reported with its line.
        let bad = dir.join("bad.off");
        std::fs::write(&bad, b"OFF\n3 1 0\n0 0 \xff\n").unwrap();
        let err = read_off(&bad).unwrap_err();
        assert_eq!(err.line, 3);
        assert!(err.message.contains("not valid UTF-8"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn check_polygon_directly() {
        assert_eq!(check_polygon(&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0]), Ok(0.5));
        assert_eq!(check_polygon(&[0.0, 0.0, 1.0], &[0.0, 1.0, 0.0]), Ok(-0.5));
        assert_eq!(
            check_polygon(&[0.0, 1.0], &[0.0, 0.0]),
            Err(PolygonDefect::TooFewVertices { count: 2 })
        );
        assert_eq!(
            check_polygon(&[0.0, 1.0, f64::NAN], &[0.0, 0.0, 1.0]),
            Err(PolygonDefect::NonFinite { vertex: 2 })
        );
        assert_eq!(
            check_polygon(&[0.0, 1.0, -0.0, 0.5], &[0.0, 0.0, 0.0, 1.0]),
            Err(PolygonDefect::CoincidentVertices { a: 0, b: 2 })
        );
        assert!(matches!(
            check_polygon(&[0.0, 1.0, 1.0, 0.0], &[0.0, 1.0, 0.0, 1.0]),
            Err(PolygonDefect::SelfIntersection {
                edge_a: 0,
                edge_b: 2
            })
        ));
        assert_eq!(signed_area(&[0.0, 1.0], &[0.0, 1.0]), 0.0);
        // Far from the origin the area is still accurate.
        let x = [1e8, 1e8 + 1.0, 1e8 + 1.0, 1e8];
        let y = [1e8, 1e8, 1e8 + 1.0, 1e8 + 1.0];
        assert_eq!(signed_area(&x, &y), 1.0);
    }

    #[test]
    fn large_tissue_10k_cells_of_100_vertices() {
        let mut t = OffTissue::new();
        let n = 100;
        for c in 0..10_000 {
            let (cx, cy) = ((c % 100) as f64 * 2.5, (c / 100) as f64 * 2.5);
            let x: Vec<f64> = (0..n)
                .map(|i| cx + (2.0 * PI * i as f64 / n as f64).cos())
                .collect();
            let y: Vec<f64> = (0..n)
                .map(|i| cy + (2.0 * PI * i as f64 / n as f64).sin())
                .collect();
            t.push_polygon(&x, &y, (c % 2) as u8);
        }
        let text = write_off(&t);
        let start = std::time::Instant::now();
        let (t2, w) = parse(&text);
        let elapsed = start.elapsed();
        assert!(w.is_empty());
        assert_eq!(t2, t);
        assert!(elapsed.as_secs_f64() < 30.0, "parsing took {elapsed:?}");
    }
}
