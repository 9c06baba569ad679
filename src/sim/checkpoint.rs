//! The complete state of a run in one binary file, so that `--resume` continues bit for bit:
//! every number is stored as its exact bits (little-endian), never as text.
//!
//! Layout (format 3): the magic `PMCKPT03`, the file's length in bytes, the model's name,
//! the FNV-1a 64 hashes of its text and of the run's whole request, the seed, step, time,
//! frame, params, events, tissue, fields and counters, then the FNV-1a 64 of every byte
//! before it. The reader opens regular files only, reads no more than the length says (and
//! no length beyond the memory the run may use), and restores nothing until the checksum
//! passes and the state is one the run can reach: every value a tissue file would need
//! (simple counter-clockwise cells), counts that agree with the counters, and at frame 0
//! exactly the model's starting state.

use super::engine::{Counters, Engine};
use super::error::RestoreError;
use super::request::Request;
use crate::hash::fnv1a64_bits;
use crate::mechanics::{ColumnKind, Tissue};
use std::io::{self, Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"PMCKPT03";
/// The magic and the length.
const HEAD: usize = 16;
/// The magic without its two version digits.
const MAGIC_STEM: &[u8; 6] = b"PMCKPT";

/// Why a checkpoint cannot be restored.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot be read: {0}")]
    Io(#[from] io::Error),
    /// A device, a pipe or a socket (which may never end).
    #[error("is not a regular file (a device, pipe or socket)")]
    NotAFile,
    /// A length beyond what this run may hold in memory.
    #[error(
        "says it holds {}, more than the {} this run may use",
        super::memory::bytes(*length),
        super::memory::bytes(*limit)
    )]
    TooLarge { length: u64, limit: u64 },
    /// Not a checkpoint, or one of another format version.
    #[error("is not a checkpoint this PolyMorph reads ({0})")]
    Format(FormatError),
    /// The checksum does not match: changed or cut short after it was written.
    #[error("is damaged ({0})")]
    Damaged(Damage),
    /// Written by a run of another model or seed.
    #[error("belongs to another run ({0})")]
    Foreign(Foreign),
    /// Intact, but holds values that this run cannot reach.
    #[error("holds a state this run cannot have ({0})")]
    Invalid(#[from] Invalid),
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormatError {
    #[error("not a PolyMorph checkpoint")]
    NotACheckpoint,
    /// The two version digits after the magic's stem.
    #[error(
        "format {}, this PolyMorph reads format {}",
        String::from_utf8_lossy(found),
        String::from_utf8_lossy(&MAGIC[6..8])
    )]
    Version { found: [u8; 2] },
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Damage {
    #[error("it ends early")]
    EndsEarly,
    #[error("its header gives its length as {header} bytes, the file has {file}")]
    Length { header: u64, file: u64 },
    #[error("checksum {stored:016x} stored, {computed:016x} computed from its content")]
    Checksum { stored: u64, computed: u64 },
}

/// What the checkpoint's run has that this run has not: `found` is the checkpoint's, `run`
/// this run's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Foreign {
    #[error("it is of model `{found}`, not `{run}`")]
    Model { found: String, run: String },
    #[error("its model text has hash {found}, this run's has {run}")]
    Hash { found: String, run: String },
    /// The request in run.json (model path, --set values, end, frames) is not the one the
    /// checkpoint was written for.
    #[error(
        "it was written for a request with hash {found}, run.json's request has {run} (run.json was edited after the run started: its model path, --set values, --end or --frames)"
    )]
    Request { found: String, run: String },
    #[error("seed {found}, this run's is {run}")]
    Seed { found: u64, run: u64 },
}

/// A stored array of numbers that must be finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Values {
    VertexX,
    VertexY,
    VelocityX,
    VelocityY,
    RestLength,
    TargetArea,
    BirthTime,
    Param,
    Species(usize),
}

impl std::fmt::Display for Values {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Values::VertexX => "the x of vertex",
            Values::VertexY => "the y of vertex",
            Values::VelocityX => "the x velocity of vertex",
            Values::VelocityY => "the y velocity of vertex",
            Values::RestLength => "the rest length of vertex",
            Values::TargetArea => "the target area of cell",
            Values::BirthTime => "the birth time of cell",
            Values::Param => "param",
            Values::Species(s) => return write!(f, "species {s} at node"),
        })
    }
}

/// A stored array of small whole numbers (flags, phases, cell types).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flags {
    Fired,
    Phase,
    CellType,
    Rigid,
}

impl std::fmt::Display for Flags {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Flags::Fired => "the fired flag of event",
            Flags::Phase => "the phase of cell",
            Flags::CellType => "the type of cell",
            Flags::Rigid => "the rigid flag of cell",
        })
    }
}

/// A value of an intact checkpoint that this run cannot reach.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Invalid {
    #[error("it ends early")]
    EndsEarly,
    #[error("a length of {0} beyond the file")]
    Length(u64),
    #[error("a name is not UTF-8")]
    NotUtf8,
    #[error("frame {frame}, the run has {frames} frames")]
    Frame { frame: u64, frames: u64 },
    #[error("step {step} at frame {frame}, the run has {steps} steps, a frame every {every}")]
    Step {
        step: u64,
        frame: u64,
        steps: u64,
        every: u64,
    },
    /// `expected` is step * dt.
    #[error("time {time} at step {step}, with dt = {dt} it is {expected}")]
    Time {
        time: f64,
        step: u64,
        dt: f64,
        expected: f64,
    },
    /// The stored counts.
    #[error("params or events differ from the model")]
    ParamsOrEvents { params: usize, events: usize },
    /// The stored count.
    #[error("per-cell columns differ from the model")]
    Columns(usize),
    #[error("the counters")]
    Counters,
    #[error("bytes after the counters")]
    TrailingBytes,
    #[error("{what} {index} is {value}, not below {limit}")]
    NotBelow {
        what: Flags,
        index: usize,
        value: u64,
        limit: u64,
    },
    #[error("inconsistent tissue arrays")]
    TissueArrays,
    #[error("repeated birth ids, or one not below the next")]
    BirthIds,
    #[error("{what} {index} is {value}")]
    NotFinite {
        what: Values,
        index: usize,
        value: f64,
    },
    /// A vertex a whole domain width or height outside; `from .. to` is the domain's extent
    /// along `axis`.
    #[error("vertex {vertex} at {axis} = {value} is far outside the domain ({from} .. {to})")]
    FarOutside {
        vertex: usize,
        axis: char,
        value: f64,
        from: f64,
        to: f64,
    },
    #[error("{what} {index} is {value}, not a positive number")]
    NotPositive {
        what: Values,
        index: usize,
        value: f64,
    },
    /// A vertex that would move further in one step than a run allows.
    #[error(
        "the velocity of vertex {vertex} is {speed}, more than a step may move a vertex ({limit})"
    )]
    TooFast {
        vertex: usize,
        speed: f64,
        limit: f64,
    },
    #[error("cell {cell} was born at t = {born}, outside 0 .. {time}")]
    BirthTime { cell: usize, born: f64, time: f64 },
    /// A cell that a tissue file could not hold.
    #[error("cell {cell} is not a simple counter-clockwise polygon ({why})")]
    Cell { cell: usize, why: String },
    /// Cell count or next birth id that the division and removal counters do not give.
    #[error(
        "{cells} cells and next birth id {next}, where {expected_cells} cells and {expected_next} follow from the model's {start} cells, {divisions} divisions and {removals} removals"
    )]
    Counts {
        cells: usize,
        next: u64,
        expected_cells: u64,
        expected_next: u64,
        start: u64,
        divisions: u64,
        removals: u64,
    },
    #[error("its counters count {counted} steps at step {step}")]
    Steps { counted: u64, step: u64 },
    /// Frame 0 is the model's starting state, which the run computes: a checkpoint there
    /// must be exactly it.
    #[error("frame 0 is not the model's starting state")]
    NotTheStart,
    #[error("{0}")]
    Restore(#[from] RestoreError),
}

type Result<T> = std::result::Result<T, ReadError>;

#[derive(Default)]
struct Enc(Vec<u8>);

impl Enc {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }
    fn u64s(&mut self, v: impl ExactSizeIterator<Item = u64>) {
        self.u64(v.len() as u64);
        for x in v {
            self.u64(x);
        }
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
    }
}

struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

impl Dec<'_> {
    fn u64(&mut self) -> Result<u64> {
        let s = self.b.get(self.at..self.at + 8).ok_or(Invalid::EndsEarly)?;
        self.at += 8;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// A length of items of `size` bytes that fit in the rest of the file.
    fn len(&mut self, size: usize) -> Result<usize> {
        let n = self.u64()?;
        match usize::try_from(n).ok().and_then(|n| n.checked_mul(size)) {
            Some(bytes) if bytes <= self.b.len() - self.at => Ok(n as usize),
            _ => Err(Invalid::Length(n).into()),
        }
    }
    fn f64s(&mut self) -> Result<Vec<f64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn u64s(&mut self) -> Result<Vec<u64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.u64()).collect()
    }
    fn str(&mut self) -> Result<String> {
        let n = self.len(1)?;
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        String::from_utf8(s.to_vec()).map_err(|_| Invalid::NotUtf8.into())
    }
}

/// What the checkpoint holds besides the engine: the output frame counter.
pub struct Resumed {
    pub frame: u64,
}

fn encode_tissue(e: &mut Enc, t: &Tissue) {
    for a in [
        &t.x,
        &t.y,
        &t.vx,
        &t.vy,
        &t.rest,
        &t.target_area,
        &t.birth_time,
    ] {
        e.f64s(a);
    }
    e.u64s(t.offsets.iter().map(|&o| o as u64));
    e.u64s(t.phase.iter().map(|&p| p as u64));
    e.u64s(t.cell_type.iter().map(|&p| p as u64));
    e.u64s(t.rigid.iter().map(|&p| p as u64));
    e.u64s(t.birth_id.iter().copied());
    e.u64(t.next_birth_id);
    e.u64(t.columns.len() as u64);
    for c in &t.columns {
        e.f64s(c);
    }
    // A model with states also keeps what removed cells carried out.
    if has_amounts(t) {
        e.f64s(&t.removed);
    }
}

/// Whether the tissue has columns whose removal is counted (the model has states).
fn has_amounts(t: &Tissue) -> bool {
    t.column_kinds.iter().any(|k| *k != ColumnKind::Plain)
}

/// Values that must be below `limit` (flags, phases, cell types), checked before narrowing.
fn below(v: Vec<u64>, limit: u64, what: Flags) -> Result<Vec<u64>> {
    match v.iter().position(|&x| x >= limit) {
        Some(index) => Err(Invalid::NotBelow {
            what,
            index,
            value: v[index],
            limit,
        }
        .into()),
        None => Ok(v),
    }
}

/// Decodes a tissue whose columns are of `kinds` (the model's).
fn decode_tissue(d: &mut Dec, cell_types: u64, kinds: &[ColumnKind]) -> Result<Tissue> {
    let mut t = Tissue::new();
    t.x = d.f64s()?;
    t.y = d.f64s()?;
    t.vx = d.f64s()?;
    t.vy = d.f64s()?;
    t.rest = d.f64s()?;
    t.target_area = d.f64s()?;
    t.birth_time = d.f64s()?;
    t.offsets = d.u64s()?.into_iter().map(|o| o as usize).collect();
    t.phase = below(d.u64s()?, 2, Flags::Phase)?
        .into_iter()
        .map(|o| o as u8)
        .collect();
    t.cell_type = below(d.u64s()?, cell_types, Flags::CellType)?
        .into_iter()
        .map(|o| o as u32)
        .collect();
    t.rigid = below(d.u64s()?, 2, Flags::Rigid)?
        .into_iter()
        .map(|o| o != 0)
        .collect();
    t.birth_id = d.u64s()?;
    t.next_birth_id = d.u64()?;
    let nc = d.len(8)?;
    t.columns = (0..nc).map(|_| d.f64s()).collect::<Result<_>>()?;
    if nc != kinds.len() {
        return Err(Invalid::Columns(nc).into());
    }
    t.column_kinds = kinds.to_vec();
    t.removed = if has_amounts(&t) {
        d.f64s()?
    } else {
        vec![0.0; nc]
    };
    if t.removed.len() != nc {
        return Err(Invalid::Columns(nc).into());
    }
    let n = t.offsets.len().saturating_sub(1);
    let nv = *t.offsets.last().unwrap_or(&0);
    let cell_ok = [
        t.target_area.len(),
        t.birth_time.len(),
        t.phase.len(),
        t.cell_type.len(),
        t.rigid.len(),
        t.birth_id.len(),
    ]
    .into_iter()
    .chain(t.columns.iter().map(|c| c.len()))
    .all(|l| l == n);
    let vert_ok = [t.x.len(), t.y.len(), t.vx.len(), t.vy.len(), t.rest.len()]
        .iter()
        .all(|&l| l == nv);
    if t.offsets.first() != Some(&0)
        || !cell_ok
        || !vert_ok
        || t.offsets.windows(2).any(|w| w[0] > w[1])
    {
        return Err(Invalid::TissueArrays.into());
    }
    // Random streams are keyed by birth id: ids must be unique and below the next one.
    let mut ids = t.birth_id.clone();
    ids.sort_unstable();
    if ids.windows(2).any(|w| w[0] == w[1]) || ids.last().is_some_and(|&i| i >= t.next_birth_id) {
        return Err(Invalid::BirthIds.into());
    }
    Ok(t)
}

/// Finite values throughout, and vertices near the domain (walls are soft, so a vertex may
/// be a little outside; one a whole domain width away cannot come from a run).
fn check_values(engine: &Engine, t: &Tissue, params: &[f64], fields: &[Vec<f64>]) -> Result<()> {
    let finite = |a: &[f64], what: Values| match a.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Invalid::NotFinite {
            what,
            index,
            value: a[index],
        }),
        None => Ok(()),
    };
    for (a, what) in [
        (&t.x, Values::VertexX),
        (&t.y, Values::VertexY),
        (&t.vx, Values::VelocityX),
        (&t.vy, Values::VelocityY),
        (&t.rest, Values::RestLength),
        (&t.target_area, Values::TargetArea),
        (&t.birth_time, Values::BirthTime),
    ] {
        finite(a, what)?;
    }
    finite(params, Values::Param)?;
    for (s, f) in fields.iter().enumerate() {
        finite(f, Values::Species(s))?;
    }
    let d = &engine.ir.domain;
    let (w, h) = (d.x1 - d.x0, d.y1 - d.y0);
    for (a, from, to, axis, margin) in [(&t.x, d.x0, d.x1, 'x', w), (&t.y, d.y0, d.y1, 'y', h)] {
        if let Some(vertex) = a.iter().position(|&v| v < from - margin || v > to + margin) {
            return Err(Invalid::FarOutside {
                vertex,
                axis,
                value: a[vertex],
                from,
                to,
            }
            .into());
        }
    }
    Ok(())
}

/// The checkpoint's bytes for the engine's state at `frame` of a run of the model text with
/// hash `model_hash`, asked for by the request with hash `request_hash`.
fn encode(engine: &Engine, frame: u64, model_hash: &str, request_hash: &str) -> Vec<u8> {
    let mut e = Enc::default();
    e.0.extend_from_slice(MAGIC);
    e.u64(0); // the length, once known
    e.str(&engine.ir.name);
    e.str(model_hash);
    e.str(request_hash);
    e.u64(engine.streams.seed);
    e.u64(engine.step);
    e.f64(engine.time);
    e.u64(frame);
    e.f64s(&engine.params);
    e.u64s(engine.fired.iter().map(|&f| f as u64));
    encode_tissue(&mut e, &engine.tissue);
    let fields = engine.fields();
    e.u64(fields.len() as u64);
    for f in fields {
        e.f64s(f);
    }
    e.str(&serde_json::to_string(&engine.counters).expect("counters serialise"));
    let length = e.0.len() as u64 + 8;
    e.0[8..HEAD].copy_from_slice(&length.to_le_bytes());
    let sum = fnv1a64_bits(&e.0);
    e.u64(sum);
    e.0
}

/// Writes the engine's state and the frame counter to `path`, atomically, for the run asked
/// for by `request` (run.json's).
pub fn write(path: &Path, engine: &Engine, frame: u64, request: &Request) -> io::Result<()> {
    let bytes = encode(engine, frame, &request.model_hash, &request.hash());
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// The bytes of a checkpoint file: a regular file, of the length its header gives, within
/// what this run may hold.
fn load(path: &Path) -> Result<Vec<u8>> {
    // Following a link: a link to a checkpoint is one; a link to /dev/zero is a device.
    if !std::fs::metadata(path)?.is_file() {
        return Err(ReadError::NotAFile);
    }
    let mut f = std::fs::File::open(path)?;
    let size = f.metadata()?.len();
    let mut head = Vec::with_capacity(HEAD);
    Read::by_ref(&mut f)
        .take(HEAD as u64)
        .read_to_end(&mut head)?;
    if head.len() < 8 || &head[..6] != MAGIC_STEM {
        return Err(ReadError::Format(FormatError::NotACheckpoint));
    }
    if &head[..8] != MAGIC {
        return Err(ReadError::Format(FormatError::Version {
            found: [head[6], head[7]],
        }));
    }
    if head.len() < HEAD {
        return Err(ReadError::Damaged(Damage::EndsEarly));
    }
    let length = u64::from_le_bytes(head[8..HEAD].try_into().expect("8 bytes"));
    let limit = super::memory::available(None).map_or(u64::MAX, |a| a.bytes);
    if length > limit {
        return Err(ReadError::TooLarge { length, limit });
    }
    if length != size || length < (HEAD + 8) as u64 {
        return Err(ReadError::Damaged(Damage::Length {
            header: length,
            file: size,
        }));
    }
    let mut b = head;
    b.try_reserve_exact(length as usize - HEAD)
        .map_err(|_| ReadError::TooLarge { length, limit })?;
    f.take(length - HEAD as u64).read_to_end(&mut b)?;
    if b.len() as u64 != length {
        return Err(ReadError::Damaged(Damage::EndsEarly));
    }
    Ok(b)
}

/// Restores a state written by [`write`] into `engine`, which must be made (and not yet
/// stepped) from the request `request` that the run that wrote it was asked for.
pub fn read(path: &Path, engine: &mut Engine, request: &Request) -> Result<Resumed> {
    decode(path, engine, &request.model_hash, Some(request))
}

/// [`read`] for a library caller with no run folder (a bench's saved state): the model text
/// must have hash `model_hash`; the request the checkpoint names is not checked.
pub fn read_state(path: &Path, engine: &mut Engine, model_hash: &str) -> Result<Resumed> {
    decode(path, engine, model_hash, None)
}

fn decode(
    path: &Path,
    engine: &mut Engine,
    model_hash: &str,
    request: Option<&Request>,
) -> Result<Resumed> {
    let b = load(path)?;
    // The checksum first: nothing from a damaged file is decoded.
    let body = b.len() - 8;
    let stored = u64::from_le_bytes(b[body..].try_into().expect("8 bytes"));
    let computed = fnv1a64_bits(&b[..body]);
    if stored != computed {
        return Err(ReadError::Damaged(Damage::Checksum { stored, computed }));
    }
    let mut d = Dec {
        b: &b[..body],
        at: HEAD,
    };
    let name = d.str()?;
    if name != engine.ir.name {
        return Err(ReadError::Foreign(Foreign::Model {
            found: name,
            run: engine.ir.name.clone(),
        }));
    }
    let hash = d.str()?;
    if hash != model_hash {
        return Err(ReadError::Foreign(Foreign::Hash {
            found: hash,
            run: model_hash.to_string(),
        }));
    }
    let asked = d.str()?;
    let seed = d.u64()?;
    if seed != engine.streams.seed {
        return Err(ReadError::Foreign(Foreign::Seed {
            found: seed,
            run: engine.streams.seed,
        }));
    }
    // The seed is in the request too; a request that differs otherwise was edited.
    if let Some(r) = request
        && asked != r.hash()
    {
        return Err(ReadError::Foreign(Foreign::Request {
            found: asked,
            run: r.hash(),
        }));
    }
    let step = d.u64()?;
    let time = d.f64()?;
    let frame = d.u64()?;
    // Checkpoints are written at frames only: step = frame * every, time = step * dt.
    let t = &engine.ir.time;
    if frame > t.frames {
        return Err(Invalid::Frame {
            frame,
            frames: t.frames,
        }
        .into());
    }
    if step > t.steps || frame.checked_mul(t.every) != Some(step) {
        return Err(Invalid::Step {
            step,
            frame,
            steps: t.steps,
            every: t.every,
        }
        .into());
    }
    if time.to_bits() != (step as f64 * t.dt).to_bits() {
        return Err(Invalid::Time {
            time,
            step,
            dt: t.dt,
            expected: step as f64 * t.dt,
        }
        .into());
    }
    let params = d.f64s()?;
    let fired: Vec<bool> = below(d.u64s()?, 2, Flags::Fired)?
        .into_iter()
        .map(|f| f != 0)
        .collect();
    if params.len() != engine.params.len() || fired.len() != engine.fired.len() {
        return Err(Invalid::ParamsOrEvents {
            params: params.len(),
            events: fired.len(),
        }
        .into());
    }
    let tissue = decode_tissue(
        &mut d,
        engine.ir.cell_types.len() as u64,
        &engine.tissue.column_kinds,
    )?;
    let nf = d.len(8)?;
    let fields = (0..nf).map(|_| d.f64s()).collect::<Result<Vec<_>>>()?;
    let counters: Counters = serde_json::from_str(&d.str()?).map_err(|_| Invalid::Counters)?;
    if d.at != body {
        return Err(Invalid::TrailingBytes.into());
    }
    check_values(engine, &tissue, &params, &fields)?;
    check_state(engine, &tissue, &counters, step, time)?;
    // The engine is still at the model's start: frame 0 must be it, byte for byte.
    if frame == 0 && encode(engine, 0, model_hash, &asked) != b {
        return Err(Invalid::NotTheStart.into());
    }
    engine
        .restore(step, time, params, fired, tissue, fields, counters)
        .map_err(Invalid::from)?;
    Ok(Resumed { frame })
}

/// What a run can reach and a tissue file would need: positive rest lengths, vertices that
/// move at most what a step allows, birth times within the run, simple counter-clockwise
/// cells, and cell counts, birth ids and step counts that the counters give. `engine` is at
/// the model's start.
fn check_state(
    engine: &Engine,
    t: &Tissue,
    counters: &Counters,
    step: u64,
    time: f64,
) -> Result<()> {
    if let Some(index) = t.rest.iter().position(|&r| r <= 0.0) {
        return Err(Invalid::NotPositive {
            what: Values::RestLength,
            index,
            value: t.rest[index],
        }
        .into());
    }
    let dt = engine.ir.time.dt;
    let limit = super::checks::MAX_STEP * engine.mechanics.params.lmax / dt;
    if let Some(vertex) = (0..t.vertex_count()).find(|&v| t.vx[v].hypot(t.vy[v]) > limit) {
        return Err(Invalid::TooFast {
            vertex,
            speed: t.vx[vertex].hypot(t.vy[vertex]),
            limit,
        }
        .into());
    }
    if let Some(cell) = t
        .birth_time
        .iter()
        .position(|&b| !(0.0..=time).contains(&b))
    {
        return Err(Invalid::BirthTime {
            cell,
            born: t.birth_time[cell],
            time,
        }
        .into());
    }
    for cell in 0..t.cell_count() {
        let r = t.range(cell);
        let why = match crate::io::off::check_polygon(&t.x[r.clone()], &t.y[r]) {
            Err(defect) => defect.to_string(),
            Ok(area) if area < 0.0 => "it is clockwise".to_string(),
            Ok(_) => continue,
        };
        return Err(Invalid::Cell { cell, why }.into());
    }
    // The model's cells, less the removed ones, plus one per division, each of which takes
    // two birth ids.
    let start = engine.tissue.next_birth_id;
    let expected_next = counters
        .divisions
        .checked_mul(2)
        .and_then(|d| d.checked_add(start));
    let expected_cells = start
        .checked_add(counters.divisions)
        .and_then(|n| n.checked_sub(counters.removals));
    if expected_next != Some(t.next_birth_id) || expected_cells != Some(t.cell_count() as u64) {
        return Err(Invalid::Counts {
            cells: t.cell_count(),
            next: t.next_birth_id,
            expected_cells: expected_cells.unwrap_or(0),
            expected_next: expected_next.unwrap_or(u64::MAX),
            start,
            divisions: counters.divisions,
            removals: counters.removals,
        }
        .into());
    }
    if counters.steps != step {
        return Err(Invalid::Steps {
            counted: counters.steps,
            step,
        }
        .into());
    }
    Ok(())
}
