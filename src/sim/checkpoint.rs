//! The complete state of a run in one binary file, so that `--resume` continues bit for bit:
//! every number is stored as its exact bits (little-endian), never as text.
//!
//! Layout (format 2): the magic `PMCKPT02`, the model's name and FNV-1a 64 hash, the seed,
//! step, time, frame, params, events, tissue, fields and counters, then the FNV-1a 64 of
//! every byte before it. Nothing is restored until the checksum and every value pass.

use super::engine::{Counters, Engine};
use super::error::RestoreError;
use crate::hash::fnv1a64_bits;
use crate::mechanics::{ColumnKind, Tissue};
use std::io::{self, Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"PMCKPT02";
/// The magic without its two version digits.
const MAGIC_STEM: &[u8; 6] = b"PMCKPT";

/// Why a checkpoint cannot be restored.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot be read: {0}")]
    Io(#[from] io::Error),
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

/// Writes the engine's state and the frame counter to `path`, atomically; `model_hash` is the
/// run's (run.json's) hash of the model text.
pub fn write(path: &Path, engine: &Engine, frame: u64, model_hash: &str) -> io::Result<()> {
    let mut e = Enc::default();
    e.0.extend_from_slice(MAGIC);
    e.str(&engine.ir.name);
    e.str(model_hash);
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
    let sum = fnv1a64_bits(&e.0);
    e.u64(sum);
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&e.0)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Restores a state written by [`write`] into `engine`, which must be made from the same
/// model (text hash `model_hash`), seed and time settings as the run that wrote it.
pub fn read(path: &Path, engine: &mut Engine, model_hash: &str) -> Result<Resumed> {
    let mut b = Vec::new();
    std::fs::File::open(path)?.read_to_end(&mut b)?;
    if b.len() < 8 || &b[..6] != MAGIC_STEM {
        return Err(ReadError::Format(FormatError::NotACheckpoint));
    }
    if &b[..8] != MAGIC {
        return Err(ReadError::Format(FormatError::Version {
            found: [b[6], b[7]],
        }));
    }
    // The checksum first: nothing from a damaged file is decoded.
    let body = b.len() - 8;
    let (stored, computed) = match b.get(body..) {
        Some(s) if body >= 8 => (
            u64::from_le_bytes(s.try_into().expect("8 bytes")),
            fnv1a64_bits(&b[..body]),
        ),
        _ => return Err(ReadError::Damaged(Damage::EndsEarly)),
    };
    if stored != computed {
        return Err(ReadError::Damaged(Damage::Checksum { stored, computed }));
    }
    let mut d = Dec {
        b: &b[..body],
        at: 8,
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
    let seed = d.u64()?;
    if seed != engine.streams.seed {
        return Err(ReadError::Foreign(Foreign::Seed {
            found: seed,
            run: engine.streams.seed,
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
    engine
        .restore(step, time, params, fired, tissue, fields, counters)
        .map_err(Invalid::from)?;
    Ok(Resumed { frame })
}
