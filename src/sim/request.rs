//! How a run was asked for: what `run.json` keeps to resume it, and what a checkpoint names.

use std::path::PathBuf;

/// What `run.json` says about how the run was asked for (enough to resume it).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Request {
    pub model_path: PathBuf,
    pub model_text: String,
    /// FNV-1a 64 of the model text, in hex.
    pub model_hash: String,
    pub overrides: Vec<(String, f64)>,
    pub seed: u64,
    pub end: Option<f64>,
    pub frames: Option<u64>,
    pub jit: bool,
}

impl Request {
    /// FNV-1a 64, in hex, of the whole request (model path and text, `--set` values, seed,
    /// end, frames, jit): a checkpoint names the request it belongs to, so that a `run.json`
    /// edited after the run started (its model path, say) is not resumed.
    pub fn hash(&self) -> String {
        let json = serde_json::to_string(self).expect("a request serialises");
        crate::hash::fnv1a64(json.as_bytes())
    }
}
