//! Arguments several commands share.

/// What `run` and `sweep` may change about a model's run besides its params.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Overrides {
    /// End time instead of the model's.
    #[arg(long)]
    pub end: Option<f64>,
    /// Number of frames instead of the model's.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Use the reference interpreter instead of compiling the kernels.
    #[arg(long)]
    pub no_jit: bool,
}

/// `--set NAME=VALUE`: a param's name and a finite value.
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. --set T=20)"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("`{s}` has no name before `=`"));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in --set {s})", value.trim()))?;
    if !v.is_finite() {
        return Err(format!(
            "`{}` is not a finite number (in --set {s}){}",
            value.trim(),
            if v.is_nan() { "" } else { ": it overflows" }
        ));
    }
    Ok((name.to_string(), v))
}
