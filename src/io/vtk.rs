//! ParaView-ready VTK XML writers: `.vtp` (cells as polygons), `.vts` (the
//! finite-difference grid as a structured grid) and `.pvd` (a time series that
//! points at those files, with the real simulation times).
//!
//! # Encoding
//!
//! Every `DataArray` is written inline with `format="binary"`: the raw
//! little-endian bytes, preceded by a `UInt64` byte count, base64-encoded as
//! one stream (header and data together, exactly as VTK's own
//! `vtkXMLWriter` does for uncompressed data). The `VTKFile` element says
//! `byte_order="LittleEndian" header_type="UInt64"`. No ascii arrays, no
//! compression, no appended section: a file is self-contained, exact (every
//! `f64` is stored bit for bit) and about 4/3 the size of the raw data.
//!
//! Coordinates and floating-point fields are `Float64`; polygon connectivity and
//! offsets are `Int64` (VTK's id type); integer fields are `Int32`. The plane is
//! z = 0, and 2-vectors are written as 3-component vectors with z = 0, so that
//! ParaView's glyph and stream tracer filters take them as they are.
//!
//! # Files
//!
//! Every writer replaces its file atomically: the text goes to a temporary file
//! in the same folder, which is flushed to disk (`fsync`) and then renamed over
//! the destination, so a reader (ParaView watching a running simulation) never
//! sees half a file. On error the temporary file is removed, and the error's
//! message names the destination path. Inputs are validated before anything is
//! created: array lengths that do not match the mesh, empty, duplicate or
//! unrepresentable names, and non-finite times are `InvalidInput` errors.

use super::atomic::{self, ReplaceError};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// A set of polygons in flat, contiguous arrays: polygon `p`'s vertices are
/// `x[offsets[p]..offsets[p+1]]` (and the same range of `y`), in order.
///
/// `offsets` has one entry more than there are polygons (an empty slice, or
/// `[0]`, means no polygons); it must not decrease and must end at most at
/// `x.len()`. Every vertex in `x`/`y` is written as a VTK point, also those
/// that no polygon uses.
#[derive(Debug, Clone, Copy)]
pub struct CellMesh<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub offsets: &'a [usize],
}

impl CellMesh<'_> {
    /// Number of polygons.
    pub fn cell_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of vertices (VTK points).
    pub fn point_count(&self) -> usize {
        self.x.len()
    }
}

/// A uniform grid of `nx * ny` nodes: node (i, j) is at
/// (`x0 + i as f64 * dx`, `y0 + j as f64 * dy`), and node arrays are row-major
/// with x fastest (node (i, j) is entry `j * nx + i`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridMesh {
    pub nx: usize,
    pub ny: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

impl GridMesh {
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nx.saturating_mul(self.ny)
    }

    /// x coordinate of column `i`, as written to the file.
    pub fn node_x(&self, i: usize) -> f64 {
        self.x0 + i as f64 * self.dx
    }

    /// y coordinate of row `j`, as written to the file.
    pub fn node_y(&self, j: usize) -> f64 {
        self.y0 + j as f64 * self.dy
    }
}

/// The values of one field, one tuple per cell, point or grid node.
#[derive(Debug, Clone, Copy)]
pub enum FieldData<'a> {
    /// One scalar per tuple, written as `Float64`.
    F64(&'a [f64]),
    /// One integer per tuple (a type label, a count), written as `Int32`.
    I32(&'a [i32]),
    /// One 2-vector per tuple, interleaved `x0, y0, x1, y1, ...` (twice as
    /// many values as tuples), written as 3-component `Float64` with z = 0.
    Vec2(&'a [f64]),
}

impl FieldData<'_> {
    /// Number of tuples the values make (`None` for a `Vec2` of odd length).
    fn tuple_count(&self) -> Option<usize> {
        match self {
            FieldData::F64(v) => Some(v.len()),
            FieldData::I32(v) => Some(v.len()),
            FieldData::Vec2(v) => (v.len() % 2 == 0).then_some(v.len() / 2),
        }
    }

    fn values_per_tuple(&self) -> usize {
        match self {
            FieldData::Vec2(_) => 2,
            _ => 1,
        }
    }

    fn value_count(&self) -> usize {
        match self {
            FieldData::F64(v) | FieldData::Vec2(v) => v.len(),
            FieldData::I32(v) => v.len(),
        }
    }
}

/// A named field. The name is what ParaView shows; it must be non-empty,
/// unique among the fields of one data section (cell data, point data), and
/// free of control characters other than tab, newline and carriage return (it
/// is escaped for XML otherwise).
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    pub name: &'a str,
    pub data: FieldData<'a>,
}

/// A field with one tuple per polygon (VTK `CellData`).
pub type CellField<'a> = Field<'a>;
/// A field with one tuple per polygon vertex (VTK `PointData`).
pub type PointField<'a> = Field<'a>;
/// A field with one tuple per grid node (VTK `PointData` of the structured
/// grid): usually `F64` (a species) or `Vec2` (a velocity field).
pub type GridField<'a> = Field<'a>;

/// Writes the polygons as VTK XML PolyData (`.vtp`): one polygon per cell,
/// points at z = 0, and `fields` as per-cell data.
pub fn write_vtp(path: &Path, cells: &CellMesh, fields: &[CellField]) -> io::Result<()> {
    write_vtp_with_points(path, cells, fields, &[])
}

/// [`write_vtp`] with per-vertex fields too (`point_fields`, one tuple per
/// entry of `cells.x`, e.g. vertex velocities).
pub fn write_vtp_with_points(
    path: &Path,
    cells: &CellMesh,
    cell_fields: &[CellField],
    point_fields: &[PointField],
) -> io::Result<()> {
    let what = "VTK polygon file";
    let fail = |msg: String| Err(context(path, what, invalid(msg)));
    let np = cells.point_count();
    if cells.y.len() != np {
        return fail(format!(
            "the mesh has {} x coordinates but {} y coordinates",
            np,
            cells.y.len()
        ));
    }
    let offsets = cells.offsets;
    if let Some(p) = offsets.windows(2).position(|w| w[1] < w[0]) {
        return fail(format!(
            "polygon offsets decrease at polygon {p} ({} then {})",
            offsets[p],
            offsets[p + 1]
        ));
    }
    if let Some(&last) = offsets.last()
        && last > np
    {
        return fail(format!(
            "polygon offsets end at {last}, past the {np} vertices"
        ));
    }
    let nc = cells.cell_count();
    if let Err(msg) = check_fields("cell", cell_fields, nc, "polygons") {
        return fail(msg);
    }
    if let Err(msg) = check_fields("point", point_fields, np, "vertices") {
        return fail(msg);
    }
    let (first, last) = match (offsets.first(), offsets.last()) {
        (Some(&f), Some(&l)) => (f, l),
        _ => (0, 0),
    };

    write_atomically(path, what, |w| {
        xml_header(w, "PolyData")?;
        writeln!(w, "  <PolyData>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{np}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"{nc}\">"
        )?;
        data_section(w, "PointData", point_fields)?;
        data_section(w, "CellData", cell_fields)?;
        writeln!(w, "      <Points>")?;
        data_array(w, "Float64", Some("Points"), 3, 8 * 3 * np as u64, |enc| {
            for (&x, &y) in cells.x.iter().zip(cells.y) {
                enc.push(&x.to_le_bytes())?;
                enc.push(&y.to_le_bytes())?;
                enc.push(&0f64.to_le_bytes())?;
            }
            Ok(())
        })?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <Polys>")?;
        data_array(
            w,
            "Int64",
            Some("connectivity"),
            1,
            8 * (last - first) as u64,
            |enc| {
                for v in first..last {
                    enc.push(&(v as i64).to_le_bytes())?;
                }
                Ok(())
            },
        )?;
        data_array(w, "Int64", Some("offsets"), 1, 8 * nc as u64, |enc| {
            for &o in offsets.iter().skip(1) {
                enc.push(&((o - first) as i64).to_le_bytes())?;
            }
            Ok(())
        })?;
        writeln!(w, "      </Polys>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Writes the grid as VTK XML StructuredGrid (`.vts`): `nx * ny` nodes at
/// z = 0 (`WholeExtent="0 nx-1 0 ny-1 0 0"`), and `fields` as node data.
pub fn write_vts(path: &Path, grid: &GridMesh, fields: &[GridField]) -> io::Result<()> {
    let what = "VTK grid file";
    let fail = |msg: String| Err(context(path, what, invalid(msg)));
    if grid.nx == 0 || grid.ny == 0 {
        return fail(format!(
            "the grid has {} x {} nodes; it needs at least one in each direction",
            grid.nx, grid.ny
        ));
    }
    let Some(n) = grid.nx.checked_mul(grid.ny) else {
        return fail(format!(
            "the grid of {} x {} nodes is too large",
            grid.nx, grid.ny
        ));
    };
    if let Err(msg) = check_fields("grid", fields, n, "nodes") {
        return fail(msg);
    }
    let extent = format!("0 {} 0 {} 0 0", grid.nx - 1, grid.ny - 1);

    write_atomically(path, what, |w| {
        xml_header(w, "StructuredGrid")?;
        writeln!(w, "  <StructuredGrid WholeExtent=\"{extent}\">")?;
        writeln!(w, "    <Piece Extent=\"{extent}\">")?;
        data_section(w, "PointData", fields)?;
        writeln!(w, "      <Points>")?;
        data_array(w, "Float64", Some("Points"), 3, 8 * 3 * n as u64, |enc| {
            for j in 0..grid.ny {
                let y = grid.node_y(j).to_le_bytes();
                for i in 0..grid.nx {
                    enc.push(&grid.node_x(i).to_le_bytes())?;
                    enc.push(&y)?;
                    enc.push(&0f64.to_le_bytes())?;
                }
            }
            Ok(())
        })?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </StructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Writes a ParaView collection (`.pvd`): one `DataSet` per entry, with its
/// time (`timestep`, written so that it parses back to the same `f64`) and its
/// file name (relative to the `.pvd`'s folder, as ParaView resolves it).
///
/// All entries are part 0 of one series: write one `.pvd` per series (one for
/// the cells, one for the grid). Times must be finite; file names non-empty.
pub fn write_pvd(path: &Path, entries: &[(f64, &str)]) -> io::Result<()> {
    let what = "ParaView collection";
    let fail = |msg: String| Err(context(path, what, invalid(msg)));
    let mut lines = Vec::with_capacity(entries.len());
    for (k, &(t, file)) in entries.iter().enumerate() {
        if !t.is_finite() {
            return fail(format!("entry {k} ({file:?}) has the non-finite time {t}"));
        }
        if file.is_empty() {
            return fail(format!("entry {k} (time {t:?}) has an empty file name"));
        }
        let file = match escape_attr(file) {
            Ok(f) => f,
            Err(msg) => return fail(format!("entry {k}: file name {msg}")),
        };
        lines.push(format!(
            "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{file}\"/>"
        ));
    }
    write_atomically(path, what, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for line in &lines {
            writeln!(w, "{line}")?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
}

// ---------------------------------------------------------------------------
// Validation

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Checks names (non-empty, representable, unique) and lengths (`n` tuples).
fn check_fields(kind: &str, fields: &[Field], n: usize, of: &str) -> Result<(), String> {
    for (k, f) in fields.iter().enumerate() {
        if f.name.is_empty() {
            return Err(format!("{kind} field {k} has an empty name"));
        }
        if let Err(msg) = escape_attr(f.name) {
            return Err(format!("{kind} field name {:?} {msg}", f.name));
        }
        if fields[..k].iter().any(|g| g.name == f.name) {
            return Err(format!("two {kind} fields are named {:?}", f.name));
        }
        if f.data.tuple_count() != Some(n) {
            let per = f.data.values_per_tuple();
            return Err(format!(
                "{kind} field {:?} has {} values; {n} {of} need {}",
                f.name,
                f.data.value_count(),
                n * per
            ));
        }
    }
    Ok(())
}

/// Escapes a string for a double-quoted XML attribute value. Characters XML
/// 1.0 cannot carry at all (most control characters) are an error.
fn escape_attr(s: &str) -> Result<String, String> {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {
                return Err(format!(
                    "contains the character U+{:04X}, which XML cannot hold",
                    c as u32
                ));
            }
            c => out.push(c),
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// XML pieces

fn xml_header(w: &mut impl Write, kind: &str) -> io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">"
    )
}

/// A `PointData` or `CellData` element with one array per field; the first
/// scalar and the first vector field are marked active.
fn data_section(w: &mut impl Write, tag: &str, fields: &[Field]) -> io::Result<()> {
    write!(w, "      <{tag}")?;
    let scalar = fields
        .iter()
        .find(|f| !matches!(f.data, FieldData::Vec2(_)));
    let vector = fields.iter().find(|f| matches!(f.data, FieldData::Vec2(_)));
    if let Some(f) = scalar {
        write!(w, " Scalars=\"{}\"", esc(f.name))?;
    }
    if let Some(f) = vector {
        write!(w, " Vectors=\"{}\"", esc(f.name))?;
    }
    writeln!(w, ">")?;
    for f in fields {
        match f.data {
            FieldData::F64(v) => {
                data_array(w, "Float64", Some(f.name), 1, 8 * v.len() as u64, |enc| {
                    for x in v {
                        enc.push(&x.to_le_bytes())?;
                    }
                    Ok(())
                })?
            }
            FieldData::I32(v) => {
                data_array(w, "Int32", Some(f.name), 1, 4 * v.len() as u64, |enc| {
                    for x in v {
                        enc.push(&x.to_le_bytes())?;
                    }
                    Ok(())
                })?
            }
            FieldData::Vec2(v) => {
                let n = (v.len() / 2) as u64;
                data_array(w, "Float64", Some(f.name), 3, 8 * 3 * n, |enc| {
                    for xy in v.chunks_exact(2) {
                        enc.push(&xy[0].to_le_bytes())?;
                        enc.push(&xy[1].to_le_bytes())?;
                        enc.push(&0f64.to_le_bytes())?;
                    }
                    Ok(())
                })?
            }
        }
    }
    writeln!(w, "      </{tag}>")
}

/// Escapes a name already validated by [`check_fields`].
fn esc(s: &str) -> String {
    escape_attr(s).unwrap_or_default()
}

/// One inline binary `DataArray`: the `UInt64` byte count `nbytes` followed by
/// the bytes that `fill` pushes, base64-encoded as one stream.
fn data_array<W: Write>(
    w: &mut W,
    ty: &str,
    name: Option<&str>,
    components: usize,
    nbytes: u64,
    fill: impl FnOnce(&mut Base64Encoder<&mut W>) -> io::Result<()>,
) -> io::Result<()> {
    write!(w, "        <DataArray type=\"{ty}\"")?;
    if let Some(name) = name {
        write!(w, " Name=\"{}\"", esc(name))?;
    }
    if components != 1 {
        write!(w, " NumberOfComponents=\"{components}\"")?;
    }
    write!(w, " format=\"binary\">\n          ")?;
    let mut enc = Base64Encoder::new(&mut *w);
    enc.push(&nbytes.to_le_bytes())?;
    fill(&mut enc)?;
    let pushed = enc.finish()?;
    if pushed != nbytes + 8 {
        return Err(io::Error::other(format!(
            "internal error: array of {nbytes} bytes had {} bytes of data",
            pushed - 8
        )));
    }
    writeln!(w, "\n        </DataArray>")
}

// ---------------------------------------------------------------------------
// Base64 (RFC 4648, standard alphabet, with padding)

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Streaming base64 encoder: bytes pushed in any pieces encode as one stream.
struct Base64Encoder<W: Write> {
    out: W,
    buf: Vec<u8>,
    carry: [u8; 3],
    ncarry: usize,
    pushed: u64,
}

impl<W: Write> Base64Encoder<W> {
    const FLUSH_AT: usize = 1 << 16;

    fn new(out: W) -> Self {
        Self {
            out,
            buf: Vec::with_capacity(Self::FLUSH_AT + 4),
            carry: [0; 3],
            ncarry: 0,
            pushed: 0,
        }
    }

    fn quad(&mut self, b: [u8; 3]) {
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        self.buf.extend_from_slice(&[
            B64[(n >> 18) as usize & 63],
            B64[(n >> 12) as usize & 63],
            B64[(n >> 6) as usize & 63],
            B64[n as usize & 63],
        ]);
    }

    fn push(&mut self, mut bytes: &[u8]) -> io::Result<()> {
        self.pushed += bytes.len() as u64;
        if self.ncarry > 0 {
            let take = (3 - self.ncarry).min(bytes.len());
            self.carry[self.ncarry..self.ncarry + take].copy_from_slice(&bytes[..take]);
            self.ncarry += take;
            bytes = &bytes[take..];
            if self.ncarry < 3 {
                return Ok(());
            }
            let c = self.carry;
            self.quad(c);
            self.ncarry = 0;
        }
        let mut chunks = bytes.chunks_exact(3);
        for c in &mut chunks {
            self.quad([c[0], c[1], c[2]]);
            if self.buf.len() >= Self::FLUSH_AT {
                self.out.write_all(&self.buf)?;
                self.buf.clear();
            }
        }
        let rest = chunks.remainder();
        self.carry[..rest.len()].copy_from_slice(rest);
        self.ncarry = rest.len();
        Ok(())
    }

    /// Pads and writes out what is left; returns the number of bytes pushed.
    fn finish(mut self) -> io::Result<u64> {
        if self.ncarry > 0 {
            let mut c = [0u8; 3];
            c[..self.ncarry].copy_from_slice(&self.carry[..self.ncarry]);
            self.quad(c);
            let len = self.buf.len();
            for k in self.ncarry + 1..4 {
                self.buf[len - 4 + k] = b'=';
            }
        }
        self.out.write_all(&self.buf)?;
        Ok(self.pushed)
    }
}

// ---------------------------------------------------------------------------
// Atomic file replacement

/// Puts `e` in the words "cannot write {what} {path}: {reason}".
fn context(path: &Path, what: &str, e: io::Error) -> io::Error {
    io::Error::new(
        e.kind(),
        format!("cannot write {what} {}: {e}", path.display()),
    )
}

/// [`atomic::replace`] with the error naming `what` and `path`.
fn write_atomically(
    path: &Path,
    what: &str,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> io::Result<()> {
    atomic::replace(path, body).map_err(|e| match e {
        ReplaceError::NoFileName => context(
            path,
            what,
            invalid("the path does not name a file".to_string()),
        ),
        ReplaceError::Io(e) => context(path, what, e),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::scratch::TempDir;

    // ----- a minimal, strict XML reader -----

    #[derive(Debug)]
    struct Element {
        name: String,
        attrs: Vec<(String, String)>,
        text: String,
        children: Vec<Element>,
    }

    impl Element {
        fn attr(&self, key: &str) -> Option<&str> {
            self.attrs
                .iter()
                .find(|(k, _)| k == key)
                .map(|(_, v)| v.as_str())
        }

        fn child(&self, name: &str) -> &Element {
            let found: Vec<&Element> = self.children.iter().filter(|c| c.name == name).collect();
            assert_eq!(found.len(), 1, "expected one <{name}> in <{}>", self.name);
            found[0]
        }

        fn arrays(&self) -> Vec<&Element> {
            self.children
                .iter()
                .filter(|c| c.name == "DataArray")
                .collect()
        }

        fn array(&self, name: &str) -> &Element {
            let found: Vec<&Element> = self
                .arrays()
                .into_iter()
                .filter(|c| c.attr("Name") == Some(name))
                .collect();
            assert_eq!(
                found.len(),
                1,
                "expected one array {name:?} in <{}>",
                self.name
            );
            found[0]
        }

        fn walk<'s>(&'s self, out: &mut Vec<&'s Element>) {
            out.push(self);
            for c in &self.children {
                c.walk(out);
            }
        }
    }

    struct Parser<'s> {
        s: &'s str,
        i: usize,
    }

    impl<'s> Parser<'s> {
        fn rest(&self) -> &'s str {
            &self.s[self.i..]
        }

        fn skip_ws(&mut self) {
            while self.rest().starts_with([' ', '\t', '\n', '\r']) {
                self.i += 1;
            }
        }

        fn eat(&mut self, t: &str) {
            assert!(
                self.rest().starts_with(t),
                "expected {t:?} at byte {}: {:?}",
                self.i,
                &self.rest()[..self.rest().len().min(40)]
            );
            self.i += t.len();
        }

        fn name(&mut self) -> String {
            let n = self
                .rest()
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':' || c == '-'))
                .unwrap_or(self.rest().len());
            assert!(n > 0, "expected a name at byte {}", self.i);
            let name = self.rest()[..n].to_string();
            self.i += n;
            name
        }

        fn element(&mut self) -> Element {
            self.eat("<");
            let name = self.name();
            let mut attrs: Vec<(String, String)> = Vec::new();
            loop {
                let before = self.i;
                self.skip_ws();
                if self.rest().starts_with("/>") {
                    self.i += 2;
                    return Element {
                        name,
                        attrs,
                        text: String::new(),
                        children: Vec::new(),
                    };
                }
                if self.rest().starts_with('>') {
                    self.i += 1;
                    break;
                }
                assert!(self.i > before, "attributes must be separated by space");
                let key = self.name();
                self.skip_ws();
                self.eat("=");
                self.skip_ws();
                self.eat("\"");
                let end = self.rest().find('"').expect("unterminated attribute");
                let raw = &self.rest()[..end];
                assert!(!raw.contains('<'), "raw < in attribute {key}");
                self.i += end + 1;
                assert!(
                    attrs.iter().all(|(k, _)| *k != key),
                    "duplicate attribute {key}"
                );
                attrs.push((key, unescape(raw)));
            }
            let mut text = String::new();
            let mut children = Vec::new();
            loop {
                let end = self.rest().find('<').expect("unterminated element");
                text.push_str(&unescape(&self.rest()[..end]));
                self.i += end;
                if self.rest().starts_with("</") {
                    self.i += 2;
                    let close = self.name();
                    assert_eq!(close, name, "mismatched closing tag");
                    self.skip_ws();
                    self.eat(">");
                    return Element {
                        name,
                        attrs,
                        text,
                        children,
                    };
                }
                children.push(self.element());
            }
        }
    }

    fn unescape(s: &str) -> String {
        let mut out = String::new();
        let mut rest = s;
        while let Some(p) = rest.find('&') {
            out.push_str(&rest[..p]);
            rest = &rest[p..];
            let semi = rest.find(';').expect("unterminated entity");
            let ent = &rest[1..semi];
            let c = match ent {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ if ent.starts_with("#x") => {
                    char::from_u32(u32::from_str_radix(&ent[2..], 16).unwrap()).unwrap()
                }
                _ if ent.starts_with('#') => char::from_u32(ent[1..].parse().unwrap()).unwrap(),
                _ => panic!("unknown entity &{ent};"),
            };
            out.push(c);
            rest = &rest[semi + 1..];
        }
        out.push_str(rest);
        out
    }

    /// Parses a whole document (an `<?xml ...?>` declaration, one root).
    fn parse_xml(s: &str) -> Element {
        let mut p = Parser { s, i: 0 };
        p.eat("<?xml version=\"1.0\"?>");
        p.skip_ws();
        let root = p.element();
        p.skip_ws();
        assert_eq!(p.i, s.len(), "trailing text after the root element");
        root
    }

    fn read_doc(path: &Path) -> (String, Element) {
        let text = std::fs::read_to_string(path).unwrap();
        let doc = parse_xml(&text);
        (text, doc)
    }

    // ----- binary DataArray decoding -----

    fn b64_decode(s: &str) -> Vec<u8> {
        let s: Vec<u8> = s.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
        assert_eq!(s.len() % 4, 0, "base64 length not a multiple of 4");
        let val = |c: u8| -> u32 {
            B64.iter()
                .position(|&b| b == c)
                .unwrap_or_else(|| panic!("bad base64 char {:?}", c as char)) as u32
        };
        let mut out = Vec::new();
        for (k, q) in s.chunks(4).enumerate() {
            let pad = q.iter().filter(|&&c| c == b'=').count();
            assert!(
                pad == 0 || k == s.len() / 4 - 1,
                "padding inside the stream"
            );
            assert!(q[..4 - pad].iter().all(|&c| c != b'='), "misplaced padding");
            let mut n = 0u32;
            for &c in &q[..4 - pad] {
                n = (n << 6) | val(c);
            }
            n <<= 6 * pad as u32;
            let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            out.extend_from_slice(&bytes[..3 - pad]);
        }
        out
    }

    /// Decodes a binary DataArray's payload, checking its UInt64 header.
    fn payload(a: &Element, ty: &str, comps: usize) -> Vec<u8> {
        assert_eq!(a.name, "DataArray");
        assert_eq!(a.attr("format"), Some("binary"));
        assert_eq!(a.attr("type"), Some(ty));
        let nc: usize = a.attr("NumberOfComponents").unwrap_or("1").parse().unwrap();
        assert_eq!(nc, comps);
        let bytes = b64_decode(&a.text);
        assert!(bytes.len() >= 8, "no UInt64 header");
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap());
        assert_eq!(n as usize, bytes.len() - 8, "header byte count");
        bytes[8..].to_vec()
    }

    fn f64s(a: &Element, comps: usize) -> Vec<f64> {
        let b = payload(a, "Float64", comps);
        assert_eq!(b.len() % (8 * comps), 0);
        b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn i64s(a: &Element) -> Vec<i64> {
        let b = payload(a, "Int64", 1);
        assert_eq!(b.len() % 8, 0);
        b.chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn i32s(a: &Element) -> Vec<i32> {
        let b = payload(a, "Int32", 1);
        assert_eq!(b.len() % 4, 0);
        b.chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// 2-vectors as VTK holds them: (x, y, 0) triples.
    fn as_vec3(v: &[f64]) -> Vec<f64> {
        v.chunks_exact(2).flat_map(|c| [c[0], c[1], 0.0]).collect()
    }

    fn check_vtk_file(text: &str, doc: &Element, kind: &str) {
        assert_eq!(doc.name, "VTKFile");
        assert_eq!(doc.attr("type"), Some(kind));
        assert_eq!(doc.attr("byte_order"), Some("LittleEndian"));
        assert_eq!(doc.attr("header_type"), Some("UInt64"));
        assert!(!text.contains("ascii"), "ascii format used");
        let mut all = Vec::new();
        doc.walk(&mut all);
        let arrays: Vec<_> = all.iter().filter(|e| e.name == "DataArray").collect();
        assert!(!arrays.is_empty());
        for a in arrays {
            assert_eq!(a.attr("format"), Some("binary"));
            assert!(a.children.is_empty());
        }
        for e in all {
            if e.name != "DataArray" {
                assert!(e.text.trim().is_empty(), "stray text in <{}>", e.name);
            }
        }
    }

    // ----- tests -----

    #[test]
    fn base64_matches_rfc4648_vectors_in_any_pieces() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, coded) in cases {
            for split in 0..=plain.len() {
                for split2 in split..=plain.len() {
                    let mut out = Vec::new();
                    let mut enc = Base64Encoder::new(&mut out);
                    enc.push(&plain.as_bytes()[..split]).unwrap();
                    enc.push(&plain.as_bytes()[split..split2]).unwrap();
                    enc.push(&plain.as_bytes()[split2..]).unwrap();
                    assert_eq!(enc.finish().unwrap(), plain.len() as u64);
                    assert_eq!(String::from_utf8(out).unwrap(), coded);
                }
            }
            assert_eq!(b64_decode(coded), plain.as_bytes());
        }
        // Long input crossing the flush threshold, in uneven pieces.
        let data: Vec<u8> = (0..200_003u32).map(|i| (i * 7 + i / 251) as u8).collect();
        let mut out = Vec::new();
        let mut enc = Base64Encoder::new(&mut out);
        for piece in data.chunks(1013) {
            enc.push(piece).unwrap();
        }
        enc.finish().unwrap();
        assert_eq!(out.len(), data.len().div_ceil(3) * 4);
        assert_eq!(b64_decode(std::str::from_utf8(&out).unwrap()), data);
    }

    fn awkward_values() -> Vec<f64> {
        vec![
            0.1,
            -0.0,
            1.0 / 3.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            f64::INFINITY,
            -1e300,
            std::f64::consts::PI,
        ]
    }

    #[test]
    fn vtp_round_trips_exactly() {
        let dir = TempDir::new("vtp");
        // A triangle, a square, a pentagon.
        let x = [0.0, 1.0, 0.1, 2.0, 3.0, 3.0, 2.0, 5.0, 6.5, 6.0, 4.5, 4.25];
        let y = [
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            1.0,
            1.0,
            0.0,
            0.5,
            2.0,
            1.0 / 3.0,
            -1e-9,
        ];
        let offsets = [0, 3, 7, 12];
        let mesh = CellMesh {
            x: &x,
            y: &y,
            offsets: &offsets,
        };
        let area = [0.5, 1.0, f64::NAN];
        let ty = [0, -7, i32::MAX];
        let vel = [1.0, -2.0, 0.1, 0.2, -0.0, 1e-300];
        let pvel: Vec<f64> = (0..24).map(|k| k as f64 * 0.1 - 1.0).collect();
        let pid: Vec<i32> = (0..12).collect();
        let cell_fields = [
            CellField {
                name: "area",
                data: FieldData::F64(&area),
            },
            CellField {
                name: "type <&\"'>",
                data: FieldData::I32(&ty),
            },
            CellField {
                name: "velocity",
                data: FieldData::Vec2(&vel),
            },
        ];
        let point_fields = [
            PointField {
                name: "vertex velocity",
                data: FieldData::Vec2(&pvel),
            },
            PointField {
                name: "vertex id",
                data: FieldData::I32(&pid),
            },
        ];
        let path = dir.path("cells.vtp");
        write_vtp_with_points(&path, &mesh, &cell_fields, &point_fields).unwrap();
        assert_eq!(dir.entries(), ["cells.vtp"], "temporary file left behind");

        let (text, doc) = read_doc(&path);
        check_vtk_file(&text, &doc, "PolyData");
        assert_eq!(doc.attr("version"), Some("1.0"));
        let piece = doc.child("PolyData").child("Piece");
        assert_eq!(piece.attr("NumberOfPoints"), Some("12"));
        assert_eq!(piece.attr("NumberOfPolys"), Some("3"));
        for k in ["NumberOfVerts", "NumberOfLines", "NumberOfStrips"] {
            assert_eq!(piece.attr(k), Some("0"));
        }

        let pts = f64s(piece.child("Points").arrays()[0], 3);
        let want: Vec<f64> = x.iter().zip(&y).flat_map(|(&a, &b)| [a, b, 0.0]).collect();
        assert_eq!(bits(&pts), bits(&want));

        let polys = piece.child("Polys");
        assert_eq!(
            i64s(polys.array("connectivity")),
            (0..12).collect::<Vec<i64>>()
        );
        assert_eq!(i64s(polys.array("offsets")), [3, 7, 12]);

        let cd = piece.child("CellData");
        assert_eq!(cd.arrays().len(), 3);
        assert_eq!(cd.attr("Scalars"), Some("area"));
        assert_eq!(cd.attr("Vectors"), Some("velocity"));
        assert_eq!(bits(&f64s(cd.array("area"), 1)), bits(&area));
        assert_eq!(i32s(cd.array("type <&\"'>")), ty);
        assert_eq!(bits(&f64s(cd.array("velocity"), 3)), bits(&as_vec3(&vel)));

        let pd = piece.child("PointData");
        assert_eq!(pd.arrays().len(), 2);
        assert_eq!(
            bits(&f64s(pd.array("vertex velocity"), 3)),
            bits(&as_vec3(&pvel))
        );
        assert_eq!(i32s(pd.array("vertex id")), pid);
    }

    #[test]
    fn vtp_keeps_awkward_values_and_offsets_not_starting_at_zero() {
        let dir = TempDir::new("vtp2");
        let v = awkward_values();
        let x: Vec<f64> = v.clone();
        let y: Vec<f64> = v.iter().rev().copied().collect();
        // Vertex 0 is used by no polygon; then a quad, an empty polygon and a
        // pentagon.
        let offsets = [1, 5, 5, 10];
        let mesh = CellMesh {
            x: &x,
            y: &y,
            offsets: &offsets,
        };
        let f = [v[0], v[6], v[7]];
        let path = dir.path("a.vtp");
        write_vtp(
            &path,
            &mesh,
            &[CellField {
                name: "f",
                data: FieldData::F64(&f),
            }],
        )
        .unwrap();
        let (text, doc) = read_doc(&path);
        check_vtk_file(&text, &doc, "PolyData");
        let piece = doc.child("PolyData").child("Piece");
        let pts = f64s(piece.child("Points").arrays()[0], 3);
        let want: Vec<f64> = x.iter().zip(&y).flat_map(|(&a, &b)| [a, b, 0.0]).collect();
        assert_eq!(bits(&pts), bits(&want));
        let polys = piece.child("Polys");
        assert_eq!(
            i64s(polys.array("connectivity")),
            (1..10).collect::<Vec<i64>>()
        );
        assert_eq!(i64s(polys.array("offsets")), [4, 4, 9]);
        let cd = piece.child("CellData");
        assert_eq!(bits(&f64s(cd.array("f"), 1)), bits(&f));
        assert!(piece.child("PointData").arrays().is_empty());
    }

    #[test]
    fn empty_tissue_is_a_valid_file() {
        let dir = TempDir::new("empty");
        for offsets in [&[][..], &[0][..]] {
            let mesh = CellMesh {
                x: &[],
                y: &[],
                offsets,
            };
            let path = dir.path("empty.vtp");
            write_vtp(
                &path,
                &mesh,
                &[CellField {
                    name: "area",
                    data: FieldData::F64(&[]),
                }],
            )
            .unwrap();
            let (text, doc) = read_doc(&path);
            check_vtk_file(&text, &doc, "PolyData");
            let piece = doc.child("PolyData").child("Piece");
            assert_eq!(piece.attr("NumberOfPoints"), Some("0"));
            assert_eq!(piece.attr("NumberOfPolys"), Some("0"));
            assert!(f64s(piece.child("Points").arrays()[0], 3).is_empty());
            assert!(i64s(piece.child("Polys").array("offsets")).is_empty());
            assert!(i64s(piece.child("Polys").array("connectivity")).is_empty());
        }
    }

    #[test]
    fn vts_round_trips_exactly() {
        let dir = TempDir::new("vts");
        let grid = GridMesh {
            nx: 5,
            ny: 3,
            x0: -15.0,
            y0: -1.0 / 3.0,
            dx: 0.3,
            dy: 0.1,
        };
        let n = 15;
        let c1: Vec<f64> = (0..n).map(|k| (k as f64).sin() * 1e-3).collect();
        let mut c2 = awkward_values();
        c2.extend([1.5; 5]);
        let u: Vec<f64> = (0..2 * n).map(|k| k as f64 / 7.0).collect();
        let label: Vec<i32> = (0..n as i32).map(|k| k - 3).collect();
        let fields = [
            GridField {
                name: "c1",
                data: FieldData::F64(&c1),
            },
            GridField {
                name: "c2",
                data: FieldData::F64(&c2),
            },
            GridField {
                name: "u",
                data: FieldData::Vec2(&u),
            },
            GridField {
                name: "label",
                data: FieldData::I32(&label),
            },
        ];
        let path = dir.path("grid.vts");
        write_vts(&path, &grid, &fields).unwrap();
        assert_eq!(dir.entries(), ["grid.vts"]);

        let (text, doc) = read_doc(&path);
        check_vtk_file(&text, &doc, "StructuredGrid");
        let sg = doc.child("StructuredGrid");
        assert_eq!(sg.attr("WholeExtent"), Some("0 4 0 2 0 0"));
        let piece = sg.child("Piece");
        assert_eq!(piece.attr("Extent"), Some("0 4 0 2 0 0"));
        let pts = f64s(piece.child("Points").arrays()[0], 3);
        assert_eq!(pts.len(), 3 * n);
        for j in 0..3 {
            for i in 0..5 {
                let k = 3 * (j * 5 + i);
                assert_eq!(pts[k].to_bits(), (-15.0 + i as f64 * 0.3).to_bits());
                assert_eq!(
                    pts[k + 1].to_bits(),
                    (-1.0 / 3.0 + j as f64 * 0.1).to_bits()
                );
                assert_eq!(pts[k + 2].to_bits(), 0f64.to_bits());
            }
        }
        let pd = piece.child("PointData");
        assert_eq!(pd.arrays().len(), 4);
        assert_eq!(pd.attr("Scalars"), Some("c1"));
        assert_eq!(pd.attr("Vectors"), Some("u"));
        assert_eq!(bits(&f64s(pd.array("c1"), 1)), bits(&c1));
        assert_eq!(bits(&f64s(pd.array("c2"), 1)), bits(&c2));
        assert_eq!(bits(&f64s(pd.array("u"), 3)), bits(&as_vec3(&u)));
        assert_eq!(i32s(pd.array("label")), label);
    }

    #[test]
    fn vts_single_node_and_no_fields() {
        let dir = TempDir::new("vts1");
        let grid = GridMesh {
            nx: 1,
            ny: 1,
            x0: 2.5,
            y0: -3.0,
            dx: 1.0,
            dy: 1.0,
        };
        let path = dir.path("g.vts");
        write_vts(&path, &grid, &[]).unwrap();
        let (text, doc) = read_doc(&path);
        check_vtk_file(&text, &doc, "StructuredGrid");
        let sg = doc.child("StructuredGrid");
        assert_eq!(sg.attr("WholeExtent"), Some("0 0 0 0 0 0"));
        let pts = f64s(sg.child("Piece").child("Points").arrays()[0], 3);
        assert_eq!(pts, [2.5, -3.0, 0.0]);
    }

    #[test]
    fn pvd_round_trips_times_and_names() {
        let dir = TempDir::new("pvd");
        let times = [
            0.0,
            0.1,
            1e-7,
            1.0 / 3.0,
            12345.678,
            1e20,
            -2.5e-300,
            5e-324,
        ];
        let names: Vec<String> = (0..times.len())
            .map(|k| format!("frames/cells_{k:04}.vtp"))
            .collect();
        let mut entries: Vec<(f64, &str)> = times
            .iter()
            .zip(&names)
            .map(|(&t, n)| (t, n.as_str()))
            .collect();
        entries.push((7.0, "a&b \"c\" <d>.vtp"));
        let path = dir.path("cells.pvd");
        write_pvd(&path, &entries).unwrap();
        assert_eq!(dir.entries(), ["cells.pvd"]);

        let text = std::fs::read_to_string(&path).unwrap();
        let doc = parse_xml(&text);
        assert_eq!(doc.name, "VTKFile");
        assert_eq!(doc.attr("type"), Some("Collection"));
        let sets = &doc.child("Collection").children;
        assert_eq!(sets.len(), entries.len());
        for (ds, &(t, file)) in sets.iter().zip(&entries) {
            assert_eq!(ds.name, "DataSet");
            let back: f64 = ds.attr("timestep").unwrap().parse().unwrap();
            assert_eq!(back.to_bits(), t.to_bits(), "time {t:?}");
            assert_eq!(ds.attr("file"), Some(file));
            assert_eq!(ds.attr("part"), Some("0"));
        }

        // An empty collection is valid too.
        write_pvd(&path, &[]).unwrap();
        let doc = parse_xml(&std::fs::read_to_string(&path).unwrap());
        assert!(doc.child("Collection").children.is_empty());
    }

    #[test]
    fn rewriting_replaces_the_file() {
        let dir = TempDir::new("replace");
        let path = dir.path("s.pvd");
        write_pvd(&path, &[(0.0, "a.vtp"), (1.0, "b.vtp")]).unwrap();
        write_pvd(&path, &[(0.0, "a.vtp")]).unwrap();
        let doc = parse_xml(&std::fs::read_to_string(&path).unwrap());
        assert_eq!(doc.child("Collection").children.len(), 1);
        assert_eq!(dir.entries(), ["s.pvd"]);
    }

    fn assert_invalid(r: io::Result<()>, path: &Path, words: &str) {
        let e = r.expect_err("should fail");
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{e}");
        let msg = e.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains(words), "{msg:?} should say {words:?}");
    }

    #[test]
    fn bad_input_is_refused_before_writing() {
        let dir = TempDir::new("bad");
        let p = dir.path("bad.vtp");
        let x = [0.0, 1.0, 0.0];
        let y = [0.0, 0.0, 1.0];
        let mesh = CellMesh {
            x: &x,
            y: &y,
            offsets: &[0, 3],
        };
        let f = |name, data| CellField { name, data };
        assert_invalid(
            write_vtp(&p, &mesh, &[f("a", FieldData::F64(&[1.0, 2.0]))]),
            &p,
            "field \"a\" has 2 values; 1 polygons need 1",
        );
        assert_invalid(
            write_vtp(&p, &mesh, &[f("v", FieldData::Vec2(&[1.0]))]),
            &p,
            "\"v\" has 1 values",
        );
        assert_invalid(
            write_vtp(&p, &mesh, &[f("", FieldData::I32(&[1]))]),
            &p,
            "empty name",
        );
        assert_invalid(
            write_vtp(
                &p,
                &mesh,
                &[f("a", FieldData::I32(&[1])), f("a", FieldData::F64(&[1.0]))],
            ),
            &p,
            "two cell fields are named \"a\"",
        );
        assert_invalid(
            write_vtp(&p, &mesh, &[f("a\u{1}", FieldData::I32(&[1]))]),
            &p,
            "U+0001",
        );
        assert_invalid(
            write_vtp_with_points(&p, &mesh, &[], &[f("u", FieldData::Vec2(&[0.0; 4]))]),
            &p,
            "point field \"u\" has 4 values; 3 vertices need 6",
        );
        let bad_y = CellMesh {
            x: &x,
            y: &y[..2],
            offsets: &[0, 3],
        };
        assert_invalid(write_vtp(&p, &bad_y, &[]), &p, "3 x coordinates but 2 y");
        let past = CellMesh {
            x: &x,
            y: &y,
            offsets: &[0, 4],
        };
        assert_invalid(write_vtp(&p, &past, &[]), &p, "past the 3 vertices");
        let down = CellMesh {
            x: &x,
            y: &y,
            offsets: &[0, 3, 2],
        };
        assert_invalid(write_vtp(&p, &down, &[]), &p, "decrease at polygon 1");

        let g = dir.path("bad.vts");
        let grid = GridMesh {
            nx: 2,
            ny: 2,
            x0: 0.0,
            y0: 0.0,
            dx: 1.0,
            dy: 1.0,
        };
        assert_invalid(
            write_vts(&g, &grid, &[f("c", FieldData::F64(&[0.0; 3]))]),
            &g,
            "grid field \"c\" has 3 values; 4 nodes need 4",
        );
        assert_invalid(
            write_vts(&g, &GridMesh { nx: 0, ..grid }, &[]),
            &g,
            "0 x 2 nodes",
        );

        let c = dir.path("bad.pvd");
        assert_invalid(write_pvd(&c, &[(f64::NAN, "a.vtp")]), &c, "non-finite");
        assert_invalid(write_pvd(&c, &[(f64::INFINITY, "a.vtp")]), &c, "non-finite");
        assert_invalid(write_pvd(&c, &[(0.0, "")]), &c, "empty file name");
        assert_invalid(write_pvd(&c, &[(0.0, "a\u{0}b")]), &c, "U+0000");

        assert!(
            dir.entries().is_empty(),
            "files written: {:?}",
            dir.entries()
        );
    }

    #[test]
    fn io_errors_name_the_path_and_leave_no_temp_file() {
        let dir = TempDir::new("io");
        // Missing folder.
        let p = dir.path("missing").join("cells.pvd");
        let e = write_pvd(&p, &[(0.0, "a.vtp")]).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound);
        assert!(e.to_string().contains(&p.display().to_string()), "{e}");
        // The destination is a folder: the rename fails, the temp file goes.
        let d = dir.path("taken.vts");
        std::fs::create_dir(&d).unwrap();
        std::fs::write(d.join("keep"), "x").unwrap();
        let grid = GridMesh {
            nx: 3,
            ny: 2,
            x0: 0.0,
            y0: 0.0,
            dx: 1.0,
            dy: 1.0,
        };
        let e = write_vts(&d, &grid, &[]).unwrap_err();
        assert!(e.to_string().contains(&d.display().to_string()), "{e}");
        assert!(
            e.to_string().starts_with("cannot write VTK grid file"),
            "{e}"
        );
        assert_eq!(dir.entries(), ["taken.vts"], "temporary file left behind");
        // No file name at all.
        let e = write_pvd(Path::new("/"), &[]).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
    }

    #[test]
    fn escape_attr_covers_xml_specials() {
        assert_eq!(
            escape_attr("a&b<c>d\"e'f\tg\nh\ri").unwrap(),
            "a&amp;b&lt;c&gt;d&quot;e&apos;f&#9;g&#10;h&#13;i"
        );
        assert_eq!(escape_attr("ü µm²").unwrap(), "ü µm²");
        assert!(escape_attr("\u{1b}").is_err());
        assert_eq!(
            unescape(&escape_attr("x\n\"&'<>\t").unwrap()),
            "x\n\"&'<>\t"
        );
    }
}

#[cfg(test)]
mod samples {
    use super::*;

    /// Writes sample files for checking by hand with ParaView or Python's
    /// `vtk`: `POLYMORPH_VTK_SAMPLES=/some/dir cargo test --lib io::vtk -- --ignored`.
    #[test]
    #[ignore]
    fn write_samples_for_paraview() {
        let Some(dir) = std::env::var_os("POLYMORPH_VTK_SAMPLES") else {
            eprintln!("set POLYMORPH_VTK_SAMPLES to a folder to write samples");
            return;
        };
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        let x = [0.0, 1.0, 0.1, 2.0, 3.0, 3.0, 2.0, 5.0, 6.5, 6.0, 4.5, 4.25];
        let y = [
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            1.0,
            1.0,
            0.0,
            0.5,
            2.0,
            1.0 / 3.0,
            -1e-9,
        ];
        let offsets = [0, 3, 7, 12];
        let mesh = CellMesh {
            x: &x,
            y: &y,
            offsets: &offsets,
        };
        let area = [0.5, 1.0, 2.25];
        let ty = [0, -7, i32::MAX];
        let vel = [1.0, -2.0, 0.1, 0.2, -0.0, 1e-300];
        let pvel: Vec<f64> = (0..24).map(|k| k as f64 * 0.1 - 1.0).collect();
        let grid = GridMesh {
            nx: 5,
            ny: 3,
            x0: -15.0,
            y0: -1.0 / 3.0,
            dx: 0.3,
            dy: 0.1,
        };
        let c: Vec<f64> = (0..15).map(|k| k as f64 * 0.5).collect();
        let u: Vec<f64> = (0..30).map(|k| k as f64 / 7.0).collect();
        let mut entries = Vec::new();
        let names: Vec<(String, String)> = (0..3)
            .map(|k| (format!("cells_{k}.vtp"), format!("grid_{k}.vts")))
            .collect();
        for (k, (cn, gn)) in names.iter().enumerate() {
            write_vtp_with_points(
                &dir.join(cn),
                &mesh,
                &[
                    Field {
                        name: "area",
                        data: FieldData::F64(&area),
                    },
                    Field {
                        name: "type",
                        data: FieldData::I32(&ty),
                    },
                    Field {
                        name: "velocity",
                        data: FieldData::Vec2(&vel),
                    },
                ],
                &[Field {
                    name: "vertex velocity",
                    data: FieldData::Vec2(&pvel),
                }],
            )
            .unwrap();
            write_vts(
                &dir.join(gn),
                &grid,
                &[
                    Field {
                        name: "c",
                        data: FieldData::F64(&c),
                    },
                    Field {
                        name: "u",
                        data: FieldData::Vec2(&u),
                    },
                ],
            )
            .unwrap();
            entries.push((k as f64 * 0.1, cn.as_str()));
        }
        write_pvd(&dir.join("cells.pvd"), &entries).unwrap();
        let empty = CellMesh {
            x: &[],
            y: &[],
            offsets: &[0],
        };
        write_vtp(&dir.join("empty.vtp"), &empty, &[]).unwrap();
        // Big enough to cross the encoder's flush threshold many times.
        let big = GridMesh {
            nx: 301,
            ny: 201,
            x0: -15.0,
            y0: -10.0,
            dx: 0.1,
            dy: 0.1,
        };
        let n = big.node_count();
        let c: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
        let u: Vec<f64> = (0..2 * n).map(|k| k as f64).collect();
        write_vts(
            &dir.join("big.vts"),
            &big,
            &[
                Field {
                    name: "c",
                    data: FieldData::F64(&c),
                },
                Field {
                    name: "u",
                    data: FieldData::Vec2(&u),
                },
            ],
        )
        .unwrap();
    }
}
