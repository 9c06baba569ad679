//! PNG files, written whole or not at all.

use std::io::{self, Write};
use std::path::Path;

use super::options::RenderError;

static TEMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Encodes the RGB pixels as PNG into a temporary file beside `path`, then renames it.
/// Writes an RGB picture as a PNG, through a temporary file and a rename.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), RenderError> {
    let werr = |source: io::Error| RenderError::Write {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        werr(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path names no file",
        ))
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| -> io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut out = io::BufWriter::new(file);
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(io::Error::other)?;
            writer.write_image_data(rgb).map_err(io::Error::other)?;
            writer.finish().map_err(io::Error::other)?;
        }
        out.flush()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}
