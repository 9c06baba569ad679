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

/// `--max-memory SIZE`: bytes, or a number with K, M, G or T (powers of 1024; `KiB`, `MB`
/// and the like read the same).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let v: f64 = number
        .parse()
        .map_err(|_| format!("`{s}` is not a size (e.g. 4G, 512M, 1.5GiB)"))?;
    let unit = unit.trim().to_ascii_uppercase();
    let unit = unit.trim_end_matches('B').trim_end_matches('I');
    let scale = match unit {
        "" => 1u64,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return Err(format!("`{s}`: the unit is K, M, G or T (e.g. 4G)")),
    };
    let b = v * scale as f64;
    if !(b.is_finite() && b >= 1.0 && b < u64::MAX as f64) {
        return Err(format!("`{s}` is not a size a machine has"));
    }
    Ok(b as u64)
}
