//! The complete state of a run in one binary file, so that `--resume` continues bit for bit:
//! every number is stored as its exact bits (little-endian), never as text.

use super::engine::{Counters, Engine};
use crate::mechanics::Tissue;
use std::io::{self, Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"PMCKPT01";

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

fn corrupt(what: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("the checkpoint is damaged or from another version ({what})"),
    )
}

impl Dec<'_> {
    fn u64(&mut self) -> io::Result<u64> {
        let s = self
            .b
            .get(self.at..self.at + 8)
            .ok_or_else(|| corrupt("it ends early"))?;
        self.at += 8;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn f64(&mut self) -> io::Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self) -> io::Result<usize> {
        let n = self.u64()? as usize;
        if n > (self.b.len() - self.at) {
            return Err(corrupt("a length beyond the file"));
        }
        Ok(n)
    }
    fn f64s(&mut self) -> io::Result<Vec<f64>> {
        let n = self.len()?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn u64s(&mut self) -> io::Result<Vec<u64>> {
        let n = self.len()?;
        (0..n).map(|_| self.u64()).collect()
    }
    fn str(&mut self) -> io::Result<String> {
        let n = self.len()?;
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        String::from_utf8(s.to_vec()).map_err(|_| corrupt("a name is not UTF-8"))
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

fn decode_tissue(d: &mut Dec) -> io::Result<Tissue> {
    let mut t = Tissue::new();
    t.x = d.f64s()?;
    t.y = d.f64s()?;
    t.vx = d.f64s()?;
    t.vy = d.f64s()?;
    t.rest = d.f64s()?;
    t.target_area = d.f64s()?;
    t.birth_time = d.f64s()?;
    t.offsets = d.u64s()?.into_iter().map(|o| o as usize).collect();
    t.phase = d.u64s()?.into_iter().map(|o| o as u8).collect();
    t.cell_type = d.u64s()?.into_iter().map(|o| o as u32).collect();
    t.rigid = d.u64s()?.into_iter().map(|o| o != 0).collect();
    t.birth_id = d.u64s()?;
    t.next_birth_id = d.u64()?;
    let nc = d.u64()? as usize;
    if nc > 1 << 20 {
        return Err(corrupt("too many columns"));
    }
    t.columns = (0..nc).map(|_| d.f64s()).collect::<io::Result<_>>()?;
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
    .iter()
    .chain(t.columns.iter().map(|c| c.len()).collect::<Vec<_>>().iter())
    .all(|&l| l == n);
    let vert_ok = [t.x.len(), t.y.len(), t.vx.len(), t.vy.len(), t.rest.len()]
        .iter()
        .all(|&l| l == nv);
    if t.offsets.is_empty() || !cell_ok || !vert_ok || t.offsets.windows(2).any(|w| w[0] > w[1]) {
        return Err(corrupt("inconsistent tissue arrays"));
    }
    Ok(t)
}

/// Writes the engine's state and the frame counter to `path`, atomically.
pub fn write(path: &Path, engine: &Engine, frame: u64) -> io::Result<()> {
    let mut e = Enc::default();
    e.0.extend_from_slice(MAGIC);
    e.str(&engine.ir.name);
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
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&e.0)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Restores a state written by [`write`] into `engine` (made from the same model and seed).
pub fn read(path: &Path, engine: &mut Engine) -> io::Result<Resumed> {
    let mut b = Vec::new();
    std::fs::File::open(path)?.read_to_end(&mut b)?;
    if b.len() < 8 || &b[..8] != MAGIC {
        return Err(corrupt("not a PolyMorph checkpoint"));
    }
    let mut d = Dec { b: &b, at: 8 };
    let name = d.str()?;
    if name != engine.ir.name {
        return Err(corrupt(&format!(
            "it is of model `{name}`, not `{}`",
            engine.ir.name
        )));
    }
    let seed = d.u64()?;
    if seed != engine.streams.seed {
        return Err(corrupt("another seed"));
    }
    let step = d.u64()?;
    let time = d.f64()?;
    let frame = d.u64()?;
    let params = d.f64s()?;
    let fired: Vec<bool> = d.u64s()?.into_iter().map(|f| f != 0).collect();
    if params.len() != engine.params.len() || fired.len() != engine.fired.len() {
        return Err(corrupt("params or events differ from the model"));
    }
    let tissue = decode_tissue(&mut d)?;
    if tissue.columns.len() != engine.tissue.columns.len() {
        return Err(corrupt("per-cell columns differ from the model"));
    }
    let nf = d.u64()? as usize;
    let mut fields = Vec::with_capacity(nf.min(1024));
    for _ in 0..nf {
        fields.push(d.f64s()?);
    }
    let counters: Counters =
        serde_json::from_str(&d.str()?).map_err(|_| corrupt("the counters"))?;
    engine
        .restore(step, time, params, fired, tissue, fields, counters)
        .map_err(|m| corrupt(&m))?;
    Ok(Resumed { frame })
}
