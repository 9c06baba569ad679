//! Reads back what [`super::vtk`] writes: VTK XML PolyData (`.vtp`), StructuredGrid (`.vts`)
//! and ParaView collections (`.pvd`).
//!
//! The XML is parsed by `roxmltree` (see [`super::xml`]), which accepts well-formed XML
//! without a DTD; what VTK puts in it is checked here, strictly. Arrays may be inline `binary` (base64 of a `UInt32` or `UInt64` byte count followed by the
//! little-endian data, as one stream or as two, as VTK itself writes them) or `ascii`.
//! Compressed and appended data are refused with a clear message, as are big-endian files.
//!
//! Every error names the file and says what is wrong with it; no input makes the reader panic.

use std::path::{Path, PathBuf};

use super::xml::{self, Element};

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} is not a valid {what}: {msg}", path.display())]
    Invalid {
        path: PathBuf,
        what: &'static str,
        msg: String,
    },
}

impl ReadError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReadError::Io { path, .. } | ReadError::Invalid { path, .. } => path,
        }
    }
}

/// The values of one array, in the file's order (tuples interleaved).
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayValues {
    /// `Float64` (and `Float32`, widened exactly).
    F64(Vec<f64>),
    /// `Int32` (and the narrower integer types, widened).
    I32(Vec<i32>),
    /// `Int64`, `UInt32` and `UInt64` (the latter only up to `i64::MAX`).
    I64(Vec<i64>),
}

impl ArrayValues {
    /// Number of values (tuples times components).
    pub fn len(&self) -> usize {
        match self {
            ArrayValues::F64(v) => v.len(),
            ArrayValues::I32(v) => v.len(),
            ArrayValues::I64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `k` as an `f64` (integers above 2^53 round).
    pub fn get_f64(&self, k: usize) -> Option<f64> {
        match self {
            ArrayValues::F64(v) => v.get(k).copied(),
            ArrayValues::I32(v) => v.get(k).map(|&x| f64::from(x)),
            ArrayValues::I64(v) => v.get(k).map(|&x| x as f64),
        }
    }
}

/// A named `DataArray` of `components` values per tuple.
#[derive(Debug, Clone, PartialEq)]
pub struct DataArray {
    pub name: String,
    pub components: usize,
    pub values: ArrayValues,
}

impl DataArray {
    /// Number of tuples.
    pub fn tuples(&self) -> usize {
        self.values.len() / self.components.max(1)
    }

    /// One scalar per tuple: the value itself for one component, the Euclidean norm of the
    /// tuple for several (a vector's magnitude).
    pub fn scalars(&self) -> Vec<f64> {
        let c = self.components.max(1);
        (0..self.tuples())
            .map(|t| {
                if c == 1 {
                    self.values.get_f64(t).unwrap_or(f64::NAN)
                } else {
                    (0..c)
                        .map(|k| self.values.get_f64(t * c + k).unwrap_or(f64::NAN).powi(2))
                        .sum::<f64>()
                        .sqrt()
                }
            })
            .collect()
    }
}

/// The polygons of a `.vtp` file.
#[derive(Debug, Clone, PartialEq)]
pub struct CellsFrame {
    /// Point coordinates (the z coordinate is dropped: our files lie in z = 0).
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Polygon `p`'s vertices are the points `connectivity[offsets[p]..offsets[p + 1]]`;
    /// `offsets` starts with 0 and has one entry more than there are polygons.
    pub connectivity: Vec<usize>,
    pub offsets: Vec<usize>,
    /// Per-polygon arrays (`CellData`), in file order.
    pub cell_data: Vec<DataArray>,
    /// Per-point arrays (`PointData`), in file order.
    pub point_data: Vec<DataArray>,
}

impl CellsFrame {
    /// Number of polygons.
    pub fn cell_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The point indices of polygon `p`.
    pub fn polygon(&self, p: usize) -> &[usize] {
        &self.connectivity[self.offsets[p]..self.offsets[p + 1]]
    }

    /// The per-cell array called `name`.
    pub fn cell_array(&self, name: &str) -> Option<&DataArray> {
        self.cell_data.iter().find(|a| a.name == name)
    }
}

/// The structured grid of a `.vts` file. Our grids are tensor products: node (i, j) is at
/// (`xs[i]`, `ys[j]`), and node arrays are row-major with x fastest (entry `j * nx + i`).
#[derive(Debug, Clone, PartialEq)]
pub struct GridFrame {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// Node arrays (`PointData`), in file order.
    pub fields: Vec<DataArray>,
}

impl GridFrame {
    pub fn nx(&self) -> usize {
        self.xs.len()
    }

    pub fn ny(&self) -> usize {
        self.ys.len()
    }

    /// The node array called `name`.
    pub fn field(&self, name: &str) -> Option<&DataArray> {
        self.fields.iter().find(|a| a.name == name)
    }
}

/// One `DataSet` of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    pub time: f64,
    /// The file as written in the collection.
    pub file: String,
    /// The file resolved against the collection's folder.
    pub path: PathBuf,
}

/// Reads a `.vtp` file written by [`super::vtk::write_vtp`] (or VTK itself, uncompressed).
pub fn read_vtp(path: &Path) -> Result<CellsFrame, ReadError> {
    let what = "VTK polygon file";
    let text = read_text(path)?;
    let fail = |msg: String| ReadError::Invalid {
        path: path.to_path_buf(),
        what,
        msg,
    };
    let doc = xml::parse(&text).map_err(&fail)?;
    let root = Element::root(&doc);
    let header = vtk_header(root, "PolyData").map_err(&fail)?;
    let piece = root
        .only_child("PolyData")
        .and_then(|p| p.only_child("Piece"));
    let piece = piece.map_err(&fail)?;
    let np = piece.count_attr("NumberOfPoints").map_err(&fail)?;
    let nc = piece.count_attr("NumberOfPolys").map_err(&fail)?;
    for other in ["NumberOfVerts", "NumberOfLines", "NumberOfStrips"] {
        if let Some(v) = piece.attr(other)
            && v.trim() != "0"
        {
            return Err(fail(format!(
                "{other}=\"{v}\": only polygons are supported"
            )));
        }
    }
    let (x, y) = read_points(piece, &header, np).map_err(&fail)?;
    let (connectivity, offsets) = match piece.child("Polys") {
        None if nc == 0 => (Vec::new(), vec![0]),
        None => return Err(fail(format!("{nc} polygons but no <Polys> element"))),
        Some(polys) => read_polys(polys, &header, nc, np).map_err(&fail)?,
    };
    let point_data = read_section(piece, "PointData", &header, np).map_err(&fail)?;
    let cell_data = read_section(piece, "CellData", &header, nc).map_err(&fail)?;
    Ok(CellsFrame {
        x,
        y,
        connectivity,
        offsets,
        cell_data,
        point_data,
    })
}

/// Reads a `.vts` file written by [`super::vtk::write_vts`]: a structured grid in the plane
/// whose nodes form a tensor product (rows share their y, columns their x).
pub fn read_vts(path: &Path) -> Result<GridFrame, ReadError> {
    let what = "VTK grid file";
    let text = read_text(path)?;
    let fail = |msg: String| ReadError::Invalid {
        path: path.to_path_buf(),
        what,
        msg,
    };
    let doc = xml::parse(&text).map_err(&fail)?;
    let root = Element::root(&doc);
    let header = vtk_header(root, "StructuredGrid").map_err(&fail)?;
    let sg = root.only_child("StructuredGrid").map_err(&fail)?;
    let piece = sg.only_child("Piece").map_err(&fail)?;
    let extent = piece
        .attr("Extent")
        .or_else(|| sg.attr("WholeExtent"))
        .ok_or_else(|| fail("the <Piece> has no Extent".into()))?;
    let e: Vec<i64> = extent
        .split_whitespace()
        .map(|s| s.parse::<i64>())
        .collect::<Result<_, _>>()
        .map_err(|_| fail(format!("Extent=\"{extent}\" is not six integers")))?;
    if e.len() != 6 {
        return Err(fail(format!("Extent=\"{extent}\" is not six integers")));
    }
    if e[4] != e[5] {
        return Err(fail(format!(
            "Extent=\"{extent}\" spans several z layers; only planar grids are supported"
        )));
    }
    let side = |lo: i64, hi: i64| -> Option<usize> {
        usize::try_from(hi.checked_sub(lo)?).ok()?.checked_add(1)
    };
    let (Some(nx), Some(ny)) = (side(e[0], e[1]), side(e[2], e[3])) else {
        return Err(fail(format!("Extent=\"{extent}\" is empty")));
    };
    let Some(n) = nx.checked_mul(ny) else {
        return Err(fail(format!("Extent=\"{extent}\" is too large")));
    };
    let (px, py) = read_points(piece, &header, n).map_err(&fail)?;
    let xs: Vec<f64> = px[..nx].to_vec();
    let ys: Vec<f64> = (0..ny).map(|j| py[j * nx]).collect();
    for (j, &yj) in ys.iter().enumerate() {
        for (i, &xi) in xs.iter().enumerate() {
            let k = j * nx + i;
            if px[k].to_bits() != xi.to_bits() || py[k].to_bits() != yj.to_bits() {
                return Err(fail(format!(
                    "node ({i}, {j}) is at ({}, {}), off the grid lines x = {} and y = {}; \
                     only rectilinear grids are supported",
                    px[k], py[k], xs[i], ys[j]
                )));
            }
        }
    }
    let fields = read_section(piece, "PointData", &header, n).map_err(&fail)?;
    Ok(GridFrame { xs, ys, fields })
}

/// Reads a `.pvd` collection: its data sets in file order, with their times and their files
/// resolved against the collection's folder.
pub fn read_pvd(path: &Path) -> Result<Vec<PvdEntry>, ReadError> {
    let what = "ParaView collection";
    let text = read_text(path)?;
    let fail = |msg: String| ReadError::Invalid {
        path: path.to_path_buf(),
        what,
        msg,
    };
    let doc = xml::parse(&text).map_err(&fail)?;
    let root = Element::root(&doc);
    if root.name() != "VTKFile" || root.attr("type") != Some("Collection") {
        return Err(fail(format!(
            "the root element is <{}> of type {:?}, not <VTKFile type=\"Collection\">",
            root.name(),
            root.attr("type").unwrap_or("")
        )));
    }
    let coll = root.only_child("Collection").map_err(&fail)?;
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut out = Vec::new();
    for (k, ds) in coll.children().enumerate() {
        if ds.name() != "DataSet" {
            return Err(fail(format!(
                "entry {k} is a <{}>, not a <DataSet>",
                ds.name()
            )));
        }
        let t = ds
            .attr("timestep")
            .ok_or_else(|| fail(format!("data set {k} has no timestep")))?;
        let time: f64 = t
            .trim()
            .parse()
            .map_err(|_| fail(format!("data set {k} has the timestep {t:?}, not a number")))?;
        if !time.is_finite() {
            return Err(fail(format!(
                "data set {k} has the non-finite timestep {t:?}"
            )));
        }
        let file = ds
            .attr("file")
            .filter(|f| !f.is_empty())
            .ok_or_else(|| fail(format!("data set {k} (time {t}) names no file")))?;
        out.push(PvdEntry {
            time,
            file: file.to_string(),
            path: folder.join(file),
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// VTK structure

struct Header {
    /// Bytes of the binary length prefix: 4 (`UInt32`) or 8 (`UInt64`).
    prefix: usize,
}

fn vtk_header(root: Element, kind: &str) -> Result<Header, String> {
    if root.name() != "VTKFile" {
        return Err(format!(
            "the root element is <{}>, not <VTKFile>",
            root.name()
        ));
    }
    match root.attr("type") {
        Some(t) if t == kind => {}
        other => {
            return Err(format!(
                "it holds {}, not {kind}",
                other.map_or("no type".to_string(), |t| format!("type {t:?}"))
            ));
        }
    }
    if let Some(bo) = root.attr("byte_order")
        && bo != "LittleEndian"
    {
        return Err(format!(
            "byte_order=\"{bo}\": only LittleEndian is supported"
        ));
    }
    if let Some(c) = root.attr("compressor") {
        return Err(format!(
            "compressor=\"{c}\": compressed files are not supported"
        ));
    }
    let prefix = match root.attr("header_type") {
        None | Some("UInt32") => 4,
        Some("UInt64") => 8,
        Some(other) => return Err(format!("header_type=\"{other}\" is not UInt32 or UInt64")),
    };
    Ok(Header { prefix })
}

fn read_points(piece: Element, h: &Header, n: usize) -> Result<(Vec<f64>, Vec<f64>), String> {
    let Some(points) = piece.child("Points") else {
        if n == 0 {
            return Ok((Vec::new(), Vec::new()));
        }
        return Err(format!("{n} points but no <Points> element"));
    };
    let arrays: Vec<Element> = points.children_named("DataArray").collect();
    let [el] = arrays[..] else {
        return Err(format!(
            "<Points> holds {} arrays; it needs exactly one",
            arrays.len()
        ));
    };
    let a = read_array(el, h).map_err(|e| format!("the points: {e}"))?;
    if a.components != 3 {
        return Err(format!(
            "the points have {} components; they need 3",
            a.components
        ));
    }
    if a.tuples() != n || a.values.len() % 3 != 0 {
        return Err(format!(
            "there are {} point coordinates; {n} points need {}",
            a.values.len(),
            3 * n
        ));
    }
    let ArrayValues::F64(v) = a.values else {
        return Err(
            "the point coordinates are integers; they need to be Float32 or Float64".to_string(),
        );
    };
    Ok(v.chunks_exact(3).map(|p| (p[0], p[1])).unzip())
}

fn read_polys(
    polys: Element,
    h: &Header,
    nc: usize,
    np: usize,
) -> Result<(Vec<usize>, Vec<usize>), String> {
    let find = |name: &str| -> Result<Vec<i64>, String> {
        let el = polys
            .children_named("DataArray")
            .find(|a| a.attr("Name") == Some(name))
            .ok_or_else(|| format!("<Polys> has no {name} array"))?;
        let a = read_array(el, h).map_err(|e| format!("the polygon {name}: {e}"))?;
        match a.values {
            ArrayValues::I64(v) => Ok(v),
            ArrayValues::I32(v) => Ok(v.into_iter().map(i64::from).collect()),
            ArrayValues::F64(_) => Err(format!("the polygon {name} are not integers")),
        }
    };
    let conn = find("connectivity")?;
    let offs = find("offsets")?;
    if offs.len() != nc {
        return Err(format!(
            "there are {} polygon offsets for {nc} polygons",
            offs.len()
        ));
    }
    let mut offsets = Vec::with_capacity(nc + 1);
    offsets.push(0usize);
    for (p, &o) in offs.iter().enumerate() {
        let prev = offsets[p];
        match usize::try_from(o) {
            Ok(o) if o >= prev && o <= conn.len() => offsets.push(o),
            _ => {
                return Err(format!(
                    "polygon {p} ends at offset {o}, outside {prev}..={}",
                    conn.len()
                ));
            }
        }
    }
    let mut connectivity = Vec::with_capacity(conn.len());
    for (k, &v) in conn.iter().enumerate() {
        match usize::try_from(v) {
            Ok(v) if v < np => connectivity.push(v),
            _ => {
                return Err(format!(
                    "polygon connectivity entry {k} is {v}, not a point index below {np}"
                ));
            }
        }
    }
    Ok((connectivity, offsets))
}

fn read_section(piece: Element, tag: &str, h: &Header, n: usize) -> Result<Vec<DataArray>, String> {
    let Some(sec) = piece.child(tag) else {
        return Ok(Vec::new());
    };
    let mut out: Vec<DataArray> = Vec::new();
    for el in sec.children_named("DataArray") {
        let name = el.attr("Name").unwrap_or("");
        let a = read_array(el, h).map_err(|e| format!("<{tag}> array {name:?}: {e}"))?;
        if a.name.is_empty() {
            return Err(format!("<{tag}> has an array without a Name"));
        }
        if out.iter().any(|b| b.name == a.name) {
            return Err(format!("<{tag}> has two arrays named {:?}", a.name));
        }
        if a.values.len() != n * a.components {
            return Err(format!(
                "<{tag}> array {:?} has {} values; {n} tuples of {} need {}",
                a.name,
                a.values.len(),
                a.components,
                n * a.components
            ));
        }
        out.push(a);
    }
    Ok(out)
}

fn read_array(el: Element, h: &Header) -> Result<DataArray, String> {
    let name = el.attr("Name").unwrap_or("").to_string();
    let ty = el.attr("type").ok_or("it has no type")?;
    let components = match el.attr("NumberOfComponents") {
        None => 1,
        Some(c) => match c.trim().parse::<usize>() {
            Ok(c) if (1..=64).contains(&c) => c,
            _ => {
                return Err(format!(
                    "NumberOfComponents=\"{c}\" is not between 1 and 64"
                ));
            }
        },
    };
    let (width, kind) = match ty {
        "Float64" => (8, 'f'),
        "Float32" => (4, 'f'),
        "Int8" => (1, 'i'),
        "Int16" => (2, 'i'),
        "Int32" => (4, 'i'),
        "Int64" => (8, 'i'),
        "UInt8" => (1, 'u'),
        "UInt16" => (2, 'u'),
        "UInt32" => (4, 'u'),
        "UInt64" => (8, 'u'),
        other => return Err(format!("the type {other:?} is not supported")),
    };
    let values = match el.attr("format").unwrap_or("ascii") {
        "binary" => {
            let bytes = decode_base64(&el.text())?;
            let data = strip_prefix(&bytes, h.prefix)?;
            if data.len() % width != 0 {
                return Err(format!(
                    "{} bytes of data is not a whole number of {width}-byte values",
                    data.len()
                ));
            }
            from_bytes(data, width, kind)?
        }
        "ascii" => from_ascii(&el.text(), width, kind)?,
        other => {
            return Err(format!(
                "format=\"{other}\" is not supported (only inline binary or ascii)"
            ));
        }
    };
    if values.len() % components != 0 {
        return Err(format!(
            "{} values do not make whole tuples of {components}",
            values.len()
        ));
    }
    Ok(DataArray {
        name,
        components,
        values,
    })
}

/// The data after the byte-count prefix, checked against it. The prefix and the data may be
/// one base64 stream or two (the decoder joins them).
fn strip_prefix(bytes: &[u8], prefix: usize) -> Result<&[u8], String> {
    if bytes.len() < prefix {
        return Err(format!(
            "the binary data has {} bytes, less than its {prefix}-byte length header",
            bytes.len()
        ));
    }
    let mut n = [0u8; 8];
    n[..prefix].copy_from_slice(&bytes[..prefix]);
    let n = u64::from_le_bytes(n);
    let data = &bytes[prefix..];
    if n != data.len() as u64 {
        return Err(format!(
            "the length header says {n} bytes but {} follow",
            data.len()
        ));
    }
    Ok(data)
}

fn from_bytes(data: &[u8], width: usize, kind: char) -> Result<ArrayValues, String> {
    let chunks = data.chunks_exact(width);
    let mut b = [0u8; 8];
    let mut word = |c: &[u8]| {
        b[..width].copy_from_slice(c);
        b
    };
    Ok(match (kind, width) {
        ('f', 8) => ArrayValues::F64(chunks.map(|c| f64::from_le_bytes(word(c))).collect()),
        ('f', _) => ArrayValues::F64(
            chunks
                .map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
                .collect(),
        ),
        ('i', 1) => ArrayValues::I32(chunks.map(|c| i32::from(c[0] as i8)).collect()),
        ('i', 2) => ArrayValues::I32(
            chunks
                .map(|c| i32::from(i16::from_le_bytes([c[0], c[1]])))
                .collect(),
        ),
        ('i', 4) => ArrayValues::I32(
            chunks
                .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        ),
        ('i', _) => ArrayValues::I64(chunks.map(|c| i64::from_le_bytes(word(c))).collect()),
        ('u', 1) => ArrayValues::I32(chunks.map(|c| i32::from(c[0])).collect()),
        ('u', 2) => ArrayValues::I32(
            chunks
                .map(|c| i32::from(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
        ),
        _ => {
            let mut v = Vec::with_capacity(data.len() / width);
            for c in chunks {
                let u = u64::from_le_bytes(word(c));
                v.push(i64::try_from(u).map_err(|_| format!("the value {u} is too large"))?);
            }
            ArrayValues::I64(v)
        }
    })
}

fn from_ascii(text: &str, width: usize, kind: char) -> Result<ArrayValues, String> {
    let words = text.split_whitespace();
    let bad = |w: &str| format!("{w:?} is not a number of the array's type");
    Ok(match (kind, width) {
        ('f', _) => ArrayValues::F64(
            words
                .map(|w| w.parse::<f64>().map_err(|_| bad(w)))
                .collect::<Result<_, _>>()?,
        ),
        (_, 8) | ('u', 4) => ArrayValues::I64(
            words
                .map(|w| w.parse::<i64>().map_err(|_| bad(w)))
                .collect::<Result<_, _>>()?,
        ),
        _ => ArrayValues::I32(
            words
                .map(|w| w.parse::<i32>().map_err(|_| bad(w)))
                .collect::<Result<_, _>>()?,
        ),
    })
}

// ---------------------------------------------------------------------------
// Base64 (RFC 4648, standard alphabet); whitespace is skipped, and padded quads may occur
// inside the text (several streams one after the other).

fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    fn value(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let mut quad = [0u8; 4];
    let mut nq = 0;
    for (pos, c) in text.bytes().enumerate() {
        if c.is_ascii_whitespace() {
            continue;
        }
        if c != b'=' && value(c).is_none() {
            return Err(format!(
                "the binary data holds {:?} (character {pos}), which is not base64",
                c as char
            ));
        }
        quad[nq] = c;
        nq += 1;
        if nq < 4 {
            continue;
        }
        nq = 0;
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || quad[..4 - pad].contains(&b'=') {
            return Err(format!("misplaced base64 padding near character {pos}"));
        }
        let mut n = 0u32;
        for &c in &quad[..4 - pad] {
            n = (n << 6) | value(c).unwrap_or(0);
        }
        n <<= 6 * pad as u32;
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    if nq != 0 {
        return Err(format!("the base64 data ends with {nq} stray characters"));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// The file as text

fn read_text(path: &Path) -> Result<String, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| ReadError::Invalid {
        path: path.to_path_buf(),
        what: "XML file",
        msg: format!(
            "it is not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::scratch::TempDir;
    use crate::io::vtk::{
        CellMesh, Field, FieldData, GridMesh, write_pvd, write_vtp_with_points, write_vts,
    };

    fn awkward() -> Vec<f64> {
        vec![
            0.0,
            -0.0,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::from_bits(0x7ff8_0000_0000_0001),
        ]
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn vtp_round_trips_bit_for_bit() {
        let dir = TempDir::new("vtp");
        let x = [
            0.0, 1.0, 0.1, 2.0, 3.0, 3.0, 2.0, 5.0, 6.5, 6.0, 4.5, -1e-9, 7.0,
        ];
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
            8.0,
        ];
        // Three polygons; the last point is used by none.
        let offsets = [0, 3, 7, 12];
        let mesh = CellMesh {
            x: &x,
            y: &y,
            offsets: &offsets,
        };
        let mut area = awkward()[..3].to_vec();
        area[1] = f64::from_bits(0x7ff8_0000_0000_0001);
        let ty = [0, -7, i32::MAX];
        let vel = [1.0, -2.0, 0.1, 0.2, -0.0, 1e-300];
        let pv: Vec<f64> = (0..2 * x.len()).map(|k| k as f64 * 0.1 - 1.0).collect();
        let path = dir.path("c.vtp");
        write_vtp_with_points(
            &path,
            &mesh,
            &[
                Field {
                    name: "area",
                    data: FieldData::F64(&area),
                },
                Field {
                    name: "type & <kind>",
                    data: FieldData::I32(&ty),
                },
                Field {
                    name: "velocity",
                    data: FieldData::Vec2(&vel),
                },
            ],
            &[Field {
                name: "v",
                data: FieldData::Vec2(&pv),
            }],
        )
        .unwrap();
        let c = read_vtp(&path).unwrap();
        assert_eq!(bits(&c.x), bits(&x));
        assert_eq!(bits(&c.y), bits(&y));
        assert_eq!(c.offsets, offsets);
        assert_eq!(c.connectivity, (0..12).collect::<Vec<_>>());
        assert_eq!(c.cell_count(), 3);
        assert_eq!(c.polygon(1), [3, 4, 5, 6]);
        let names: Vec<&str> = c.cell_data.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["area", "type & <kind>", "velocity"]);
        let ArrayValues::F64(a) = &c.cell_data[0].values else {
            panic!("area is not f64: {:?}", c.cell_data[0])
        };
        assert_eq!(bits(a), bits(&area));
        assert_eq!(c.cell_data[1].values, ArrayValues::I32(ty.to_vec()));
        assert_eq!(c.cell_data[2].components, 3);
        let ArrayValues::F64(v) = &c.cell_data[2].values else {
            panic!()
        };
        let want: Vec<f64> = vel.chunks(2).flat_map(|p| [p[0], p[1], 0.0]).collect();
        assert_eq!(bits(v), bits(&want));
        assert_eq!(c.cell_data[2].scalars()[0], 5f64.sqrt());
        assert_eq!(c.point_data.len(), 1);
        assert_eq!(c.point_data[0].tuples(), x.len());
    }

    #[test]
    fn vtp_with_no_polygons() {
        let dir = TempDir::new("vtp0");
        let path = dir.path("e.vtp");
        crate::io::vtk::write_vtp(
            &path,
            &CellMesh {
                x: &[],
                y: &[],
                offsets: &[0],
            },
            &[],
        )
        .unwrap();
        let c = read_vtp(&path).unwrap();
        assert_eq!(c.cell_count(), 0);
        assert!(c.x.is_empty() && c.connectivity.is_empty());
    }

    #[test]
    fn vts_round_trips_bit_for_bit() {
        let dir = TempDir::new("vts");
        // Big enough to cross the writer's flush threshold.
        let grid = GridMesh {
            nx: 301,
            ny: 7,
            x0: -15.0,
            y0: -1.0 / 3.0,
            dx: 0.1,
            dy: 0.3,
        };
        let n = grid.node_count();
        let mut c: Vec<f64> = (0..n).map(|k| (k as f64 * 1e-3).sin()).collect();
        c[..10].copy_from_slice(&awkward());
        let u: Vec<f64> = (0..2 * n).map(|k| k as f64 / 7.0).collect();
        let parent: Vec<i32> = (0..n as i32).map(|k| k % 5 - 1).collect();
        let path = dir.path("g.vts");
        write_vts(
            &path,
            &grid,
            &[
                Field {
                    name: "c",
                    data: FieldData::F64(&c),
                },
                Field {
                    name: "velocity",
                    data: FieldData::Vec2(&u),
                },
                Field {
                    name: "parent",
                    data: FieldData::I32(&parent),
                },
            ],
        )
        .unwrap();
        let g = read_vts(&path).unwrap();
        assert_eq!((g.nx(), g.ny()), (301, 7));
        let xs: Vec<f64> = (0..grid.nx).map(|i| grid.node_x(i)).collect();
        let ys: Vec<f64> = (0..grid.ny).map(|j| grid.node_y(j)).collect();
        assert_eq!(bits(&g.xs), bits(&xs));
        assert_eq!(bits(&g.ys), bits(&ys));
        let ArrayValues::F64(back) = &g.field("c").unwrap().values else {
            panic!()
        };
        assert_eq!(bits(back), bits(&c));
        let vel = g.field("velocity").unwrap();
        assert_eq!((vel.components, vel.tuples()), (3, n));
        assert_eq!(vel.values.get_f64(3 * 4 + 1), Some(9.0 / 7.0));
        assert_eq!(
            g.field("parent").unwrap().values,
            ArrayValues::I32(parent.clone())
        );
    }

    #[test]
    fn pvd_round_trips_times_and_resolves_files() {
        let dir = TempDir::new("pvd");
        let times = [0.0, 0.1, 1.0 / 3.0, 1e-300, 12345.678, -2.5];
        let names: Vec<String> = (0..times.len())
            .map(|k| format!("cells_{k:06}.vtp"))
            .collect();
        let mut entries: Vec<(f64, &str)> = times
            .iter()
            .zip(&names)
            .map(|(&t, n)| (t, n.as_str()))
            .collect();
        entries.push((9.0, "a&b \"c\" <d>.vtp"));
        let path = dir.path("cells.pvd");
        write_pvd(&path, &entries).unwrap();
        let back = read_pvd(&path).unwrap();
        assert_eq!(back.len(), entries.len());
        for (e, &(t, f)) in back.iter().zip(&entries) {
            assert_eq!(e.time.to_bits(), t.to_bits());
            assert_eq!(e.file, f);
            assert_eq!(e.path, dir.path(f));
        }
        write_pvd(&path, &[]).unwrap();
        assert!(read_pvd(&path).unwrap().is_empty());
    }

    #[test]
    fn base64_accepts_concatenated_streams_and_refuses_garbage() {
        // "Ma" padded, then "n" padded: two streams.
        assert_eq!(decode_base64("TWE=\n bg==").unwrap(), b"Man");
        assert_eq!(decode_base64("TWFu").unwrap(), b"Man");
        assert!(decode_base64("TW=u").unwrap_err().contains("padding"));
        assert!(decode_base64("TWF").unwrap_err().contains("stray"));
        assert!(decode_base64("TW*u").unwrap_err().contains("not base64"));
    }

    /// Writes a valid grid, then corrupts it in several ways: each is a clear error that
    /// names the file, never a panic.
    #[test]
    fn broken_files_give_errors_that_name_the_file() {
        let dir = TempDir::new("bad");
        let good = dir.path("good.vts");
        let grid = GridMesh {
            nx: 3,
            ny: 2,
            x0: 0.0,
            y0: 0.0,
            dx: 1.0,
            dy: 1.0,
        };
        let c = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        write_vts(
            &good,
            &grid,
            &[Field {
                name: "c",
                data: FieldData::F64(&c),
            }],
        )
        .unwrap();
        let text = std::fs::read_to_string(&good).unwrap();
        let check = |name: &str, body: &str, words: &str| {
            let p = dir.path(name);
            std::fs::write(&p, body).unwrap();
            let e = read_vts(&p).expect_err(name);
            let msg = e.to_string();
            assert!(msg.contains(&p.display().to_string()), "{msg}");
            assert!(msg.contains(words), "{name}: {msg:?} should say {words:?}");
        };
        check("truncated.vts", &text[..text.len() / 2], "truncated");
        check("empty.vts", "", "no root element");
        check(
            "extent.vts",
            &text.replace("Extent=\"0 2 0 1 0 0\"", "Extent=\"0 3 0 1 0 0\""),
            "points need",
        );
        // Change one base64 character of the field's data: the first of the data after the
        // length header decodes differently but stays valid; a '*' is not base64.
        let at = text.find("Name=\"c\"").unwrap();
        let data = at + text[at..].find('\n').unwrap() + 11;
        let mut star = text.clone();
        star.replace_range(data + 2..data + 3, "*");
        check("star.vts", &star, "not base64");
        // Drop a whole quad from the field: the length header no longer matches.
        let mut short = text.clone();
        short.replace_range(data + 12..data + 16, "");
        check("short.vts", &short, "length header says 48 bytes");
        check(
            "type.vts",
            &text.replace("type=\"StructuredGrid\"", "type=\"PolyData\""),
            "not StructuredGrid",
        );
        check(
            "zlib.vts",
            &text.replace(
                "header_type",
                "compressor=\"vtkZLibDataCompressor\" header_type",
            ),
            "compressed files are not supported",
        );
        check(
            "tags.vts",
            &text.replace("</Points>", "</Pointz>"),
            "</Pointz> closes <Points>",
        );
        check(
            "noclose.vts",
            &text.replace(
                "<Piece Extent=\"0 2 0 1 0 0\">",
                "<Piece Extent=\"0 2 0 1 0 0\"",
            ),
            "unexpected '<' in the tag <Piece>",
        );
        // A missing file is an I/O error with the path.
        let missing = dir.path("missing.vts");
        let e = read_vts(&missing).unwrap_err();
        assert!(matches!(e, ReadError::Io { .. }));
        assert!(e.to_string().contains("missing.vts"), "{e}");
        // A .vtp is refused as a grid, and the reverse.
        let e = read_vtp(&good).unwrap_err();
        assert!(e.to_string().contains("not PolyData"), "{e}");
        let pvd = dir.path("x.pvd");
        std::fs::write(&pvd, text.replace("StructuredGrid", "Collection")).unwrap();
        assert!(
            read_pvd(&pvd)
                .unwrap_err()
                .to_string()
                .contains("entry 0 is a <Piece>, not a <DataSet>")
        );
        std::fs::write(
            &pvd,
            "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"x\" file=\"a\"/>\
             </Collection></VTKFile>",
        )
        .unwrap();
        let e = read_pvd(&pvd).unwrap_err().to_string();
        assert!(e.contains("timestep \"x\", not a number"), "{e}");
    }

    /// Every prefix of a valid file is refused with an error (or, for the whole file, read):
    /// the reader never panics on a file cut short.
    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let dir = TempDir::new("trunc");
        let good = dir.path("good.vtp");
        let x = [0.0, 1.0, 0.0, 1.0];
        let y = [0.0, 0.0, 1.0, 1.0];
        crate::io::vtk::write_vtp(
            &good,
            &CellMesh {
                x: &x,
                y: &y,
                offsets: &[0, 3, 4],
            },
            &[Field {
                name: "type",
                data: FieldData::I32(&[1, 2]),
            }],
        )
        .unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let p = dir.path("cut.vtp");
        for n in 0..bytes.len() {
            std::fs::write(&p, &bytes[..n]).unwrap();
            // Trailing whitespace after the root's close is the only harmless cut.
            if bytes[n..].iter().all(|b| b.is_ascii_whitespace()) {
                assert!(read_vtp(&p).is_ok());
            } else {
                assert!(read_vtp(&p).is_err(), "a cut at {n} bytes was accepted");
            }
        }
    }

    /// Removing any one markup character of a valid file gives an error or a file that still
    /// reads, never a panic.
    #[test]
    fn every_removed_markup_character_is_handled() {
        let dir = TempDir::new("mutate");
        let good = dir.path("good.vtp");
        crate::io::vtk::write_vtp(
            &good,
            &CellMesh {
                x: &[0.0, 1.0, 0.0],
                y: &[0.0, 0.0, 1.0],
                offsets: &[0, 3],
            },
            &[Field {
                name: "type",
                data: FieldData::I32(&[1]),
            }],
        )
        .unwrap();
        let text = std::fs::read_to_string(&good).unwrap();
        let p = dir.path("cut.vtp");
        for (k, c) in text.char_indices() {
            if !"<>/=\"?!".contains(c) {
                continue;
            }
            let mut cut = text.clone();
            cut.remove(k);
            std::fs::write(&p, &cut).unwrap();
            if let Err(e) = read_vtp(&p) {
                assert!(e.to_string().contains(&p.display().to_string()), "{e}");
            }
        }
    }

    /// Elements nested a hundred thousand deep are refused without exhausting the stack.
    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let dir = TempDir::new("deep");
        let p = dir.path("deep.vts");
        let depth = 100_000;
        let mut text = "<VTKFile type=\"StructuredGrid\">".to_string();
        text.push_str(&"<a>".repeat(depth));
        text.push_str(&"</a>".repeat(depth));
        text.push_str("</VTKFile>");
        std::fs::write(&p, &text).unwrap();
        let e = read_vts(&p).unwrap_err().to_string();
        assert!(e.contains("<VTKFile> has no <StructuredGrid>"), "{e}");
        text.truncate(text.len() - "</a></VTKFile>".len());
        std::fs::write(&p, &text).unwrap();
        let e = read_vts(&p).unwrap_err().to_string();
        assert!(
            e.contains("the file ends inside <a> (is it truncated?)"),
            "{e}"
        );
    }
}
