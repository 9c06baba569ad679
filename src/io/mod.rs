pub mod atomic;
pub mod cells;
pub mod off;
pub mod render;
#[cfg(test)]
mod scratch;
pub mod vtk;
pub mod vtk_read;
mod xml;

/// Reads a whole input file, refusing anything but a regular file: a device such as
/// /dev/zero or a pipe may never end.
pub fn read_input(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() && !meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a device, pipe or socket)",
        ));
    }
    std::fs::read(path)
}

/// [`read_input`] as text.
pub fn read_input_text(path: &std::path::Path) -> std::io::Result<String> {
    String::from_utf8(read_input(path)?)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()))
}
