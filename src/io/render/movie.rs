//! A run as a movie: every frame drawn with one set of scales, as an animated PNG (APNG,
//! written by the `png` crate: lossless, plays in web browsers) or, where ffmpeg is on the
//! PATH, an MP4 (ffmpeg encodes the frames piped to it).

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use rayon::prelude::*;

use super::folder::{list_frames, read_frame, steady_options, writable_folder};
use super::frame::{Picture, draw_frame};
use super::options::{RenderError, RenderOptions, check_options};
use super::png::{temp_beside, write_whole};

/// The kind of movie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MovieFormat {
    /// An animated PNG.
    Apng,
    /// An MP4 (H.264 where ffmpeg has it), made by ffmpeg.
    Mp4,
}

impl MovieFormat {
    /// The movie's file name in the output folder.
    pub fn file_name(self) -> &'static str {
        match self {
            MovieFormat::Apng => "animation.png",
            MovieFormat::Mp4 => "animation.mp4",
        }
    }
}

/// A movie written.
#[derive(Debug, Clone, PartialEq)]
pub struct Movie {
    pub path: PathBuf,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
}

/// Draws every frame of the run folder `dir` (with the same scales for all) into one movie
/// `out/<format's file name>`, `fps` frames per second, played in a loop.
pub fn render_movie(
    dir: &Path,
    opts: &RenderOptions,
    out: &Path,
    format: MovieFormat,
    fps: u16,
) -> Result<Movie, RenderError> {
    check_options(opts)?;
    if fps == 0 {
        return Err(RenderError::Invalid(
            "a movie needs at least 1 frame per second".into(),
        ));
    }
    let frames = list_frames(dir)?;
    writable_folder(out)?;
    let opts = RenderOptions {
        same_scales_for_all_frames: true,
        ..opts.clone()
    };
    let opts = steady_options(&frames, &opts)?;
    let path = out.join(format.file_name());
    let draw = |k: usize| -> Result<Picture, RenderError> {
        let (c, g) = read_frame(&frames[k])?;
        draw_frame(c.as_ref(), g.as_ref(), &opts, frames[k].time, &path)
    };
    let first = draw(0)?;
    let (width, height) = (first.width, first.height);
    // Frames are drawn in parallel a batch at a time and written in order.
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut write_all =
        |sink: &mut dyn FnMut(&Picture) -> io::Result<()>| -> Result<(), RenderError> {
            sink(&first).map_err(|e| write_err(&path, e))?;
            for start in (1..frames.len()).step_by(batch) {
                let end = (start + batch).min(frames.len());
                let pictures: Vec<Picture> = (start..end)
                    .into_par_iter()
                    .map(draw)
                    .collect::<Result<_, _>>()?;
                for (k, p) in (start..end).zip(&pictures) {
                    if (p.width, p.height) != (width, height) {
                        return Err(RenderError::Movie {
                            path: path.clone(),
                            msg: format!(
                                "frame {k} is {} x {} pixels, frame 0 {width} x {height}: a movie's frames must be one size",
                                p.width, p.height
                            ),
                        });
                    }
                    sink(p).map_err(|e| write_err(&path, e))?;
                }
            }
            Ok(())
        };
    match format {
        MovieFormat::Apng => write_apng(&path, frames.len(), (width, height), fps, &mut write_all)?,
        MovieFormat::Mp4 => write_mp4(&path, (width, height), fps, &mut write_all)?,
    }
    Ok(Movie {
        path,
        frames: frames.len(),
        width,
        height,
    })
}

fn write_err(path: &Path, source: io::Error) -> RenderError {
    RenderError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// What [`render_movie`] hands a writer: a call that draws the frames and passes each, in
/// order, to the sink it is given.
type Frames<'a> =
    dyn FnMut(&mut dyn FnMut(&Picture) -> io::Result<()>) -> Result<(), RenderError> + 'a;

fn write_apng(
    path: &Path,
    count: usize,
    (w, h): (u32, u32),
    fps: u16,
    frames: &mut Frames,
) -> Result<(), RenderError> {
    let count = u32::try_from(count).map_err(|_| RenderError::Movie {
        path: path.to_path_buf(),
        msg: "too many frames for an animated PNG".into(),
    })?;
    // A drawing error inside the writer is kept here and returned as itself.
    let mut failed: Option<RenderError> = None;
    let written = write_whole(path, |out| {
        let mut enc = png::Encoder::new(out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(count, 0).map_err(io::Error::other)?;
        enc.set_frame_delay(1, fps).map_err(io::Error::other)?;
        let mut writer = enc.write_header().map_err(io::Error::other)?;
        let mut sink = |p: &Picture| writer.write_image_data(&p.rgb).map_err(io::Error::other);
        if let Err(e) = frames(&mut sink) {
            failed = Some(e);
            return Err(io::Error::other("a frame could not be drawn"));
        }
        writer.finish().map_err(io::Error::other)
    });
    match failed {
        Some(e) => Err(e),
        None => written,
    }
}

fn write_mp4(
    path: &Path,
    (w, h): (u32, u32),
    fps: u16,
    frames: &mut Frames,
) -> Result<(), RenderError> {
    let movie_err = |msg: String| RenderError::Movie {
        path: path.to_path_buf(),
        msg,
    };
    let tmp = temp_beside(path).map_err(|e| write_err(path, e))?;
    let spawned = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(["-f", "rawvideo", "-pixel_format", "rgb24"])
        .arg("-video_size")
        .arg(format!("{w}x{h}"))
        .arg("-framerate")
        .arg(fps.to_string())
        .args(["-i", "-"])
        // H.264 in yuv420p needs even sizes: one white row or column more where odd.
        .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white"])
        .args(["-pix_fmt", "yuv420p", "-f", "mp4"])
        .arg(&tmp)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn();
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(movie_err(
                "ffmpeg is not on the PATH: install it for an MP4, or leave out --mp4 for an animated PNG (made without it)".into(),
            ));
        }
        Err(e) => return Err(movie_err(format!("cannot start ffmpeg: {e}"))),
    };
    let mut stdin = child.stdin.take().expect("stdin is piped");
    let fed = frames(&mut |p: &Picture| stdin.write_all(&p.rgb));
    drop(stdin);
    let status = child.wait();
    // ffmpeg's own failure first: it explains a broken pipe.
    let done = match (status, fed) {
        (Ok(s), _) if !s.success() => Err(movie_err(format!(
            "ffmpeg failed ({s}); its messages are above"
        ))),
        (Err(e), _) => Err(movie_err(format!("ffmpeg did not finish: {e}"))),
        (Ok(_), Err(e)) => Err(e),
        (Ok(_), Ok(())) => std::fs::rename(&tmp, path).map_err(|e| write_err(path, e)),
    };
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}
