//! The complete state of a run in one binary file, so that `--resume` continues bit for bit:
//! every number is stored as its exact bits (little-endian), never as text.
//!
//! Layout (format 2): the magic `PMCKPT02`, the model's name and FNV-1a 64 hash, the seed,
//! step, time, frame, params, events, tissue, fields and counters, then the FNV-1a 64 of
//! every byte before it. Nothing is restored until the checksum and every value pass.

use super::engine::{Counters, Engine};
use crate::hash::fnv1a64_bits;
use crate::mechanics::Tissue;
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
    Format(String),
    /// The checksum does not match: changed or cut short after it was written.
    #[error("is damaged ({0})")]
    Damaged(String),
    /// Written by a run of another model or seed.
    #[error("belongs to another run ({0})")]
    Foreign(String),
    /// Intact, but holds values that this run cannot reach.
    #[error("holds a state this run cannot have ({0})")]
    Invalid(String),
}

type Result<T> = std::result::Result<T, ReadError>;

fn invalid(what: impl Into<String>) -> ReadError {
    ReadError::Invalid(what.into())
}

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
        let s = self
            .b
            .get(self.at..self.at + 8)
            .ok_or_else(|| invalid("it ends early"))?;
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
            _ => Err(invalid(format!("a length of {n} beyond the file"))),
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
        String::from_utf8(s.to_vec()).map_err(|_| invalid("a name is not UTF-8"))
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
}

/// Values that must be below `limit` (flags, phases, cell types), checked before narrowing.
fn below(v: Vec<u64>, limit: u64, what: &str) -> Result<Vec<u64>> {
    match v.iter().position(|&x| x >= limit) {
        Some(i) => Err(invalid(format!(
            "{what} {i} is {}, not below {limit}",
            v[i]
        ))),
        None => Ok(v),
    }
}

fn decode_tissue(d: &mut Dec, cell_types: u64) -> Result<Tissue> {
    let mut t = Tissue::new();
    t.x = d.f64s()?;
    t.y = d.f64s()?;
    t.vx = d.f64s()?;
    t.vy = d.f64s()?;
    t.rest = d.f64s()?;
    t.target_area = d.f64s()?;
    t.birth_time = d.f64s()?;
    t.offsets = d.u64s()?.into_iter().map(|o| o as usize).collect();
    t.phase = below(d.u64s()?, 2, "the phase of cell")?
        .into_iter()
        .map(|o| o as u8)
        .collect();
    t.cell_type = below(d.u64s()?, cell_types, "the type of cell")?
        .into_iter()
        .map(|o| o as u32)
        .collect();
    t.rigid = below(d.u64s()?, 2, "the rigid flag of cell")?
        .into_iter()
        .map(|o| o != 0)
        .collect();
    t.birth_id = d.u64s()?;
    t.next_birth_id = d.u64()?;
    let nc = d.len(8)?;
    t.columns = (0..nc).map(|_| d.f64s()).collect::<Result<_>>()?;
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
        return Err(invalid("inconsistent tissue arrays"));
    }
    // Random streams are keyed by birth id: ids must be unique and below the next one.
    let mut ids = t.birth_id.clone();
    ids.sort_unstable();
    if ids.windows(2).any(|w| w[0] == w[1]) || ids.last().is_some_and(|&i| i >= t.next_birth_id) {
        return Err(invalid("repeated birth ids, or one not below the next"));
    }
    Ok(t)
}

/// Finite values throughout, and vertices near the domain (walls are soft, so a vertex may
/// be a little outside; one a whole domain width away cannot come from a run).
fn check_values(engine: &Engine, t: &Tissue, params: &[f64], fields: &[Vec<f64>]) -> Result<()> {
    let finite = |a: &[f64], what: &str| match a.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(invalid(format!("{what} {i} is {}", a[i]))),
        None => Ok(()),
    };
    for (a, what) in [
        (&t.x, "the x of vertex"),
        (&t.y, "the y of vertex"),
        (&t.vx, "the x velocity of vertex"),
        (&t.vy, "the y velocity of vertex"),
        (&t.rest, "the rest length of vertex"),
        (&t.target_area, "the target area of cell"),
        (&t.birth_time, "the birth time of cell"),
    ] {
        finite(a, what)?;
    }
    finite(params, "param")?;
    for (s, f) in fields.iter().enumerate() {
        finite(f, &format!("species {s} at node"))?;
    }
    let d = &engine.ir.domain;
    let (w, h) = (d.x1 - d.x0, d.y1 - d.y0);
    for (a, lo, hi, axis) in [
        (&t.x, d.x0 - w, d.x1 + w, "x"),
        (&t.y, d.y0 - h, d.y1 + h, "y"),
    ] {
        if let Some(i) = a.iter().position(|&v| v < lo || v > hi) {
            return Err(invalid(format!(
                "vertex {i} at {axis} = {} is far outside the domain ({} .. {})",
                a[i],
                if axis == "x" { d.x0 } else { d.y0 },
                if axis == "x" { d.x1 } else { d.y1 },
            )));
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
        return Err(ReadError::Format("not a PolyMorph checkpoint".into()));
    }
    if &b[..8] != MAGIC {
        return Err(ReadError::Format(format!(
            "format {}, this PolyMorph reads format {}",
            String::from_utf8_lossy(&b[6..8]),
            String::from_utf8_lossy(&MAGIC[6..8])
        )));
    }
    // The checksum first: nothing from a damaged file is decoded.
    let body = b.len() - 8;
    let (stored, computed) = match b.get(body..) {
        Some(s) if body >= 8 => (
            u64::from_le_bytes(s.try_into().expect("8 bytes")),
            fnv1a64_bits(&b[..body]),
        ),
        _ => return Err(ReadError::Damaged("it ends early".into())),
    };
    if stored != computed {
        return Err(ReadError::Damaged(format!(
            "checksum {stored:016x} stored, {computed:016x} computed from its content"
        )));
    }
    let mut d = Dec {
        b: &b[..body],
        at: 8,
    };
    let name = d.str()?;
    if name != engine.ir.name {
        return Err(ReadError::Foreign(format!(
            "it is of model `{name}`, not `{}`",
            engine.ir.name
        )));
    }
    let hash = d.str()?;
    if hash != model_hash {
        return Err(ReadError::Foreign(format!(
            "its model text has hash {hash}, this run's has {model_hash}"
        )));
    }
    let seed = d.u64()?;
    if seed != engine.streams.seed {
        return Err(ReadError::Foreign(format!(
            "seed {seed}, this run's is {}",
            engine.streams.seed
        )));
    }
    let step = d.u64()?;
    let time = d.f64()?;
    let frame = d.u64()?;
    // Checkpoints are written at frames only: step = frame * every, time = step * dt.
    let t = &engine.ir.time;
    if frame > t.frames {
        return Err(invalid(format!(
            "frame {frame}, the run has {} frames",
            t.frames
        )));
    }
    if step > t.steps || frame.checked_mul(t.every) != Some(step) {
        return Err(invalid(format!(
            "step {step} at frame {frame}, the run has {} steps, a frame every {}",
            t.steps, t.every
        )));
    }
    if time.to_bits() != (step as f64 * t.dt).to_bits() {
        return Err(invalid(format!(
            "time {time} at step {step}, with dt = {} it is {}",
            t.dt,
            step as f64 * t.dt
        )));
    }
    let params = d.f64s()?;
    let fired: Vec<bool> = below(d.u64s()?, 2, "the fired flag of event")?
        .into_iter()
        .map(|f| f != 0)
        .collect();
    if params.len() != engine.params.len() || fired.len() != engine.fired.len() {
        return Err(invalid("params or events differ from the model"));
    }
    let tissue = decode_tissue(&mut d, engine.ir.cell_types.len() as u64)?;
    if tissue.columns.len() != engine.tissue.columns.len() {
        return Err(invalid("per-cell columns differ from the model"));
    }
    let nf = d.len(8)?;
    let fields = (0..nf).map(|_| d.f64s()).collect::<Result<Vec<_>>>()?;
    let counters: Counters =
        serde_json::from_str(&d.str()?).map_err(|_| invalid("the counters"))?;
    if d.at != body {
        return Err(invalid("bytes after the counters"));
    }
    check_values(engine, &tissue, &params, &fields)?;
    engine
        .restore(step, time, params, fired, tissue, fields, counters)
        .map_err(invalid)?;
    Ok(Resumed { frame })
}
