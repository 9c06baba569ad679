//! PNG files, written whole or not at all.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::options::RenderError;

static TEMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// A temporary name beside `path` (hidden, ending in `.tmp`, unique in this process).
pub(super) fn temp_beside(path: &Path) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    Ok(path.with_file_name(tmp_name))
}

/// Writes `path` through a temporary file beside it and a rename, so that a viewer never
/// sees half a file; the temporary file goes if `write` fails.
pub(super) fn write_whole(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> io::Result<()>,
) -> Result<(), RenderError> {
    let werr = |source: io::Error| RenderError::Write {
        path: path.to_path_buf(),
        source,
    };
    let tmp = temp_beside(path).map_err(werr)?;
    let result = (|| -> io::Result<()> {
        let mut out = BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut out)?;
        out.flush()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}

/// Writes an RGB picture as a PNG, through a temporary file and a rename.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), RenderError> {
    write_whole(path, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(io::Error::other)?;
        writer.write_image_data(rgb).map_err(io::Error::other)?;
        writer.finish().map_err(io::Error::other)
    })
}
