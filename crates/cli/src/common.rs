//! Pieces every subcommand shares: stack loading, progress bars, JSON output, option groups.

use anyhow::Result;
use clap::Args as ClapArgs;
use hdrkit_core::ExposureStack;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};

/// Global options every command sees.
pub struct Ctx {
    /// `--json`: machine-readable summary on stdout.
    pub json: bool,
    /// Summaries held back until the command's outputs are committed.
    summaries: std::cell::RefCell<Vec<serde_json::Value>>,
}

impl Ctx {
    /// The context of one command.
    pub fn new(json: bool) -> Self {
        Ctx {
            json,
            summaries: Default::default(),
        }
    }

    /// Records the JSON summary (printed by [`Ctx::print_summaries`] when `--json` was given).
    pub fn emit(&self, value: serde_json::Value) {
        if self.json {
            self.summaries.borrow_mut().push(value);
        }
    }

    /// Prints the summaries: only once the outputs they name are in place, so a summary never
    /// reports files that a failed commit removed.
    pub fn print_summaries(&self) {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        for value in self.summaries.borrow_mut().drain(..) {
            // A reader that closed the pipe early (`--json | head`) chose to stop reading: not
            // an error, and no reason to panic as `println!` would.
            let _ = writeln!(
                out,
                "{}",
                serde_json::to_string_pretty(&value).unwrap_or_default()
            );
        }
    }
}

/// Human-facing message on stderr.
pub fn say(msg: impl AsRef<str>) {
    eprintln!("{}", msg.as_ref());
}

/// Where the images of a stack and their exposure times come from.
#[derive(ClapArgs, Clone, Debug)]
pub struct StackArgs {
    /// Exposure times in seconds, in image order; fractions allowed: --times 1/30,1/10,0.5
    #[arg(long, value_name = "T1,T2,...", allow_hyphen_values = true)]
    pub times: Option<String>,
    /// File of lines `path seconds` ('#' comments; paths relative to the file). Given alone, its
    /// paths are the images; given with IMAGES, times are matched to them by file name.
    #[arg(long, value_name = "FILE")]
    pub exposures: Option<PathBuf>,
    /// Bit depth of the images' codes when it is not the container's: e.g. --bits 12 for 12-bit
    /// raw codes stored in 16-bit PNG/TIFF files (as `hdrkit simulate --bits 12` writes them).
    #[arg(long, value_name = "B", value_parser = clap::value_parser!(u8).range(1..=16))]
    pub bits: Option<u8>,
    /// Align the frames first (hand-held brackets): mtb = Ward's median threshold bitmaps,
    /// translation only, up to 2^align-bits − 1 pixels; homography = rotation, scale and
    /// perspective too (ECC on exposure-invariant rank images, started from the MTB shift), the
    /// frames resampled into the middle exposure's geometry. The frames are cropped to their
    /// common area.
    #[arg(long, value_parser = ["mtb", "homography"])]
    pub align: Option<String>,
    /// Largest MTB shift as bits (6: up to 63 px); with --align homography, of its MTB start.
    #[arg(long, default_value_t = hdrkit_align::MtbParams::default().max_bits,
          value_name = "BITS", requires = "align")]
    pub align_bits: u32,
    /// Keep the full frame size when aligning (pixels shifted or warped in are black, which
    /// merges ignore).
    #[arg(long)]
    pub no_crop: bool,
    /// The exposure images (PNG, TIFF or JPEG, 8 or 16 bits). Without --times/--exposures, the
    /// exposure time is read from each image's EXIF.
    #[arg(value_name = "IMAGES")]
    pub images: Vec<PathBuf>,
}

impl StackArgs {
    /// Resolves times with their precedence, checks the command's `outputs` against the inputs,
    /// and decodes every image into a validated stack.
    pub fn load(&self, outputs: &Outputs) -> Result<ExposureStack> {
        if self.images.is_empty() && self.exposures.is_none() {
            anyhow::bail!("no images given: pass IMAGES... or --exposures FILE");
        }
        let list = hdrkit_io::resolve_times(
            &self.images,
            self.times.as_deref(),
            self.exposures.as_deref(),
        )?;
        let inputs: Vec<PathBuf> = list
            .iter()
            .map(|(p, _)| p.clone())
            .chain(self.exposures.clone())
            .collect();
        outputs.check(&inputs)?;
        let stack = self.declare_bits(hdrkit_io::load_stack(&list)?)?;
        stack.check_exposure_order()?;
        let mtb = hdrkit_align::MtbParams {
            max_bits: self.align_bits,
            crop: !self.no_crop,
            ..Default::default()
        };
        match self.align.as_deref() {
            None => return Ok(stack),
            Some("homography") => {}
            Some(_) => {
                let aligned = hdrkit_align::align(&stack, &mtb)?;
                let shifts: Vec<String> = aligned
                    .shifts
                    .iter()
                    .map(|(x, y)| format!("({x},{y})"))
                    .collect();
                say(format!(
                    "aligned to {} (MTB): shifts {}; {}x{} kept",
                    stack.frames()[aligned.reference].name,
                    shifts.join(" "),
                    aligned.stack.width(),
                    aligned.stack.height()
                ));
                return Ok(aligned.stack);
            }
        }
        // Homography: the stack resampled into the reference's geometry, with one line saying
        // what was found for each frame (at its centre: the shift with MTB's sign, rotation,
        // scale; the correlation of the rank images and the iterations).
        let params = hdrkit_align::HomographyParams {
            crop: mtb.crop,
            mtb,
            ..Default::default()
        };
        let aligned = hdrkit_align::align_homography(&stack, &params)?;
        let centre = (
            (stack.width() as f64 - 1.0) / 2.0,
            (stack.height() as f64 - 1.0) / 2.0,
        );
        let mut found = Vec::new();
        for (i, f) in stack.frames().iter().enumerate() {
            if i == aligned.reference {
                continue;
            }
            let r = &aligned.reports[i];
            let Some(m) = aligned.homographies[i].local_motion(centre.0, centre.1) else {
                found.push(format!("{} (no motion at the centre)", f.name));
                continue;
            };
            found.push(format!(
                "{} shift ({:.1},{:.1}) rotation {:.2}° scale {:.4} correlation {:.3} \
                 ({} iterations)",
                f.name, m.shift.0, m.shift.1, m.degrees, m.scale, r.correlation, r.iterations
            ));
        }
        say(format!(
            "aligned to {} (homography): {}; {}x{} kept",
            stack.frames()[aligned.reference].name,
            found.join("; "),
            aligned.stack.width(),
            aligned.stack.height()
        ));
        Ok(aligned.stack)
    }

    /// The images alone, in the order given, for work that needs no exposure times (fusion).
    pub fn load_untimed(&self, outputs: &Outputs) -> Result<Vec<hdrkit_core::CodeImage>> {
        if self.images.is_empty() {
            anyhow::bail!("no images given: pass IMAGES...");
        }
        outputs.check(&self.images)?;
        self.images
            .iter()
            .map(|p| {
                let c = hdrkit_io::read_codes(p)?;
                match self.bits {
                    Some(b) => c
                        .with_bits(b)
                        .map_err(|e| anyhow::anyhow!("{}: {e} (--bits {b})", p.display())),
                    None => Ok(c),
                }
            })
            .collect()
    }

    /// Applies --bits, or hints at it when 16-bit files hold few bits.
    fn declare_bits(&self, stack: ExposureStack) -> Result<ExposureStack> {
        let Some(bits) = self.bits else {
            let max = stack
                .frames()
                .iter()
                .map(|f| f.image.data().max())
                .max()
                .unwrap_or(0);
            if stack.bits() > 8 && u32::from(max) < 1 << (stack.bits() - 2) {
                let used = 32 - u32::from(max).leading_zeros();
                say(format!(
                    "warning: the {}-bit images use codes up to {max} only; if they hold {used}-bit raw codes, pass --bits {used}",
                    stack.bits()
                ));
            }
            return Ok(stack);
        };
        let frames = stack
            .frames()
            .iter()
            .map(|f| {
                let image = f
                    .image
                    .clone()
                    .with_bits(bits)
                    .map_err(|e| anyhow::anyhow!("{}: {e} (--bits {bits})", f.name))?;
                Ok(hdrkit_core::Frame { image, ..f.clone() })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(ExposureStack::new(frames)?)
    }
}

/// Reads a response file for `stack`: its bit depth must be the stack's (a response recovered
/// from other data rarely fits), unless `resample` allows interpolating it to the stack's depth.
pub fn read_response_for(
    path: &Path,
    stack: &ExposureStack,
    resample: bool,
) -> Result<hdrkit_core::Response> {
    let fix = format!(
        "pass --bits if the images hold {}-bit codes, or --resample-response to interpolate the curve to {} bits",
        "{}",
        stack.bits()
    );
    read_response_checked(path, stack.bits(), stack.channels(), resample, &fix)
}

/// Reads a response file for images of `bits`-bit codes with `channels` channels, refusing
/// another bit depth (unless `resample`) or channel count. `fix` says what the user can do about
/// a depth mismatch; a `{}` in it stands for the response's depth.
pub fn read_response_checked(
    path: &Path,
    bits: u8,
    channels: usize,
    resample: bool,
    fix: &str,
) -> Result<hdrkit_core::Response> {
    let r = hdrkit_io::read_response(path)?;
    if r.bits() != bits && !resample {
        anyhow::bail!(
            "{}: a {}-bit response ({} rows) for {}-bit images; {}",
            path.display(),
            r.bits(),
            r.levels(),
            bits,
            fix.replace("{}", &r.bits().to_string())
        );
    }
    if r.channels() != 1 && r.channels() != channels {
        anyhow::bail!(
            "{}: a {}-channel response for {}-channel images",
            path.display(),
            r.channels(),
            channels
        );
    }
    Ok(r)
}

/// A progress bar on stderr, drawn only when stderr is a terminal and `--json` is off.
pub fn progress_bar(ctx: &Ctx, total: u64, what: &str) -> ProgressBar {
    let target = if ctx.json {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// How an output is written, for checking its name before any work.
#[derive(Clone, Copy, Debug)]
pub enum Format {
    /// A radiance map by extension (`hdrkit_io::write_radiance`).
    Radiance,
    /// A PNG picture.
    Png,
    /// Integer codes: PNG or TIFF (`hdrkit_io::write_codes`).
    Codes,
    /// A folder, created if needed.
    Folder,
    /// Any name (a text file such as a response table).
    Any,
}

/// Every output of a command, checked together before any work: each name suits its format,
/// each is absent or a regular file in an existing folder (never a device, FIFO, socket or link),
/// none is an input (compared as files, through links) and no two are the same file.
#[derive(Default)]
pub struct Outputs<'a> {
    list: Vec<(&'a Path, Format)>,
}

impl<'a> Outputs<'a> {
    /// No outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an output.
    pub fn with(mut self, path: &'a Path, format: Format) -> Self {
        self.list.push((path, format));
        self
    }

    /// Adds an optional output.
    pub fn with_opt(self, path: Option<&'a PathBuf>, format: Format) -> Self {
        match path {
            Some(p) => self.with(p, format),
            None => self,
        }
    }

    /// Checks the outputs against each other and against `inputs`.
    pub fn check(&self, inputs: &[PathBuf]) -> Result<()> {
        let mut files = Vec::new();
        for &(path, format) in &self.list {
            let exts: &[&str] = match format {
                Format::Radiance => {
                    hdrkit_io::check_radiance_output(path)?;
                    &[]
                }
                Format::Png => &["png"],
                Format::Codes => &["png", "tif", "tiff"],
                Format::Any => &[],
                Format::Folder => {
                    check_folder_output(path)?;
                    continue;
                }
            };
            if !exts.is_empty() && !exts.contains(&extension(path).as_str()) {
                anyhow::bail!(
                    "{}: unsupported output name: this output is written as {}; name it .{}",
                    path.display(),
                    exts[0].to_ascii_uppercase(),
                    exts.join(" or .")
                );
            }
            files.push(path);
        }
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        hdrkit_io::check_outputs(&files, &inputs)?;
        Ok(())
    }
}

/// An output folder must be a folder (or a link to one) or absent. (An absent folder cannot be
/// an input, and an existing one is only added to.)
fn check_folder_output(dir: &Path) -> Result<()> {
    if std::fs::symlink_metadata(dir).is_ok() && !dir.is_dir() {
        anyhow::bail!(
            "{}: the output folder is a file, not a folder",
            dir.display()
        );
    }
    Ok(())
}

/// Reads a radiance map; NaN/Inf values are an error unless `allow_non_finite`, which sets them to 0.
pub fn read_radiance(path: &Path, allow_non_finite: bool) -> Result<hdrkit_core::Radiance> {
    let mut img = hdrkit_io::read_radiance(path)?;
    if allow_non_finite {
        img.zero_non_finite();
    } else if let Err(e) = hdrkit_io::ensure_finite(path, &img) {
        anyhow::bail!("{e} (pass --allow-non-finite to treat such values as 0)");
    }
    Ok(img)
}

/// An image read as values for comparison or display: radiance files as they are, camera/picture
/// files (PNG, JPEG, integer TIFF) as their codes divided by the largest code of their depth.
pub struct LoadedImage {
    /// The values (radiance, or display-encoded codes in 0..1).
    pub img: hdrkit_core::Radiance,
    /// Bit depth of a picture file; `None` for a radiance file.
    pub bits: Option<u8>,
}

impl LoadedImage {
    /// Whether the values are display-encoded picture codes (not radiance).
    pub fn is_picture(&self) -> bool {
        self.bits.is_some()
    }
}

/// Reads any supported image: .hdr/.pic/.exr/.pfm/float .tif as radiance, .png/.jpg/integer .tif
/// as normalised codes. NaN/Inf follow [`read_radiance`]'s rule.
pub fn read_any_image(path: &Path, allow_non_finite: bool) -> Result<LoadedImage> {
    let ext = extension(path);
    let picture = is_picture_file(path);
    // Float TIFFs are radiance: a failed integer decode falls through to the radiance reader.
    let codes = if picture {
        match hdrkit_io::read_codes(path) {
            Ok(c) => Some(c),
            Err(e) if !matches!(ext.as_str(), "tif" | "tiff") => return Err(e.into()),
            Err(_) => None,
        }
    } else {
        None
    };
    Ok(match codes {
        Some(c) => LoadedImage {
            img: c.normalized(),
            bits: Some(c.bits()),
        },
        None => LoadedImage {
            img: read_radiance(path, allow_non_finite)?,
            bits: None,
        },
    })
}

/// Parses `LOW,HIGH` (two numbers) for options such as `--range` and `--percentiles`.
pub fn parse_f64_pair(s: &str) -> std::result::Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("{s:?}: expected LOW,HIGH"))?;
    let p = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("{s:?}: {e}"));
    Ok((p(a)?, p(b)?))
}

/// Two numbers given as `LOW,HIGH`, shown the same way (so that clap can show a library's
/// default pair in `--help`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair(pub f64, pub f64);

impl std::str::FromStr for Pair {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        parse_f64_pair(s).map(|(a, b)| Pair(a, b))
    }
}

impl std::fmt::Display for Pair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{}", self.0, self.1)
    }
}

impl From<[f64; 2]> for Pair {
    fn from([a, b]: [f64; 2]) -> Self {
        Pair(a, b)
    }
}

impl From<(f64, f64)> for Pair {
    fn from((a, b): (f64, f64)) -> Self {
        Pair(a, b)
    }
}

/// Exposure times given as `T1,T2,...` (seconds, fractions allowed), shown the same way.
#[derive(Clone, Debug, PartialEq)]
pub struct Times(pub Vec<f64>);

impl std::str::FromStr for Times {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        hdrkit_io::parse_times(s)
            .map(Times)
            .map_err(|e| e.to_string())
    }
}

impl std::fmt::Display for Times {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let t: Vec<String> = self.0.iter().map(f64::to_string).collect();
        f.write_str(&t.join(","))
    }
}

impl From<Vec<f64>> for Times {
    fn from(t: Vec<f64>) -> Self {
        Times(t)
    }
}

/// `--repeat N` of commands that time their stage for benchmarks.
#[derive(ClapArgs, Clone, Copy, Debug)]
pub struct RepeatArgs {
    /// Benchmarking: run the stage N times (default once) and report the median time in
    /// --json, as a peer's in-process timing would (decoding excluded).
    #[arg(long, value_name = "N", hide_short_help = true,
          value_parser = clap::builder::TypedValueParser::map(clap::value_parser!(u16).range(1..=1000), usize::from))]
    pub repeat: Option<usize>,
}

impl RepeatArgs {
    /// Runs `stage` as often as asked; its last result, the median time in ms and the runs.
    pub fn run<T>(&self, mut stage: impl FnMut() -> Result<T>) -> Result<(T, f64, usize)> {
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..self.repeat.unwrap_or(1) {
            let clock = std::time::Instant::now();
            last = Some(stage()?);
            times.push(clock.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let last = last.ok_or_else(|| anyhow::anyhow!("--repeat must be at least 1"))?;
        Ok((last, times[times.len() / 2], times.len()))
    }
}

/// A `--json` summary: the command's own fields with a library report's laid in (the report's
/// field names are the keys; a command's field of the same name wins).
pub fn with_report(
    mut summary: serde_json::Value,
    report: &impl serde::Serialize,
) -> serde_json::Value {
    if let (Some(out), Ok(serde_json::Value::Object(fields))) =
        (summary.as_object_mut(), serde_json::to_value(report))
    {
        for (k, v) in fields {
            out.entry(k).or_insert(v);
        }
    }
    summary
}

/// The file name's extension, lower-case ("" when there is none).
pub fn extension(p: &Path) -> String {
    p.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether the name says PNG.
pub fn is_png(p: &Path) -> bool {
    extension(p) == "png"
}

/// Whether the name is a picture format holding camera codes (PNG, JPEG, TIFF; a TIFF may also
/// hold floats, which readers then try as radiance).
pub fn is_picture_file(p: &Path) -> bool {
    matches!(
        extension(p).as_str(),
        "png" | "jpg" | "jpeg" | "tif" | "tiff"
    )
}

/// The virtual camera's sensor (`simulate`, `capture --virtual`).
#[derive(ClapArgs, Clone, Debug)]
pub struct CameraArgs {
    /// Response curve: linear, srgb, gamma[:G], filmic[:C], or a response CSV file (inverse
    /// table). Default: srgb (`--curve linear` for the stereo seed's cameras; `simulate --format
    /// dng` has a linear sensor and takes no --curve).
    #[arg(long)]
    pub curve: Option<String>,
    /// Bits per code, 1..16. Default: 8 (`simulate --format dng`: 14, within 10..16).
    #[arg(long)]
    pub bits: Option<u8>,
    /// Full-well capacity in electrons (sets shot noise); 0 renders without noise.
    #[arg(long, default_value_t = hdrkit_simulate::Camera::default().full_well_electrons)]
    pub full_well: f64,
    /// Read noise, electrons (standard deviation).
    #[arg(long, default_value_t = hdrkit_simulate::Camera::default().read_noise_electrons)]
    pub read_noise: f64,
    /// Leave out photon shot noise.
    #[arg(long)]
    pub no_shot_noise: bool,
    /// Noise seed.
    #[arg(long, default_value_t = hdrkit_simulate::Camera::default().seed)]
    pub seed: u64,
}

impl CameraArgs {
    /// The camera, with `default_curve` when --curve is not given and 8 bits when --bits is not
    /// given; validated.
    pub fn camera(&self, default_curve: &str) -> Result<hdrkit_simulate::Camera> {
        self.camera_with(default_curve, hdrkit_simulate::Camera::default().bits)
    }

    /// [`CameraArgs::camera`] with `default_bits` when --bits is not given.
    pub fn camera_with(
        &self,
        default_curve: &str,
        default_bits: u8,
    ) -> Result<hdrkit_simulate::Camera> {
        use hdrkit_simulate::{Camera, Curve};
        let spec = self.curve.as_deref().unwrap_or(default_curve);
        let curve = if Path::new(spec).is_file() {
            Curve::Table(hdrkit_io::read_response(spec.as_ref())?)
        } else {
            Curve::parse(spec)?
        };
        let camera = Camera {
            curve,
            bits: self.bits.unwrap_or(default_bits),
            full_well_electrons: self.full_well,
            shot_noise: !self.no_shot_noise,
            read_noise_electrons: self.read_noise,
            seed: self.seed,
            ..Camera::default()
        };
        camera.validate()?;
        Ok(camera)
    }
}

/// The value parser of an option that takes a library enum (parsed by its `FromStr`), listing
/// `names` as the possible values in `--help` and in the error for a wrong one.
pub fn kinds<T>(names: &'static [&'static str]) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::fmt::Display,
{
    clap::builder::TypedValueParser::try_map(clap::builder::PossibleValuesParser::new(names), |s| {
        s.parse::<T>().map_err(|e| e.to_string())
    })
}

/// The command-line spelling of a library option field: `shared_weight` → `--shared-weight`.
pub fn option_name(field: &str) -> String {
    format!("--{}", field.replace('_', "-"))
}

/// The tone-mapping stage's refusal worded with the command-line names.
pub fn tonemap_error(e: hdrkit_tonemap::TonemapError) -> anyhow::Error {
    use hdrkit_tonemap::TonemapError;
    match e {
        TonemapError::NotApplicable {
            option,
            operator,
            applies_to,
        } => anyhow::anyhow!(
            "{} does not apply to --operator {operator} (only to {applies_to})",
            option_name(option)
        ),
        TonemapError::Param(e) => anyhow::anyhow!(
            "{} {} is outside its range: {}",
            option_name(e.name),
            e.value,
            e.range
        ),
        e => e.into(),
    }
}
