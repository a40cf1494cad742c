//! Frame sequences in and out.
//!
//! **In**: a [`FrameSequence`] is one camera's LDR frames (files) with their exposure times and
//! the length of the exposure cycle, loaded lazily one frame at a time. The frames come from a
//! [`FramesSpec`]: a folder per camera, or a pattern (`left_%04d.png`, `frames/*.tif`). Files are
//! ordered by the frame number in their names (the last run of digits in the file stem), and
//! the numbering must have no gaps. Times come from a [`TimesSpec`]: a text file with one time per
//! frame, a list, or a cycle of `N` times repeated over the frames (`1/240,1/60`).
//!
//! **Out**: an [`HdrSink`] takes HDR frames one at a time: [`ExrSequenceWriter`]
//! (`<dir>/<prefix>_00000.exr`, …, each written atomically) or [`RawVideoSink`] (the raw radiance
//! video of [`crate::rawvideo`]). [`open_sink`] picks one by the output path.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use hdrkit_core::{CodeImage, Radiance};

use crate::error::{Result, VideoError};
use crate::rawvideo::{RawVideoInfo, RawVideoWriter};

/// Image file extensions a folder listing takes (what `hdrkit_io::read_codes` reads).
pub const FRAME_EXTENSIONS: [&str; 5] = ["png", "tif", "tiff", "jpg", "jpeg"];

/// Radiance file extensions of an HDR sequence folder (what `hdrkit_io::read_radiance` reads).
pub const RADIANCE_EXTENSIONS: [&str; 6] = ["exr", "hdr", "pfm", "pic", "tif", "tiff"];

/// Where a camera's frames are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FramesSpec {
    /// Every image file in the folder (extensions [`FRAME_EXTENSIONS`], hidden files skipped).
    Folder(PathBuf),
    /// A file pattern: printf-like (`left_%04d.png`, `%d`; `%%` is a literal `%`) or a glob with
    /// `*` and `?` in the file name (`frames/*.tif`). The folder part is literal.
    Pattern(String),
}

impl FramesSpec {
    /// A folder when `s` names an existing folder or has no `%`, `*` or `?`; a pattern
    /// otherwise.
    pub fn parse(s: &str) -> FramesSpec {
        let p = Path::new(s);
        let name = p.file_name().and_then(OsStr::to_str).unwrap_or("");
        if p.is_dir() || !(name.contains('%') || name.contains('*') || name.contains('?')) {
            FramesSpec::Folder(p.to_path_buf())
        } else {
            FramesSpec::Pattern(s.to_string())
        }
    }

    fn describe(&self) -> String {
        match self {
            FramesSpec::Folder(p) => format!("folder {}", p.display()),
            FramesSpec::Pattern(p) => format!("pattern {p}"),
        }
    }
}

/// Where a camera's exposure times come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TimesSpec {
    /// A text file with one exposure time per frame, in frame order (seconds, `1/60` fractions
    /// allowed; `#` comments and blank lines skipped), see [`read_times_file`].
    File(PathBuf),
    /// One time per frame.
    List(Vec<f64>),
    /// `N` times repeated over the frames (frame `i` has `cycle[i % N]`).
    Cycle(Vec<f64>),
}

impl TimesSpec {
    /// A cycle from a comma-separated list such as `"1/240,1/60"`.
    pub fn parse_cycle(s: &str) -> Result<TimesSpec> {
        let t = hdrkit_io::parse_times(s).map_err(|e| VideoError::Times(e.to_string()))?;
        Ok(TimesSpec::Cycle(t))
    }
}

/// Reads an exposure-times file: one time per frame per line (a decimal or fraction, parsed as
/// `hdrkit_io::parse_times` does), `#` comments and blank lines skipped. A line of the form
/// `PATH SECONDS` (an `hdrkit_io` exposure list) is also accepted; its time is taken and its path
/// ignored (the frames come from the folder or pattern).
pub fn read_times_file(path: &Path) -> Result<Vec<f64>> {
    let bytes = hdrkit_io::inputs::read(path).map_err(|e| VideoError::io(path, e))?;
    let text = String::from_utf8_lossy(&bytes);
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if line.contains(',') {
            return Err(VideoError::Times(format!(
                "{}:{}: one exposure time per line expected, got {line:?}",
                path.display(),
                i + 1
            )));
        }
        // The whole line (`1/60`, `1 / 60`), else its last word (a `PATH SECONDS` line).
        let t = hdrkit_io::parse_times(line)
            .or_else(|e| match line.rsplit_once(char::is_whitespace) {
                Some((_, last)) => hdrkit_io::parse_times(last).map_err(|_| e),
                None => Err(e),
            })
            .map_err(|e| VideoError::Times(format!("{}:{}: {e}", path.display(), i + 1)))?;
        out.extend(t);
    }
    if out.is_empty() {
        return Err(VideoError::Times(format!(
            "{}: no exposure times",
            path.display()
        )));
    }
    Ok(out)
}

/// The last run of ASCII digits in `stem`, as a number.
fn frame_number(stem: &str) -> Option<u64> {
    let b = stem.as_bytes();
    let end = b.iter().rposition(u8::is_ascii_digit)? + 1;
    let start = b[..end]
        .iter()
        .rposition(|c| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

/// Matches `name` against a glob with `*` (any run) and `?` (any one character).
fn glob_match(pat: &[char], name: &[char]) -> bool {
    let (mut p, mut n) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while n < name.len() {
        if p < pat.len() && (pat[p] == '?' || pat[p] == name[n]) {
            p += 1;
            n += 1;
        } else if p < pat.len() && pat[p] == '*' {
            star = Some((p, n));
            p += 1;
        } else if let Some((sp, sn)) = star {
            p = sp + 1;
            n = sn + 1;
            star = Some((sp, sn + 1));
        } else {
            return false;
        }
    }
    pat[p..].iter().all(|&c| c == '*')
}

/// A parsed printf-like file name: prefix, minimum digits, suffix.
struct Printf {
    prefix: String,
    width: usize,
    suffix: String,
}

fn parse_printf(name: &str) -> Result<Option<Printf>> {
    let bad = |m: &str| VideoError::Sequence(format!("pattern {name:?}: {m}"));
    let mut prefix = String::new();
    let mut conv: Option<(usize, String)> = None;
    let mut chars = name.chars().peekable();
    while let Some(c) = chars.next() {
        let target = match &mut conv {
            Some((_, s)) => s,
            None => &mut prefix,
        };
        if c != '%' {
            target.push(c);
            continue;
        }
        if chars.peek() == Some(&'%') {
            chars.next();
            target.push('%');
            continue;
        }
        let mut spec = String::new();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() {
                spec.push(d);
                chars.next();
            } else {
                break;
            }
        }
        if chars.next() != Some('d') {
            return Err(bad("only %d, %Nd and %0Nd conversions are supported"));
        }
        if conv.is_some() {
            return Err(bad("more than one %d conversion"));
        }
        let width = if spec.is_empty() {
            1
        } else {
            spec.parse::<usize>().map_err(|_| bad("bad field width"))?
        };
        conv = Some((width.max(1), String::new()));
    }
    Ok(conv.map(|(width, suffix)| Printf {
        prefix,
        width,
        suffix,
    }))
}

fn dir_entries(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let dir_or_cwd = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let rd = std::fs::read_dir(dir_or_cwd).map_err(|e| VideoError::io(dir_or_cwd, e))?;
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|e| VideoError::io(dir_or_cwd, e))?;
        let Some(name) = e.file_name().to_str().map(str::to_string) else {
            continue;
        };
        if name.starts_with('.') {
            continue;
        }
        let path = e.path();
        if path.is_file() {
            out.push((name, path));
        }
    }
    Ok(out)
}

/// Lists the frames of `spec` in frame order; checks that the numbering has no gap and no
/// duplicate. In a folder where no file has a number, files are taken in name order.
pub fn list_frames(spec: &FramesSpec) -> Result<Vec<PathBuf>> {
    list_frames_with(spec, &FRAME_EXTENSIONS)
}

/// [`list_frames`] for files with other extensions (lower case, without the dot) in a folder,
/// e.g. [`RADIANCE_EXTENSIONS`] for an HDR sequence; a pattern names its files itself.
pub fn list_frames_with(spec: &FramesSpec, extensions: &[&str]) -> Result<Vec<PathBuf>> {
    let what = spec.describe();
    // (number, name, path)
    let mut found: Vec<(Option<u64>, String, PathBuf)> = Vec::new();
    match spec {
        FramesSpec::Folder(dir) => {
            if !dir.is_dir() {
                return Err(VideoError::Sequence(format!("{what}: not a folder")));
            }
            for (name, path) in dir_entries(dir)? {
                let ext = Path::new(&name)
                    .extension()
                    .and_then(OsStr::to_str)
                    .map(str::to_ascii_lowercase)
                    .unwrap_or_default();
                if extensions.contains(&ext.as_str()) {
                    let stem = Path::new(&name)
                        .file_stem()
                        .and_then(OsStr::to_str)
                        .unwrap_or("");
                    found.push((frame_number(stem), name, path));
                }
            }
        }
        FramesSpec::Pattern(pat) => {
            let p = Path::new(pat);
            let dir = p.parent().unwrap_or(Path::new(""));
            let name = p
                .file_name()
                .and_then(OsStr::to_str)
                .ok_or_else(|| VideoError::Sequence(format!("{what}: no file name part")))?;
            if dir.to_string_lossy().contains(['%', '*', '?']) {
                return Err(VideoError::Sequence(format!(
                    "{what}: only the file name may hold %d, * or ?"
                )));
            }
            if let Some(pf) = parse_printf(name)? {
                for (n, path) in dir_entries(dir)? {
                    let Some(mid) = n
                        .strip_prefix(&pf.prefix)
                        .and_then(|r| r.strip_suffix(&pf.suffix))
                    else {
                        continue;
                    };
                    if mid.len() >= pf.width && mid.bytes().all(|b| b.is_ascii_digit()) {
                        found.push((mid.parse().ok(), n, path));
                    }
                }
            } else {
                let pc: Vec<char> = name.chars().collect();
                for (n, path) in dir_entries(dir)? {
                    let nc: Vec<char> = n.chars().collect();
                    if glob_match(&pc, &nc) {
                        let stem = Path::new(&n)
                            .file_stem()
                            .and_then(OsStr::to_str)
                            .unwrap_or("");
                        found.push((frame_number(stem), n, path));
                    }
                }
            }
        }
    }
    if found.is_empty() {
        return Err(VideoError::Sequence(format!("{what}: no frames found")));
    }
    let numbered = found.iter().filter(|f| f.0.is_some()).count();
    if numbered == 0 {
        found.sort_by(|a, b| a.1.cmp(&b.1));
        return Ok(found.into_iter().map(|f| f.2).collect());
    }
    if let Some(f) = found.iter().find(|f| f.0.is_none()) {
        return Err(VideoError::Sequence(format!(
            "{what}: {} has no frame number while other frames do",
            f.2.display()
        )));
    }
    found.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    let (first, last) = (
        found[0].0.unwrap_or(0),
        found[found.len() - 1].0.unwrap_or(0),
    );
    for w in found.windows(2) {
        let (a, b) = (w[0].0.unwrap_or(0), w[1].0.unwrap_or(0));
        if a == b {
            return Err(VideoError::Sequence(format!(
                "{what}: {} and {} both have frame number {a}",
                w[0].2.display(),
                w[1].2.display()
            )));
        }
        if b > a.saturating_add(1) {
            return Err(VideoError::MissingFrame {
                index: a.saturating_add(1),
                source_name: what,
                first,
                last,
            });
        }
    }
    Ok(found.into_iter().map(|f| f.2).collect())
}

/// Size, channels and bit depth shared by the frames of a sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameFormat {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Channels.
    pub channels: usize,
    /// Bits per code.
    pub bits: u8,
}

impl FrameFormat {
    /// The format of a code image.
    pub fn of(img: &CodeImage) -> FrameFormat {
        FrameFormat {
            width: img.width(),
            height: img.height(),
            channels: img.channels(),
            bits: img.bits(),
        }
    }
}

impl std::fmt::Display for FrameFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}x{}, {} channel(s), {} bits",
            self.width, self.height, self.channels, self.bits
        )
    }
}

/// The smallest period `p` (1..=n) with `t[i] == t[i % p]` for every `i` (relative 1e-9).
fn smallest_period(t: &[f64]) -> usize {
    (1..=t.len())
        .find(|&p| (0..t.len()).all(|i| same_time(t[i], t[i % p])))
        .unwrap_or(t.len().max(1))
}

fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// One camera's frames with their exposure times, loaded lazily.
#[derive(Debug)]
pub struct FrameSequence {
    camera: String,
    paths: Vec<PathBuf>,
    times: Vec<f64>,
    cycle: usize,
    /// Whether the cycle's length was stated rather than found from the times.
    stated: bool,
    /// The format of the first frame loaded, and that frame's path.
    format: OnceLock<(FrameFormat, PathBuf)>,
}

impl FrameSequence {
    /// Lists the frames of `frames`, pairs them with `times` and checks the exposure cycle.
    ///
    /// With `cycle = Some(n)` the times must repeat every `n` frames (a [`TimesSpec::Cycle`]
    /// must have `n` entries); with `None` the cycle is the given cycle's length or, for a list
    /// or file, the smallest period of the times (the frame count when they do not repeat).
    pub fn open(
        camera: impl Into<String>,
        frames: &FramesSpec,
        times: &TimesSpec,
        cycle: Option<usize>,
    ) -> Result<FrameSequence> {
        let paths = list_frames(frames)?;
        let what = frames.describe();
        let (times, cycle) = match times {
            TimesSpec::Cycle(c) => {
                if c.is_empty() {
                    return Err(VideoError::Times("empty exposure cycle".into()));
                }
                if let Some(n) = cycle.filter(|&n| n != c.len()) {
                    return Err(VideoError::Times(format!(
                        "a cycle of {} exposure times given for a stated cycle of {n}",
                        c.len()
                    )));
                }
                let t = (0..paths.len()).map(|i| c[i % c.len()]).collect();
                (t, Some(c.len()))
            }
            TimesSpec::List(t) => (t.clone(), cycle),
            TimesSpec::File(p) => {
                let t = read_times_file(p)?;
                if t.len() != paths.len() {
                    return Err(VideoError::Sequence(format!(
                        "{}: {} exposure times for {} frames in {what}",
                        p.display(),
                        t.len(),
                        paths.len()
                    )));
                }
                (t, cycle)
            }
        };
        if times.len() != paths.len() {
            return Err(VideoError::Sequence(format!(
                "{} exposure times for {} frames in {what}",
                times.len(),
                paths.len()
            )));
        }
        FrameSequence::new(camera, paths, times, cycle)
    }

    /// A sequence from explicit paths (in frame order) and one time per frame; checks the times
    /// (positive, finite, one per frame) and the cycle as [`Self::open`] does.
    pub fn new(
        camera: impl Into<String>,
        paths: Vec<PathBuf>,
        times: Vec<f64>,
        cycle: Option<usize>,
    ) -> Result<FrameSequence> {
        if paths.is_empty() {
            return Err(VideoError::Sequence("no frames".into()));
        }
        if times.len() != paths.len() {
            return Err(VideoError::Sequence(format!(
                "{} exposure times for {} frames",
                times.len(),
                paths.len()
            )));
        }
        if let Some(i) = times.iter().position(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(VideoError::Times(format!(
                "frame {i} ({}): exposure time {} s is not a positive finite number",
                paths[i].display(),
                times[i]
            )));
        }
        let stated = cycle.is_some();
        let cycle = match cycle {
            Some(0) => return Err(VideoError::Times("exposure cycle of length 0".into())),
            Some(n) if n > times.len() => {
                return Err(VideoError::Times(format!(
                    "an exposure cycle of {n} needs at least {n} frames, the sequence has {}",
                    times.len()
                )))
            }
            Some(n) => {
                if let Some(i) = (n..times.len()).find(|&i| !same_time(times[i], times[i % n])) {
                    return Err(VideoError::Times(format!(
                        "frame {i} ({}) breaks the exposure cycle of {n}: {} s where frame {} \
                         had {} s",
                        paths[i].display(),
                        times[i],
                        i % n,
                        times[i % n]
                    )));
                }
                n
            }
            None => smallest_period(&times),
        };
        Ok(FrameSequence {
            camera: camera.into(),
            paths,
            times,
            cycle,
            stated,
            format: OnceLock::new(),
        })
    }

    /// The camera's name.
    pub fn camera(&self) -> &str {
        &self.camera
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.paths.len()
    }

    /// Whether there are no frames (never true for a constructed sequence).
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty()
    }

    /// The frame files, in frame order.
    pub fn paths(&self) -> &[PathBuf] {
        &self.paths
    }

    /// Exposure time of every frame, seconds.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Length of the exposure cycle (`N`: frame `i` has the time of frame `i % N`).
    pub fn cycle_len(&self) -> usize {
        self.cycle
    }

    /// The exposures the sequence cycles through, as the temporal mode needs them: the first
    /// [`cycle_len`](Self::cycle_len) times, two or more, and distinct unless the cycle's length
    /// was stated (times that never repeat are found to "cycle" once over the whole sequence).
    pub fn exposure_cycle(&self) -> Result<&[f64]> {
        let cycle = &self.times[..self.cycle];
        let mut distinct = cycle.to_vec();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        if !self.stated && distinct.len() < cycle.len() {
            return Err(VideoError::Times(format!(
                "{} camera: the exposure times do not repeat with a fixed cycle (times {:?} s); \
                 state the cycle's length (--cycle N) to have the first frame that breaks it named",
                self.camera, self.times
            )));
        }
        if cycle.len() < 2 {
            return Err(VideoError::Times(format!(
                "{} camera: the frames all have one exposure time ({} s): the temporal mode needs \
                 a cycle of two or more",
                self.camera, cycle[0]
            )));
        }
        Ok(cycle)
    }

    /// The format of the frames, once a frame has been loaded.
    pub fn format(&self) -> Option<FrameFormat> {
        self.format.get().map(|f| f.0)
    }

    /// Loads frame `i` (its codes and exposure time). Its size, channels and bit depth must match
    /// the first frame loaded; otherwise [`VideoError::FrameFormat`] names the file.
    pub fn load(&self, i: usize) -> Result<(CodeImage, f64)> {
        let path = self.paths.get(i).ok_or_else(|| {
            VideoError::Parameter(format!("frame {i} of a {}-frame sequence", self.len()))
        })?;
        let img = hdrkit_io::read_codes(path)?;
        let fmt = FrameFormat::of(&img);
        let (want, first) = self.format.get_or_init(|| (fmt, path.clone()));
        if fmt != *want {
            return Err(VideoError::FrameFormat {
                path: path.clone(),
                msg: format!(
                    "frame {i} is {fmt}, the sequence ({}) is {want}",
                    first.display()
                ),
            });
        }
        Ok((img, self.times[i]))
    }

    /// Loads every frame in turn (one in memory at a time) to check they share one format.
    pub fn check_frames(&self) -> Result<FrameFormat> {
        for i in 0..self.len() {
            self.load(i)?;
        }
        self.format()
            .ok_or_else(|| VideoError::Sequence("no frames".into()))
    }

    /// The frames in order, loaded one at a time.
    pub fn frames(&self) -> impl Iterator<Item = Result<(CodeImage, f64)>> + '_ {
        (0..self.len()).map(move |i| self.load(i))
    }
}

/// A destination for HDR frames, one at a time.
pub trait HdrSink {
    /// Appends the next frame.
    fn write(&mut self, frame: &Radiance) -> Result<()>;
    /// Completes the output (after this, writes fail). Until then nothing incomplete is left in
    /// place of the final output.
    fn finish(&mut self) -> Result<()>;
    /// Frames written so far.
    fn frames_written(&self) -> u64;
}

/// Writes `<dir>/<prefix>_00000.exr`, `<prefix>_00001.exr`, … (32-bit float OpenEXR through
/// `hdrkit_io::write_radiance`, each file written to a temporary file and renamed).
#[derive(Debug)]
pub struct ExrSequenceWriter {
    dir: PathBuf,
    prefix: String,
    overwrite: bool,
    written: u64,
    shape: Option<(usize, usize, usize)>,
    finished: bool,
}

impl ExrSequenceWriter {
    /// The file name of frame `i`.
    pub fn frame_name(prefix: &str, i: u64) -> String {
        format!("{prefix}_{i:05}.exr")
    }

    /// Starts a sequence in `dir` (created when absent). Without `overwrite`, a folder that
    /// already holds `<prefix>_NNNNN.exr` files is an error; with it, they are replaced and those
    /// numbered beyond the new sequence are removed by [`HdrSink::finish`].
    pub fn create(dir: &Path, prefix: &str, overwrite: bool) -> Result<ExrSequenceWriter> {
        if prefix.is_empty() || prefix.contains(['/', '\\']) {
            return Err(VideoError::Parameter(format!(
                "EXR sequence prefix {prefix:?} must be a non-empty file name"
            )));
        }
        hdrkit_io::create_output_dir(dir)?;
        let w = ExrSequenceWriter {
            dir: dir.to_path_buf(),
            prefix: prefix.to_string(),
            overwrite,
            written: 0,
            shape: None,
            finished: false,
        };
        if !overwrite {
            if let Some((_, p)) = w.existing()?.first() {
                return Err(VideoError::Sequence(format!(
                    "{} already exists (allow overwriting to replace the sequence)",
                    p.display()
                )));
            }
        }
        Ok(w)
    }

    /// Existing `<prefix>_NNNNN.exr` frames of the folder.
    fn existing(&self) -> Result<Vec<(u64, PathBuf)>> {
        let head = format!("{}_", self.prefix);
        Ok(dir_entries(&self.dir)?
            .into_iter()
            .filter_map(|(n, p)| {
                let mid = n.strip_prefix(&head)?.strip_suffix(".exr")?;
                if mid.len() >= 5 && mid.bytes().all(|b| b.is_ascii_digit()) {
                    Some((mid.parse().ok()?, p))
                } else {
                    None
                }
            })
            .collect())
    }

    /// The folder written to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

impl HdrSink for ExrSequenceWriter {
    fn write(&mut self, frame: &Radiance) -> Result<()> {
        if self.finished {
            return Err(VideoError::Parameter(
                "write after finish on an EXR sequence".into(),
            ));
        }
        let shape = (frame.width(), frame.height(), frame.channels());
        if *self.shape.get_or_insert(shape) != shape {
            let s = self.shape.unwrap_or(shape);
            return Err(VideoError::Inconsistent(format!(
                "frame {} is {}x{}x{}, the sequence {}x{}x{}",
                self.written, shape.0, shape.1, shape.2, s.0, s.1, s.2
            )));
        }
        let path = self.dir.join(Self::frame_name(&self.prefix, self.written));
        hdrkit_io::write_radiance(&path, frame)?;
        self.written += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        if self.overwrite {
            for (n, p) in self.existing()? {
                if n >= self.written {
                    std::fs::remove_file(&p).map_err(|e| VideoError::io(&p, e))?;
                }
            }
        }
        Ok(())
    }

    fn frames_written(&self) -> u64 {
        self.written
    }
}

/// The raw radiance video ([`RawVideoWriter`]) as an [`HdrSink`].
#[derive(Debug)]
pub struct RawVideoSink {
    writer: Option<RawVideoWriter>,
    written: u64,
}

impl RawVideoSink {
    /// Starts a raw video at `path` (see [`RawVideoWriter::create`]; the frame count is declared
    /// up front).
    pub fn create(path: &Path, info: RawVideoInfo) -> Result<RawVideoSink> {
        Ok(RawVideoSink {
            writer: Some(RawVideoWriter::create(path, info)?),
            written: 0,
        })
    }
}

impl HdrSink for RawVideoSink {
    fn write(&mut self, frame: &Radiance) -> Result<()> {
        let w = self
            .writer
            .as_mut()
            .ok_or_else(|| VideoError::Parameter("write after finish on a raw video".into()))?;
        w.write_frame(frame)?;
        self.written += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        match self.writer.take() {
            Some(w) => w.finish(),
            None => Ok(()),
        }
    }

    fn frames_written(&self) -> u64 {
        self.written
    }
}

/// Opens the sink an output path asks for: a `.hkrv` or `.raw` file is a raw radiance video
/// (`info` gives its shared fields); any other path without an extension, or an existing
/// folder, is an EXR sequence in that folder with file names `<prefix>_NNNNN.exr`. Other
/// extensions are an error.
pub fn open_sink(
    path: &Path,
    prefix: &str,
    info: RawVideoInfo,
    overwrite: bool,
) -> Result<Box<dyn HdrSink>> {
    let ext = path
        .extension()
        .and_then(OsStr::to_str)
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        _ if path.is_dir() => Ok(Box::new(ExrSequenceWriter::create(
            path, prefix, overwrite,
        )?)),
        Some("hkrv") | Some("raw") => {
            if path.exists() && !overwrite {
                return Err(VideoError::Sequence(format!(
                    "{} already exists (allow overwriting to replace it)",
                    path.display()
                )));
            }
            Ok(Box::new(RawVideoSink::create(path, info)?))
        }
        None => Ok(Box::new(ExrSequenceWriter::create(
            path, prefix, overwrite,
        )?)),
        Some(e) => Err(VideoError::Parameter(format!(
            "{}: unsupported HDR video output .{e} (a folder for an EXR sequence, or a .hkrv/.raw \
             raw radiance video)",
            path.display()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(times: &[f64], cycle: Option<usize>) -> FrameSequence {
        let paths = (0..times.len())
            .map(|i| PathBuf::from(format!("f{i}.png")))
            .collect();
        FrameSequence::new("left", paths, times.to_vec(), cycle).unwrap()
    }

    #[test]
    fn the_exposure_cycle_is_two_or_more_distinct_times_unless_stated() {
        assert_eq!(
            seq(&[1.0, 4.0, 1.0, 4.0, 1.0], None)
                .exposure_cycle()
                .unwrap(),
            [1.0, 4.0]
        );
        let e = seq(&[1.0, 4.0, 2.0, 4.0], None)
            .exposure_cycle()
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("left camera: the exposure times do not repeat"),
            "{e}"
        );
        let stated = seq(&[1.0, 4.0, 4.0, 1.0, 4.0, 4.0], Some(3));
        assert_eq!(stated.exposure_cycle().unwrap(), [1.0, 4.0, 4.0]);
        let e = seq(&[2.0, 2.0, 2.0], None).exposure_cycle().unwrap_err();
        assert!(e.to_string().contains("all have one exposure time"), "{e}");
    }
}
