//! The comparison protocol of a test image against a reference: which metrics by default for
//! pictures and for radiance, how pictures become light (the GOG display model), the exposure
//! fit, the absolute scaling the PU21 metrics and ColorVideoVDP need, and which failures are a
//! skipped metric rather than an error. [`compare`] runs it; front ends only word its report.

use crate::{EvaluateError, Result};
use hdrkit_core::Radiance;
use hdrkit_metrics as m;

/// A metric [`compare`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Metric {
    /// Peak signal-to-noise ratio (dB).
    Psnr,
    /// Structural similarity (Wang et al. 2004).
    Ssim,
    /// Multi-scale SSIM (Wang et al. 2003).
    MsSsim,
    /// PSNR on PU21-encoded luminance (peak 256).
    PuPsnr,
    /// SSIM on PU21-encoded luminance.
    PuSsim,
    /// MS-SSIM on PU21-encoded luminance.
    PuMsSsim,
    /// log2 errors (RMSE, median and mean |log2 test/ref|).
    Log,
    /// Relative errors |test − ref| / ref.
    Rel,
    /// Dynamic range of both images (stops, dB = 20·log10, orders of magnitude).
    Dr,
    /// ColorVideoVDP (JOD); needs the `cvvdp` feature.
    Cvvdp,
    /// Everything above.
    All,
}

hdrkit_core::named_enum!(Metric, "metric", {
    Psnr => "psnr",
    Ssim => "ssim",
    MsSsim => "ms-ssim",
    PuPsnr => "pu-psnr",
    PuSsim => "pu-ssim",
    PuMsSsim => "pu-ms-ssim",
    Log => "log",
    Rel => "rel",
    Dr => "dr",
    Cvvdp => "cvvdp",
    All => "all",
});

impl Metric {
    /// What two pictures are compared with when no metric is asked for: PSNR, SSIM, MS-SSIM on
    /// their codes.
    pub const PICTURE_DEFAULTS: &'static [Metric] = &[Metric::Psnr, Metric::Ssim, Metric::MsSsim];
    /// What anything else (radiance on either side) is compared with when no metric is asked
    /// for: the PU21 metrics, log2 and relative errors, dynamic range.
    pub const RADIANCE_DEFAULTS: &'static [Metric] = &[
        Metric::PuPsnr,
        Metric::PuSsim,
        Metric::PuMsSsim,
        Metric::Log,
        Metric::Rel,
        Metric::Dr,
    ];
    /// The metrics that see absolute luminance (scaled to `peak_luminance`, or on the seed's
    /// display).
    const ABSOLUTE: &'static [Metric] = &[
        Metric::PuPsnr,
        Metric::PuSsim,
        Metric::PuMsSsim,
        Metric::Cvvdp,
    ];
}

/// What the values of a [`CompareImage`] are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    /// Display-encoded (sRGB) codes scaled to 0..1, read from a picture of `bits` bits.
    Picture {
        /// Bit depth of the picture file (8 or 16).
        bits: u8,
    },
    /// Radiance: linear, relative (or absolute cd/m² with [`CompareOptions::absolute`]).
    Radiance,
}

impl std::fmt::Display for ImageKind {
    /// `picture, 8-bit` or `radiance`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ImageKind::Picture { bits } => write!(f, "picture, {bits}-bit"),
            ImageKind::Radiance => f.write_str("radiance"),
        }
    }
}

/// One side of a comparison: the values and what they are.
#[derive(Clone, Copy, Debug)]
pub struct CompareImage<'a> {
    /// The values (radiance, or picture codes in 0..1).
    pub image: &'a Radiance,
    /// Picture or radiance.
    pub kind: ImageKind,
}

impl<'a> CompareImage<'a> {
    /// A picture's codes scaled to 0..1, from a file of `bits` bits.
    pub fn picture(image: &'a Radiance, bits: u8) -> Self {
        CompareImage {
            image,
            kind: ImageKind::Picture { bits },
        }
    }

    /// A radiance map.
    pub fn radiance(image: &'a Radiance) -> Self {
        CompareImage {
            image,
            kind: ImageKind::Radiance,
        }
    }

    /// Whether the values are picture codes.
    pub fn is_picture(&self) -> bool {
        matches!(self.kind, ImageKind::Picture { .. })
    }

    /// Linear light: radiance as it is, a picture as the GOG display model shows it (cd/m²).
    fn linear(&self, display_peak: f64) -> Radiance {
        if self.is_picture() {
            m::GogDisplay {
                peak: display_peak,
                ..Default::default()
            }
            .apply(self.image)
        } else {
            self.image.clone()
        }
    }
}

/// How [`compare`] compares. `Default` is the protocol's: metrics by the kind of the inputs,
/// 4000 cd/m² for the reference's maximum, a 100 cd/m² display for pictures, dynamic range
/// between the 1st and 99th percentiles, no exposure fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CompareOptions {
    /// Metrics to compute; empty: [`Metric::PICTURE_DEFAULTS`] for two pictures,
    /// [`Metric::RADIANCE_DEFAULTS`] otherwise. A metric named here fails the comparison when
    /// it cannot be computed; one chosen by default or by [`Metric::All`] is reported skipped.
    pub metrics: Vec<Metric>,
    /// PSNR peak; `None`: 1 for two pictures, the reference's maximum (in linear light)
    /// otherwise.
    pub peak: Option<f64>,
    /// Luminance (cd/m²) the reference's maximum luminance is mapped to for PU21 and
    /// ColorVideoVDP (the test's when the reference is a picture; the other side is scaled by the
    /// same factor).
    /// `None`: [`CompareOptions::DEFAULT_PEAK_LUMINANCE`].
    pub peak_luminance: Option<f64>,
    /// Radiance values already are absolute luminance in cd/m² (no scaling).
    pub absolute: bool,
    /// Show two radiance maps on the stereo seed's HDR display model instead (§4.2.1: luminance
    /// mapped linearly to 0.03..2500 cd/m² by the reference's maximum, chromaticity kept); for
    /// ColorVideoVDP, the seed's 22" 1680x1050 display at 0.6 m. Excludes `absolute`.
    pub seed_display: bool,
    /// Peak luminance (cd/m²) of the GOG display model pictures are shown on (contrast 1000,
    /// γ 2.2). `None`: [`CompareOptions::DEFAULT_DISPLAY_PEAK`].
    pub display_peak: Option<f64>,
    /// ColorVideoVDP display model name (cvvdp's display_models.json), e.g. `standard_4k`,
    /// `standard_hdr_linear`; `seed` is the stereo seed's 0.03-2500 cd/m² 22" display. `None`:
    /// the seed's with `seed_display`, else `standard_4k` for two pictures and
    /// `standard_hdr_linear` otherwise.
    pub vdp_display: Option<String>,
    /// Dynamic-range percentiles (low, high) of positive luminance. `None`:
    /// [`CompareOptions::DEFAULT_RANGE_PERCENTILES`].
    pub range_percentiles: Option<(f64, f64)>,
    /// Scale the test by the median luminance ratio to the reference first (radiance maps from
    /// different pipelines differ by an exposure factor).
    pub fit_scale: bool,
}

impl CompareOptions {
    /// Luminance (cd/m²) of the reference's maximum for the absolute metrics: a bright HDR
    /// display's peak, inside PU21's 0.005–10000 cd/m² domain.
    pub const DEFAULT_PEAK_LUMINANCE: f64 = 4000.0;
    /// Peak of the display pictures are shown on: an ordinary SDR monitor.
    pub const DEFAULT_DISPLAY_PEAK: f64 = 100.0;
    /// Dynamic-range percentiles: robust to a few stray pixels at either end.
    pub const DEFAULT_RANGE_PERCENTILES: (f64, f64) = (1.0, 99.0);

    fn peak_luminance(&self) -> f64 {
        self.peak_luminance.unwrap_or(Self::DEFAULT_PEAK_LUMINANCE)
    }

    fn display_peak(&self) -> f64 {
        self.display_peak.unwrap_or(Self::DEFAULT_DISPLAY_PEAK)
    }

    fn range_percentiles(&self) -> (f64, f64) {
        self.range_percentiles
            .unwrap_or(Self::DEFAULT_RANGE_PERCENTILES)
    }

    /// Refuses an option given for inputs and metrics that would not use it.
    fn check_applies(
        &self,
        reference: &CompareImage<'_>,
        test: &CompareImage<'_>,
        want: &dyn Fn(Metric) -> bool,
    ) -> Result<()> {
        let pictures = reference.is_picture() && test.is_picture();
        let any_picture = reference.is_picture() || test.is_picture();
        let absolute = Metric::ABSOLUTE.iter().any(|&m| want(m));
        let seed = self.seed_display && !any_picture;
        let linear = [
            Metric::PuPsnr,
            Metric::PuSsim,
            Metric::PuMsSsim,
            Metric::Log,
            Metric::Rel,
            Metric::Dr,
        ]
        .iter()
        .any(|&m| want(m));
        let checks: [(&'static str, bool, bool, &'static str); 7] = [
            (
                "peak",
                self.peak.is_some(),
                want(Metric::Psnr),
                "the psnr metric",
            ),
            (
                "vdp_display",
                self.vdp_display.is_some(),
                want(Metric::Cvvdp),
                "the cvvdp metric",
            ),
            (
                "range_percentiles",
                self.range_percentiles.is_some(),
                want(Metric::Dr),
                "the dr metric",
            ),
            (
                "peak_luminance",
                self.peak_luminance.is_some(),
                absolute && !pictures && !self.absolute && !seed,
                "the PU21 and cvvdp metrics of radiance that is neither absolute nor on the \
                 seed's display",
            ),
            (
                "absolute",
                self.absolute,
                absolute && !pictures,
                "the PU21 and cvvdp metrics of radiance",
            ),
            (
                "seed_display",
                self.seed_display,
                (absolute && !any_picture) || want(Metric::Cvvdp),
                "the PU21 metrics of two radiance maps and the cvvdp metric",
            ),
            (
                "display_peak",
                self.display_peak.is_some(),
                any_picture && (!pictures || linear),
                "pictures seen in linear light: beside radiance, or by the PU21, log, rel and \
                 dr metrics",
            ),
        ];
        for (option, given, used, applies_to) in checks {
            if given && !used {
                return Err(EvaluateError::NotApplicable { option, applies_to });
            }
        }
        Ok(())
    }

    /// Checks what can be checked without the images: `peak_luminance` and `display_peak`
    /// positive ([`EvaluateError::NotPositive`] names both), `seed_display` not with `absolute`
    /// ([`EvaluateError::Conflict`]). The metrics check their own parameters (`peak`,
    /// `range_percentiles`) when they run.
    pub fn validate(&self) -> Result<()> {
        if !(self.peak_luminance() > 0.0 && self.display_peak() > 0.0) {
            return Err(EvaluateError::NotPositive {
                options: &["peak_luminance", "display_peak"],
            });
        }
        if self.seed_display && self.absolute {
            return Err(EvaluateError::Conflict {
                option: "seed_display",
                other: "absolute",
                why: "the seed's display scales radiance by the reference's maximum",
            });
        }
        Ok(())
    }

    /// The metrics to compute for these inputs: the asked ones, or the defaults of their kind.
    fn wanted(&self, pictures: bool) -> Vec<Metric> {
        if !self.metrics.is_empty() {
            self.metrics.clone()
        } else if pictures {
            Metric::PICTURE_DEFAULTS.to_vec()
        } else {
            Metric::RADIANCE_DEFAULTS.to_vec()
        }
    }
}

/// What [`compare`] found. `None`: the metric was not asked for (nor chosen by default).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CompareReport {
    /// Width of both images.
    pub width: usize,
    /// Height of both images.
    pub height: usize,
    /// Channels of both images.
    pub channels: usize,
    /// The factor radiance was multiplied by for the absolute-luminance metrics (`None`: no
    /// such metric, `absolute`, `seed_display`, or two pictures).
    pub absolute_scale: Option<f64>,
    /// The exposure factor the test was multiplied by (`fit_scale`).
    pub fitted_scale: Option<f64>,
    /// The metrics.
    pub metrics: CompareMetrics,
}

/// The metrics of a [`CompareReport`], in the order the protocol computes them.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CompareMetrics {
    /// PSNR: on the codes of two pictures, else in linear light.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub psnr: Option<PsnrReport>,
    /// SSIM, on the same values as PSNR.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub ssim: Option<SsimReport>,
    /// MS-SSIM, on the same values as PSNR.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub ms_ssim: Option<Outcome<SsimReport>>,
    /// PU21-PSNR on absolute luminance.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub pu21_psnr: Option<Pu21PsnrReport>,
    /// PU21-SSIM on absolute luminance.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub pu21_ssim: Option<ValueReport>,
    /// PU21-MS-SSIM on absolute luminance.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub pu21_ms_ssim: Option<Outcome<ValueReport>>,
    /// ColorVideoVDP.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub cvvdp: Option<VdpReport>,
    /// log2 errors in linear light.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub log2_error: Option<LogErrorReport>,
    /// Relative errors in linear light.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub relative_error: Option<RelErrorReport>,
    /// Dynamic range of both, in linear light.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub dynamic_range: Option<DynamicRangeReport>,
}

/// A metric computed, or skipped because the inputs do not allow it (one chosen by default or
/// by [`Metric::All`] only; a metric asked for by name fails the comparison instead). As JSON:
/// the metric's own fields, or `{"skipped": reason}`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize), serde(untagged))]
pub enum Outcome<T> {
    /// The metric's value.
    Computed(T),
    /// Why it was not computed (e.g. an image too small for five scales).
    Skipped {
        /// The metric's error.
        #[cfg_attr(feature = "serde", serde(rename = "skipped"))]
        reason: String,
    },
}

/// PSNR.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PsnrReport {
    /// PSNR in dB; +∞ for identical images (`null` as JSON).
    pub value: f64,
    /// The peak it was computed with.
    pub peak: f64,
    /// The images are identical (`value` is +∞).
    pub identical: bool,
}

/// SSIM or MS-SSIM.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct SsimReport {
    /// The mean over channels.
    pub value: f64,
    /// Per channel.
    pub per_channel: Vec<f64>,
}

/// PU21-PSNR.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Pu21PsnrReport {
    /// PSNR in dB on PU21 values; +∞ for identical luminance (`null` as JSON).
    pub value: f64,
    /// The PU21 peak it uses (256).
    pub peak: u32,
}

/// A metric that is one number.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ValueReport {
    /// The value.
    pub value: f64,
}

/// ColorVideoVDP.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct VdpReport {
    /// Just-objectionable differences: 10 is no visible difference.
    pub jod: f64,
}

/// log2 errors, as they are and after one scale per channel.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct LogErrorReport {
    /// RMSE of log2(test/ref).
    pub rmse: f64,
    /// Median |log2(test/ref)|.
    pub median_abs: f64,
    /// Mean |log2(test/ref)|.
    pub mean_abs: f64,
    /// Median |log2| after the best scale per channel.
    pub median_abs_best_scale: f64,
    /// RMSE after the best scale per channel.
    pub rmse_best_scale: f64,
    /// The best log2 offset per channel.
    pub channel_offsets: Vec<f64>,
    /// Values that entered (positive and finite in both).
    pub valid: usize,
    /// All values.
    pub total: usize,
}

/// Relative errors |test − ref| / ref.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RelErrorReport {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// Percentiles of the error.
    pub percentiles: Vec<Percentile>,
    /// Values that entered.
    pub valid: usize,
    /// All values.
    pub total: usize,
}

/// One percentile of a distribution.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Percentile {
    /// The percentile (0..=100).
    pub p: f64,
    /// Its value.
    pub value: f64,
}

/// Dynamic range of both images.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct DynamicRangeReport {
    /// The reference's.
    pub reference: RangeReport,
    /// The test's.
    pub test: RangeReport,
    /// The percentiles (low, high) of positive luminance it is measured between.
    pub percentiles: [f64; 2],
    /// How `decibels` is defined: `20·log10(high/low)`.
    pub db_definition: &'static str,
}

/// Dynamic range of one image.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RangeReport {
    /// log2(high/low).
    pub stops: f64,
    /// 20·log10(high/low).
    #[cfg_attr(feature = "serde", serde(rename = "db"))]
    pub decibels: f64,
    /// log10(high/low).
    pub orders: f64,
    /// The low percentile's luminance.
    pub low: f64,
    /// The high percentile's luminance.
    pub high: f64,
    /// Pixels of positive luminance.
    pub pixels: usize,
}

/// Median of ref/test luminance over pixels positive and finite in both.
fn median_ratio(reference: &Radiance, test: &Radiance) -> Option<f64> {
    let ratios: Vec<f32> = reference
        .luminance()
        .iter()
        .zip(test.luminance().iter())
        .filter(|(r, t)| r.is_finite() && t.is_finite() && **r > 0.0 && **t > 0.0)
        .map(|(r, t)| (r / t).ln())
        .collect();
    hdrkit_core::stats::median(&ratios).map(f64::exp)
}

/// The largest value (0 for an image without a positive one).
fn max_value(img: &Radiance) -> f64 {
    img.data().iter().copied().fold(0f32, f32::max) as f64
}

/// A metric's value, or its failure as a skip when it was not asked for by name.
fn outcome<T>(result: m::Result<T>, named: bool) -> Result<Outcome<T>> {
    match result {
        Ok(v) => Ok(Outcome::Computed(v)),
        Err(e) if !named => Ok(Outcome::Skipped {
            reason: e.to_string(),
        }),
        Err(e) => Err(e.into()),
    }
}

/// Compares `test` with `reference`, both of the same size and channel count
/// ([`EvaluateError::CompareSizes`]), by the protocol of `options` ([`CompareOptions`] says what
/// each option does):
///
/// - two pictures: PSNR (peak 1 on codes in 0..1, the same figure as peak 255 on 8-bit codes),
///   SSIM (Wang 2004: 11x11 Gaussian σ 1.5) and MS-SSIM (5 scales) on their codes;
/// - anything else: the PU21 metrics on absolute luminance (the reference's maximum luminance,
///   or the test's when the reference is a picture, put at `peak_luminance`; the other side scaled by
///   the same factor), log2 and relative errors and dynamic range in linear light; a picture
///   enters as the GOG display model shows it (`display_peak`), so a tone-mapped picture can be
///   compared with a radiance map.
///
/// `fit_scale` first takes out one exposure factor between the two (the median luminance
/// ratio; [`EvaluateError::OptionFailed`] when no pixel is positive in both). ColorVideoVDP
/// runs only when asked for ([`EvaluateError::MissingFeature`] without the `cvvdp` feature).
pub fn compare(
    reference: &CompareImage<'_>,
    test: &CompareImage<'_>,
    options: &CompareOptions,
) -> Result<CompareReport> {
    let (ri, ti) = (reference.image, test.image);
    let dims = |i: &Radiance| [i.width(), i.height(), i.channels()];
    if dims(ri) != dims(ti) {
        return Err(EvaluateError::CompareSizes {
            reference: dims(ri),
            test: dims(ti),
        });
    }
    options.validate()?;
    let pictures = reference.is_picture() && test.is_picture();
    let wanted = options.wanted(pictures);
    let all = wanted.contains(&Metric::All);
    let want = |x: Metric| all || wanted.contains(&x);
    let named = |x: Metric| options.metrics.contains(&x);
    let mut metrics = CompareMetrics::default();

    // Linear light; --fit-scale takes out one exposure factor between the two.
    options.check_applies(reference, test, &want)?;
    let lr = reference.linear(options.display_peak());
    let mut lt = test.linear(options.display_peak());
    let mut fitted = None;
    if options.fit_scale {
        let k = median_ratio(&lr, &lt).ok_or(EvaluateError::OptionFailed {
            option: "fit_scale",
            why: "no pixel is positive in both images",
        })?;
        lt = m::display::scaled(&lt, k);
        fitted = Some(k);
    }
    // PSNR and SSIM see two pictures' codes as they are, anything else in linear light.
    let (vr, vt) = if pictures { (ri, ti) } else { (&lr, &lt) };
    let range = if pictures { 1.0 } else { max_value(vr) };
    if want(Metric::Psnr) {
        let peak = options.peak.unwrap_or(range);
        let value = m::psnr(vr, vt, peak)?;
        metrics.psnr = Some(PsnrReport {
            value,
            peak,
            identical: value.is_infinite(),
        });
    }
    let ssim = |s: &[f64], v| SsimReport {
        value: v,
        per_channel: s.to_vec(),
    };
    if want(Metric::Ssim) {
        let s = m::ssim(vr, vt, &m::SsimParams::with_range(range))?;
        metrics.ssim = Some(ssim(&s.per_channel, s.mean));
    }
    if want(Metric::MsSsim) {
        let r = m::ms_ssim(vr, vt, &m::MsSsimParams::with_range(range))
            .map(|s| ssim(&s.per_channel, s.value));
        metrics.ms_ssim = Some(outcome(r, named(Metric::MsSsim))?);
    }

    // Absolute luminance: radiance scaled so the anchor's maximum is peak_luminance.
    let mut absolute_scale = None;
    if Metric::ABSOLUTE.iter().any(|&x| want(x)) {
        let (mut ra, mut ta) = (lr.clone(), lt.clone());
        if options.seed_display && !reference.is_picture() && !test.is_picture() {
            (ra, ta) = m::LinearHdrDisplay::default().apply_pair_srgb(&lr, &lt)?;
        } else if !options.absolute && !pictures {
            let anchor = if reference.is_picture() { &lt } else { &lr };
            let k =
                m::display::absolute_scale(anchor, m::ScaleAnchor::Max, options.peak_luminance())?;
            if !reference.is_picture() {
                ra = m::display::scaled(&ra, k);
            }
            if !test.is_picture() {
                ta = m::display::scaled(&ta, k);
            }
            absolute_scale = Some(k);
        }
        let variant = m::Pu21Variant::default();
        if want(Metric::PuPsnr) {
            metrics.pu21_psnr = Some(Pu21PsnrReport {
                value: m::pu21_psnr(&ra, &ta, variant, true)?,
                peak: 256,
            });
        }
        if want(Metric::PuSsim) {
            metrics.pu21_ssim = Some(ValueReport {
                value: m::pu21_ssim(&ra, &ta, variant)?,
            });
        }
        if want(Metric::PuMsSsim) {
            let r = m::pu21_msssim(&ra, &ta, variant).map(|value| ValueReport { value });
            metrics.pu21_ms_ssim = Some(outcome(r, named(Metric::PuMsSsim))?);
        }
        if want(Metric::Cvvdp) {
            metrics.cvvdp = Some(VdpReport {
                jod: vdp(options, pictures, reference, test, &ra, &ta)?,
            });
        }
    }
    if want(Metric::Log) {
        let e = m::log_error(&lr, &lt, &m::LogErrorParams::default())?;
        let b = m::log_error(&lr, &lt, &m::LogErrorParams { best_scale: true })?;
        metrics.log2_error = Some(LogErrorReport {
            rmse: e.rmse,
            median_abs: e.median_abs,
            mean_abs: e.mean_abs,
            median_abs_best_scale: b.median_abs,
            rmse_best_scale: b.rmse,
            channel_offsets: b.offsets,
            valid: e.valid,
            total: e.total,
        });
    }
    if want(Metric::Rel) {
        let e = m::relative_error(&lr, &lt, &m::RelErrorParams::default())?;
        metrics.relative_error = Some(RelErrorReport {
            mean: e.mean,
            median: e.median,
            percentiles: e
                .percentiles
                .iter()
                .map(|&(p, value)| Percentile { p, value })
                .collect(),
            valid: e.valid,
            total: e.total,
        });
    }
    if want(Metric::Dr) {
        let p = m::RangeParams {
            low_pct: options.range_percentiles().0,
            high_pct: options.range_percentiles().1,
            ..Default::default()
        };
        let range = |img: &Radiance| -> Result<RangeReport> {
            let d = m::dynamic_range(img, &p)?;
            Ok(RangeReport {
                stops: d.stops,
                decibels: d.decibels,
                orders: d.orders,
                low: d.low,
                high: d.high,
                pixels: d.pixels,
            })
        };
        metrics.dynamic_range = Some(DynamicRangeReport {
            reference: range(&lr)?,
            test: range(&lt)?,
            percentiles: [p.low_pct, p.high_pct],
            db_definition: "20·log10(high/low)",
        });
    }
    Ok(CompareReport {
        width: ri.width(),
        height: ri.height(),
        channels: ri.channels(),
        absolute_scale,
        fitted_scale: fitted,
        metrics,
    })
}

/// ColorVideoVDP: two pictures judged as shown (sRGB codes on a 4K SDR display), anything else
/// as absolute luminance (on an HDR display).
#[cfg(feature = "cvvdp")]
fn vdp(
    options: &CompareOptions,
    pictures: bool,
    reference: &CompareImage<'_>,
    test: &CompareImage<'_>,
    ra: &Radiance,
    ta: &Radiance,
) -> Result<f64> {
    let display = match options.vdp_display.as_deref() {
        Some("seed") => m::VdpDisplay::seed_hdr(),
        None if options.seed_display => m::VdpDisplay::seed_hdr(),
        Some(name) => m::VdpDisplay::Named(name.to_string()),
        None if pictures => m::VdpDisplay::Named("standard_4k".into()),
        None => m::VdpDisplay::Named("standard_hdr_linear".into()),
    };
    let (color, rv, tv) = if pictures {
        (m::VdpColor::Srgb, reference.image, test.image)
    } else {
        (m::VdpColor::Linear, ra, ta)
    };
    Ok(m::cvvdp(rv, tv, &m::VdpOptions { display, color })?)
}

#[cfg(not(feature = "cvvdp"))]
fn vdp(
    _: &CompareOptions,
    _: bool,
    _: &CompareImage<'_>,
    _: &CompareImage<'_>,
    _: &Radiance,
    _: &Radiance,
) -> Result<f64> {
    Err(EvaluateError::MissingFeature { feature: "cvvdp" })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A w×h RGB radiance map spanning a few decades, with structure for the SSIM windows.
    fn scene(w: usize, h: usize) -> Radiance {
        let mut v = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let base = 10f32.powf(3.0 * x as f32 / w as f32) * (1.0 + (y % 5) as f32 / 5.0);
                v.extend([base, 0.8 * base, 0.5 * base + 0.01]);
            }
        }
        Radiance::from_vec(w, h, 3, v).unwrap()
    }

    /// The largest Rec. 709 luminance.
    fn max_luminance(img: &Radiance) -> f64 {
        img.luminance().iter().copied().fold(0f32, f32::max) as f64
    }

    /// Picture codes in 0..1 from the scene (a crude tone map).
    fn picture(img: &Radiance) -> Radiance {
        img.map(|v| (v / (1.0 + v)).powf(1.0 / 2.2))
    }

    #[test]
    fn an_option_nothing_uses_is_refused() {
        let (r, p) = (scene(32, 24), picture(&scene(32, 24)));
        let run = |a: CompareImage<'_>, b: CompareImage<'_>, o: CompareOptions| {
            compare(&a, &b, &o).map(|_| ()).map_err(|e| e.to_string())
        };
        let rad = || CompareImage::radiance(&r);
        let pic = || CompareImage::picture(&p, 8);
        // Radiance defaults have no PSNR; pictures' have no dynamic range.
        let peak = CompareOptions {
            peak: Some(1.0),
            ..Default::default()
        };
        assert_eq!(
            run(rad(), rad(), peak.clone()),
            Err("peak applies only to the psnr metric".into())
        );
        let dr = CompareOptions {
            range_percentiles: Some((5.0, 95.0)),
            ..Default::default()
        };
        assert!(run(pic(), pic(), dr.clone())
            .unwrap_err()
            .contains("dr metric"));
        assert!(run(rad(), rad(), dr).is_ok());
        // Two radiance maps have no picture to show; absolute luminance has no scale to set.
        let display = CompareOptions {
            display_peak: Some(200.0),
            ..Default::default()
        };
        assert!(run(rad(), rad(), display.clone()).is_err());
        assert!(run(pic(), rad(), display).is_ok());
        let absolute = CompareOptions {
            absolute: true,
            peak_luminance: Some(1000.0),
            ..Default::default()
        };
        assert!(run(rad(), rad(), absolute)
            .unwrap_err()
            .starts_with("peak_luminance applies only to"));
        let psnr = CompareOptions {
            metrics: vec![Metric::Psnr],
            ..peak
        };
        assert!(run(rad(), rad(), psnr).is_ok());
        // Absolute luminance and the seed's display mean nothing to two pictures' PSNR/SSIM, nor
        // to the log2 error of radiance.
        for (o, name) in [
            (
                CompareOptions {
                    absolute: true,
                    ..Default::default()
                },
                "absolute",
            ),
            (
                CompareOptions {
                    seed_display: true,
                    ..Default::default()
                },
                "seed_display",
            ),
        ] {
            let e = run(pic(), pic(), o.clone()).unwrap_err();
            assert!(e.starts_with(&format!("{name} applies only to")), "{e}");
            let log = CompareOptions {
                metrics: vec![Metric::Log],
                ..o.clone()
            };
            assert!(run(rad(), rad(), log).is_err());
            assert!(run(rad(), rad(), o).is_ok());
        }
    }

    #[test]
    fn names_are_the_command_lines() {
        assert_eq!(
            Metric::NAMES,
            [
                "psnr",
                "ssim",
                "ms-ssim",
                "pu-psnr",
                "pu-ssim",
                "pu-ms-ssim",
                "log",
                "rel",
                "dr",
                "cvvdp",
                "all"
            ]
        );
        assert_eq!("PU-MS-SSIM".parse::<Metric>(), Ok(Metric::PuMsSsim));
        assert!("vdp"
            .parse::<Metric>()
            .unwrap_err()
            .contains("unknown metric"));
    }

    #[test]
    fn identical_radiance_gets_the_radiance_metrics() {
        let a = scene(24, 20);
        let r = compare(
            &CompareImage::radiance(&a),
            &CompareImage::radiance(&a),
            &CompareOptions::default(),
        )
        .unwrap();
        let m = &r.metrics;
        assert!(m.psnr.is_none() && m.ssim.is_none() && m.ms_ssim.is_none());
        assert!(m.pu21_psnr.as_ref().unwrap().value.is_infinite());
        assert!((m.pu21_ssim.as_ref().unwrap().value - 1.0).abs() < 1e-9);
        // Five scales do not fit 24x20: a default metric is skipped, not an error.
        assert!(matches!(m.pu21_ms_ssim, Some(Outcome::Skipped { .. })));
        assert_eq!(m.log2_error.as_ref().unwrap().rmse, 0.0);
        assert_eq!(m.relative_error.as_ref().unwrap().mean, 0.0);
        let dr = m.dynamic_range.as_ref().unwrap();
        assert_eq!(dr.reference, dr.test);
        assert!(m.cvvdp.is_none());
        // The reference's maximum is put at 4000 cd/m².
        let max = max_luminance(&a);
        assert!((r.absolute_scale.unwrap() * max - 4000.0).abs() < 1e-6);
        assert_eq!(r.fitted_scale, None);
        assert_eq!((r.width, r.height, r.channels), (24, 20, 3));
    }

    #[test]
    fn identical_pictures_get_the_picture_metrics() {
        let p = picture(&scene(24, 20));
        let (a, b) = (CompareImage::picture(&p, 8), CompareImage::picture(&p, 16));
        let r = compare(&a, &b, &CompareOptions::default()).unwrap();
        let psnr = r.metrics.psnr.as_ref().unwrap();
        assert!(psnr.identical && psnr.value.is_infinite());
        assert_eq!(psnr.peak, 1.0);
        assert!((r.metrics.ssim.as_ref().unwrap().value - 1.0).abs() < 1e-9);
        assert!(matches!(r.metrics.ms_ssim, Some(Outcome::Skipped { .. })));
        assert!(r.metrics.pu21_psnr.is_none() && r.metrics.log2_error.is_none());
        assert_eq!(r.absolute_scale, None);
        // A picture's kind says its depth.
        assert_eq!(b.kind.to_string(), "picture, 16-bit");
        assert_eq!(CompareImage::radiance(&p).kind.to_string(), "radiance");
    }

    #[test]
    fn a_named_metric_that_cannot_run_fails() {
        let p = picture(&scene(24, 20));
        let o = CompareOptions {
            metrics: vec![Metric::MsSsim],
            ..Default::default()
        };
        let e = compare(
            &CompareImage::picture(&p, 8),
            &CompareImage::picture(&p, 8),
            &o,
        );
        assert!(
            matches!(
                e,
                Err(EvaluateError::Metrics(m::MetricsError::TooSmall { .. }))
            ),
            "{e:?}"
        );
        // `all` is not naming it.
        let o = CompareOptions {
            metrics: vec![Metric::All],
            ..Default::default()
        };
        let a = scene(24, 20);
        let r = compare(&CompareImage::radiance(&a), &CompareImage::radiance(&a), &o);
        if cfg!(feature = "cvvdp") {
            let r = r.unwrap();
            assert!(matches!(r.metrics.ms_ssim, Some(Outcome::Skipped { .. })));
            assert!(r.metrics.cvvdp.is_some() && r.metrics.psnr.is_some());
        } else {
            assert!(matches!(
                r,
                Err(EvaluateError::MissingFeature { feature: "cvvdp" })
            ));
        }
    }

    #[test]
    fn fit_scale_recovers_an_exposure_factor() {
        let a = scene(24, 20);
        let b = m::display::scaled(&a, 0.25);
        let o = CompareOptions {
            fit_scale: true,
            metrics: vec![Metric::Log, Metric::PuPsnr],
            ..Default::default()
        };
        let r = compare(&CompareImage::radiance(&a), &CompareImage::radiance(&b), &o).unwrap();
        assert!((r.fitted_scale.unwrap() - 4.0).abs() < 1e-5, "{r:?}");
        assert!(r.metrics.log2_error.as_ref().unwrap().median_abs < 1e-5);
        assert!(r.metrics.pu21_psnr.as_ref().unwrap().value > 80.0);
        // Without the fit the factor is two stops of log2 error.
        let o = CompareOptions {
            fit_scale: false,
            ..o
        };
        let r = compare(&CompareImage::radiance(&a), &CompareImage::radiance(&b), &o).unwrap();
        assert!((r.metrics.log2_error.as_ref().unwrap().median_abs - 2.0).abs() < 1e-5);
        // Nothing positive in both: the fit cannot run.
        let zero = a.map(|_| 0.0);
        let o = CompareOptions {
            fit_scale: true,
            ..Default::default()
        };
        let e = compare(
            &CompareImage::radiance(&a),
            &CompareImage::radiance(&zero),
            &o,
        );
        assert!(matches!(
            e,
            Err(EvaluateError::OptionFailed {
                option: "fit_scale",
                ..
            })
        ));
    }

    #[test]
    fn a_picture_reference_anchors_the_scale_on_the_test() {
        let a = scene(24, 20);
        let p = picture(&a);
        let o = CompareOptions {
            metrics: vec![Metric::PuPsnr],
            ..Default::default()
        };
        let r = compare(
            &CompareImage::picture(&p, 8),
            &CompareImage::radiance(&a),
            &o,
        )
        .unwrap();
        assert!((r.absolute_scale.unwrap() * max_luminance(&a) - 4000.0).abs() < 1e-6);
        // Absolute values, and the seed's display, are not scaled.
        for o in [
            CompareOptions {
                absolute: true,
                ..o.clone()
            },
            CompareOptions {
                seed_display: true,
                ..o.clone()
            },
        ] {
            let r = compare(&CompareImage::radiance(&a), &CompareImage::radiance(&a), &o).unwrap();
            assert_eq!(r.absolute_scale, None);
        }
    }

    #[test]
    fn options_and_sizes_are_checked() {
        let a = scene(24, 20);
        let b = scene(20, 24);
        let e = compare(
            &CompareImage::radiance(&a),
            &CompareImage::radiance(&b),
            &CompareOptions::default(),
        );
        assert!(matches!(
            e,
            Err(EvaluateError::CompareSizes {
                reference: [24, 20, 3],
                test: [20, 24, 3]
            })
        ));
        for o in [
            CompareOptions {
                display_peak: Some(0.0),
                ..Default::default()
            },
            CompareOptions {
                peak_luminance: Some(f64::NAN),
                ..Default::default()
            },
        ] {
            let e = o.validate().unwrap_err();
            assert_eq!(
                e.to_string(),
                "peak_luminance and display_peak must be positive"
            );
        }
        let o = CompareOptions {
            seed_display: true,
            absolute: true,
            ..Default::default()
        };
        let e = o.validate().unwrap_err().to_string();
        assert!(e.contains("seed_display") && e.contains("absolute"), "{e}");
        assert!(CompareOptions::default().validate().is_ok());
    }

    #[cfg(feature = "serde")]
    #[test]
    fn the_report_serializes_as_the_cli_prints_it() {
        let p = picture(&scene(24, 20));
        let r = compare(
            &CompareImage::picture(&p, 8),
            &CompareImage::picture(&p, 8),
            &CompareOptions::default(),
        )
        .unwrap();
        let j = serde_json::to_value(&r).unwrap();
        // +∞ is null; absent metrics are left out, skipped ones say why.
        assert_eq!(j["metrics"]["psnr"]["value"], serde_json::Value::Null);
        assert_eq!(j["metrics"]["psnr"]["identical"], true);
        assert!(j["metrics"].get("pu21_psnr").is_none());
        assert!(j["metrics"]["ms_ssim"]["skipped"].is_string());
        assert_eq!(j["absolute_scale"], serde_json::Value::Null);
        let a = scene(24, 20);
        let r = compare(
            &CompareImage::radiance(&a),
            &CompareImage::radiance(&a),
            &CompareOptions::default(),
        )
        .unwrap();
        let j = serde_json::to_value(&r).unwrap();
        assert_eq!(j["metrics"]["pu21_psnr"]["peak"].to_string(), "256");
        assert!(j["metrics"]["dynamic_range"]["reference"]["db"].is_number());
        assert!(j["metrics"]["relative_error"]["percentiles"][0]["p"].is_number());
    }
}
