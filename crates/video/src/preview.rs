//! Tone-mapped preview video: RGB8 frames (the caller tone-maps) to an H.264 video through
//! `ffmpeg`, or to a PNG sequence without it.
//!
//! [`PreviewWriter`] runs
//! `ffmpeg -y -f rawvideo -pix_fmt rgb24 -s WxH -r FPS -i - -c:v libx264 -pix_fmt yuv420p <tmp>`
//! (odd sizes padded to even ones, which yuv420p needs; `mpeg4` when this ffmpeg has no
//! libx264), pipes the frames to its standard input, and on [`PreviewSink::finish`] waits for it,
//! checks its exit status and renames the temporary file (beside the destination, with the same
//! extension so ffmpeg picks the container) into place. A failure or a dropped writer removes the
//! temporary file. [`PngSequenceWriter`] writes `<dir>/<prefix>_00000.png`, … atomically.

use std::ffi::{OsStr, OsString};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::thread::JoinHandle;

use crate::error::{Result, VideoError};
use hdrkit_core::Radiance;
use hdrkit_tonemap::{encode_u8, SequenceOperator, SequenceTonemapper, Tonemapped};

/// The message for a missing ffmpeg.
pub const FFMPEG_MISSING: &str =
    "ffmpeg not found; install it (Debian: apt install ffmpeg) or write an EXR sequence instead";

/// Frame rate of a preview video when the caller names none (the common video rate).
pub const DEFAULT_PREVIEW_FPS: f64 = 30.0;

/// A destination for 8-bit RGB preview frames (interleaved, `width·height·3` bytes, rows top to
/// bottom).
pub trait PreviewSink {
    /// Appends the next frame.
    fn write_rgb8(&mut self, rgb: &[u8]) -> Result<()>;
    /// Completes the output; later writes fail.
    fn finish(&mut self) -> Result<()>;
    /// Frames written so far.
    fn frames_written(&self) -> u64;
}

fn check_size(width: usize, height: usize) -> Result<usize> {
    if width == 0 || height == 0 || width > 16384 || height > 16384 {
        return Err(VideoError::Parameter(format!(
            "preview size {width}x{height} must be within 1..=16384 per side"
        )));
    }
    Ok(width * height * 3)
}

fn check_frame(rgb: &[u8], bytes: usize, width: usize, height: usize) -> Result<()> {
    if rgb.len() != bytes {
        return Err(VideoError::Inconsistent(format!(
            "preview frame of {} bytes, expected {bytes} ({width}x{height} RGB8)",
            rgb.len()
        )));
    }
    Ok(())
}

/// Whether `ffmpeg` (the program `program`) lists the encoder `name`.
fn has_encoder(program: &OsStr, name: &str) -> Result<bool> {
    let out = Command::new(program)
        .args(["-hide_banner", "-encoders"])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .map_err(|e| spawn_error(program, e))?;
    let text = String::from_utf8_lossy(&out.stdout);
    Ok(text
        .lines()
        .any(|l| l.split_whitespace().nth(1) == Some(name)))
}

fn spawn_error(program: &OsStr, e: std::io::Error) -> VideoError {
    if e.kind() == std::io::ErrorKind::NotFound {
        if Path::new(program).file_name() == Some(OsStr::new("ffmpeg")) {
            VideoError::Encoder(FFMPEG_MISSING.into())
        } else {
            VideoError::Encoder(format!(
                "{} not found; install ffmpeg (Debian: apt install ffmpeg) or write an EXR \
                 sequence instead",
                program.to_string_lossy()
            ))
        }
    } else {
        VideoError::Encoder(format!("cannot run {}: {e}", program.to_string_lossy()))
    }
}

/// A preview video written through ffmpeg.
#[derive(Debug)]
pub struct PreviewWriter {
    child: Option<Child>,
    stdin: Option<ChildStdin>,
    stderr: Option<JoinHandle<String>>,
    tmp: Option<hdrkit_io::TempFile>,
    dest: PathBuf,
    width: usize,
    height: usize,
    bytes: usize,
    frames: u64,
    encoder: &'static str,
}

impl PreviewWriter {
    /// Starts `ffmpeg` (from `PATH`) encoding a `width × height` video at `fps` frames per
    /// second into `path` (its extension picks the container: `.mp4`, `.mkv`, `.mov`, …).
    pub fn start(path: &Path, width: usize, height: usize, fps: f64) -> Result<PreviewWriter> {
        Self::start_with(OsStr::new("ffmpeg"), path, width, height, fps)
    }

    /// [`Self::start`] with another ffmpeg program (a path or a name on `PATH`).
    pub fn start_with(
        program: &OsStr,
        path: &Path,
        width: usize,
        height: usize,
        fps: f64,
    ) -> Result<PreviewWriter> {
        let bytes = check_size(width, height)?;
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(VideoError::Parameter(format!(
                "preview frame rate {fps} must be within (0, 1000]"
            )));
        }
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_else(|| "mp4".into());
        let encoder = if has_encoder(program, "libx264")? {
            "libx264"
        } else {
            "mpeg4"
        };
        let tmp = hdrkit_io::TempFile::create_with_suffix(path, &format!(".{ext}"))?;
        let mut args: Vec<OsString> = [
            "-hide_banner",
            "-loglevel",
            "error",
            "-nostats",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
        ]
        .iter()
        .map(OsString::from)
        .collect();
        args.push(format!("{width}x{height}").into());
        args.push("-r".into());
        args.push(format!("{fps}").into());
        for a in [
            "-i",
            "-",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-c:v",
            encoder,
        ] {
            args.push(a.into());
        }
        if encoder == "mpeg4" {
            args.extend(["-q:v", "3"].map(OsString::from));
        }
        args.extend(["-pix_fmt", "yuv420p"].map(OsString::from));
        args.push(tmp.path().as_os_str().to_owned());
        let mut child = Command::new(program)
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| spawn_error(program, e))?;
        let stdin = child.stdin.take();
        let stderr = child.stderr.take().map(|mut s| {
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                let _ = s.read_to_end(&mut buf);
                String::from_utf8_lossy(&buf).into_owned()
            })
        });
        Ok(PreviewWriter {
            child: Some(child),
            stdin,
            stderr,
            tmp: Some(tmp),
            dest: path.to_path_buf(),
            width,
            height,
            bytes,
            frames: 0,
            encoder,
        })
    }

    /// The encoder in use (`libx264`, or `mpeg4` when ffmpeg lacks libx264).
    pub fn encoder(&self) -> &'static str {
        self.encoder
    }

    /// Waits for ffmpeg and returns its error output when it failed.
    fn wait(&mut self) -> Result<()> {
        drop(self.stdin.take());
        let Some(mut child) = self.child.take() else {
            return Err(VideoError::Encoder(
                "the preview was already finished".into(),
            ));
        };
        let status = child
            .wait()
            .map_err(|e| VideoError::Encoder(format!("waiting for ffmpeg: {e}")))?;
        let log = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        if !status.success() {
            return Err(VideoError::Encoder(format!(
                "ffmpeg failed ({status}) writing {}: {}",
                self.dest.display(),
                log.trim()
            )));
        }
        Ok(())
    }
}

impl PreviewSink for PreviewWriter {
    fn write_rgb8(&mut self, rgb: &[u8]) -> Result<()> {
        check_frame(rgb, self.bytes, self.width, self.height)?;
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(VideoError::Encoder(
                "write after finish on a preview video".into(),
            ));
        };
        if let Err(e) = stdin.write_all(rgb) {
            // ffmpeg stopped: report why.
            return Err(match self.wait() {
                Err(err) => err,
                Ok(()) => VideoError::Encoder(format!("writing to ffmpeg: {e}")),
            });
        }
        self.frames += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        if self.frames == 0 && self.child.is_some() {
            return Err(VideoError::Encoder(format!(
                "{}: no preview frames were written",
                self.dest.display()
            )));
        }
        self.wait()?;
        let tmp = self.tmp.take().ok_or_else(|| {
            VideoError::Encoder(format!(
                "{}: the preview was finished already",
                self.dest.display()
            ))
        })?;
        Ok(tmp.commit()?)
    }

    fn frames_written(&self) -> u64 {
        self.frames
    }
}

impl Drop for PreviewWriter {
    fn drop(&mut self) {
        drop(self.stdin.take());
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        if let Some(h) = self.stderr.take() {
            let _ = h.join();
        }
        // An unfinished temporary file is removed when `tmp` drops.
    }
}

/// A preview as a PNG sequence `<dir>/<prefix>_00000.png`, … (no ffmpeg needed), each file
/// written atomically.
#[derive(Debug)]
pub struct PngSequenceWriter {
    dir: PathBuf,
    prefix: String,
    width: usize,
    height: usize,
    bytes: usize,
    frames: u64,
    finished: bool,
}

impl PngSequenceWriter {
    /// The file name of frame `i`.
    pub fn frame_name(prefix: &str, i: u64) -> String {
        format!("{prefix}_{i:05}.png")
    }

    /// Starts a PNG sequence of `width × height` frames in `dir` (created when absent).
    pub fn create(
        dir: &Path,
        prefix: &str,
        width: usize,
        height: usize,
    ) -> Result<PngSequenceWriter> {
        let bytes = check_size(width, height)?;
        if prefix.is_empty() || prefix.contains(['/', '\\']) {
            return Err(VideoError::Parameter(format!(
                "PNG sequence prefix {prefix:?} must be a non-empty file name"
            )));
        }
        hdrkit_io::create_output_dir(dir)?;
        Ok(PngSequenceWriter {
            dir: dir.to_path_buf(),
            prefix: prefix.to_string(),
            width,
            height,
            bytes,
            frames: 0,
            finished: false,
        })
    }
}

impl PreviewSink for PngSequenceWriter {
    fn write_rgb8(&mut self, rgb: &[u8]) -> Result<()> {
        if self.finished {
            return Err(VideoError::Parameter(
                "write after finish on a PNG sequence".into(),
            ));
        }
        check_frame(rgb, self.bytes, self.width, self.height)?;
        let path = self.dir.join(Self::frame_name(&self.prefix, self.frames));
        hdrkit_io::write_png8(&path, self.width, self.height, 3, rgb)?;
        self.frames += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.finished = true;
        Ok(())
    }

    fn frames_written(&self) -> u64 {
        self.frames
    }
}

/// Opens a preview by its path: an existing folder or a path without an extension is a PNG
/// sequence (`<prefix>_NNNNN.png`); a file path (`.mp4`, `.mkv`, …) is a video through ffmpeg.
pub fn open_preview(
    path: &Path,
    prefix: &str,
    width: usize,
    height: usize,
    fps: f64,
) -> Result<Box<dyn PreviewSink>> {
    if path.is_dir() || path.extension().is_none() {
        Ok(Box::new(PngSequenceWriter::create(
            path, prefix, width, height,
        )?))
    } else {
        Ok(Box::new(PreviewWriter::start(path, width, height, fps)?))
    }
}

/// A tone-mapped frame as the interleaved 8-bit RGB a [`PreviewSink`] takes: encoded,
/// quantised, and a grey frame's channel repeated three times.
pub fn rgb8(frame: &Tonemapped) -> Vec<u8> {
    let bytes = encode_u8(&frame.image, frame.encoding);
    match frame.image.channels() {
        3 => bytes,
        c => bytes.chunks_exact(c).flat_map(|p| [p[0]; 3]).collect(),
    }
}

/// A stereo pair's preview frames: left | right, each view exposed on its own smoothed level
/// ([`SequenceOperator::Exposure`] with its defaults), so neither view flickers and a view
/// brighter than the other is shown so.
#[derive(Clone, Debug)]
pub struct StereoPreview {
    views: [SequenceTonemapper; 2],
}

impl Default for StereoPreview {
    fn default() -> Self {
        let view = || {
            SequenceTonemapper::new(SequenceOperator::Exposure, None, None)
                .expect("the defaults are in range")
        };
        StereoPreview {
            views: [view(), view()],
        }
    }
}

impl StereoPreview {
    /// The next pair (both views the same size) as one RGB8 frame twice as wide.
    pub fn frame(&mut self, left: &Radiance, right: &Radiance) -> Result<Vec<u8>> {
        let (w, h) = (left.width(), left.height());
        if (right.width(), right.height()) != (w, h) {
            return Err(VideoError::Parameter(format!(
                "the preview's views differ in size: {w}x{h} and {}x{}",
                right.width(),
                right.height()
            )));
        }
        let l = rgb8(&self.views[0].next(left));
        let r = rgb8(&self.views[1].next(right));
        let mut out = Vec::with_capacity(w * h * 6);
        for (a, b) in l.chunks_exact(w * 3).zip(r.chunks_exact(w * 3)) {
            out.extend_from_slice(a);
            out.extend_from_slice(b);
        }
        Ok(out)
    }
}
