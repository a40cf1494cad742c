//! HDR reconstruction from the four polarizer planes of one shot (seed §II.D, Algorithm 1).
//!
//! Per calculation unit and channel, with `gᵢ = f⁻¹(Lᵢ)` (any [`Response`]):
//!
//! 1. Stokes from the polarized irradiances `Iᵢ = gᵢ/t₀` (Eq. 3): `S₀ = ½ΣIᵢ`, `S₁ = I₁ − I₃`,
//!    `S₂ = I₂ − I₄`; `d = √(S₁² + S₂²)/S₀` clamped to `[0, 1]`, `θ = ½·atan2(S₂, S₁)` wrapped to
//!    `[0, π)` (Eq. 4; array coordinates, y down, as polanalyser). `S₀ ≤ 1e-12` gives `d = θ = 0`.
//! 2. Equivalent exposures `t₁..t₄` from d, θ (Eq. 7).
//! 3. [`HdrMethod::Eq13`]: `I₀ = Σ W(Lᵢ)·gᵢ/tᵢ / Σ W(Lᵢ)`, or [`HdrMethod::Eq16`]:
//!    `I₀ = Σ_{pairs} W(L̄)·(g_i + g_{i+2})/t₀ / Σ W(L̄)` over the pairs (0°, 90°) and (45°, 135°),
//!    with `L̄ = (L_i + L_{i+2})/2` on normalised codes, which is the seed's "sum normalised to
//!    [0, 1]" (`(L_i + L_{i+2})/(2·L_max)`). `W(x) = exp(−(x − ½)²/(2σ²))`, σ = 0.2, on codes
//!    normalised by `2^bits − 1`.
//!
//! **What the unit alone can and cannot tell.** With `d`, `θ` taken from the same four pixels,
//! every `gᵢ/tᵢ` of Eq. 12 equals `S₀` when the model holds (`g₁ + g₃ = g₂ + g₄`), and so does
//! each pair of Eq. 15: Eq. 13 and Eq. 16 differ only in how they weight noise and clipping. Once
//! a pixel saturates its `g` is a lower bound only. With one saturated pixel the unit still has
//! three exact measurements for its three unknowns (I₀, d·cos 2θ, d·sin 2θ): the saturated value
//! is *completed* from the model, `g_k = g_{k+1} + g_{k+3} − g_{k+2}` (if that exceeds the
//! clipped value), before Stokes. With two or more saturated pixels the unit is under-determined:
//! it is flagged [`CLIPPED_HIGH`] unless the polarization is known from elsewhere
//! ([`reconstruct_with_polarization`], e.g. a shorter frame or a prior), in which case Eq. 13 uses
//! the least-exposed pixel alone and reaches the full Eq. 9 range.
//!
//! **Polarization from the neighbourhood** ([`HdrParams::fill_polarization`], on by default).
//! Polarization varies slowly compared with radiance (surfaces, sky), so an under-determined
//! unit borrows d, θ from the *determined* units around it — all four pixels well exposed, or
//! three with the fourth completed — as the normalised convolution of their normalised Stokes
//! `s₁ = S₁/S₀`, `s₂ = S₂/S₀` (binary confidence `w`): `ŝ = G_σ⊗(w·s) / G_σ⊗w`, confidence
//! `G_σ⊗w` (the Gaussian mass on determined units). Where that is below
//! [`FillParams::min_confidence`] the value is taken from coarser levels of a pull-push pyramid
//! of the same three planes (up to [`FillParams::levels`] levels; reach ≈ σ·2^levels units),
//! and where even the coarsest is below the floor the unit stays flagged. A filled unit then
//! runs Eq. 13 with the Eq. 7 exposures of `(ŝ₁, ŝ₂)` over its unsaturated pixels (the
//! least-exposed ones carry the estimate), and is valid if one of those is well exposed; its
//! DoP/AoP outputs are the filled ones and [`HdrResult::filled`] marks it. The estimate is
//! raised to the unit's lower bounds (the clipped pairs, and `g(top)/tₖ` of each saturated
//! pixel under the filled exposures). Averaging `s` vectors never invents polarization: where
//! θ varies inside the window `|ŝ|` shrinks, which under-states the exposure spread (the
//! radiance errs low, towards the bound) rather than over-stating it. Units that are dark
//! rather than clipped are filled the same way (the brightest pixel then carries Eq. 13).
//!
//! **Weights** ([`HdrParams::weighting`]). [`Weighting::Exposure`] (the default) is the seed's
//! `W(Lᵢ)` times `tᵢ/t₀` (a pixel's SNR grows with its exposure, as Robertson's and HDR
//! Toolbox's time weighting); [`Weighting::Seed`] is `W(Lᵢ)` alone, as Eq. 13 states it;
//! [`Weighting::NoiseOptimal`] uses the inverse variance `tᵢ²/σ²(gᵢ)` of a shot + read +
//! quantisation [`NoiseModel`] (and `1/(σ²_i + σ²_{i+2})` for Eq. 16's pairs, whose exposures all
//! sum to `t₀`, so there `Exposure` equals `Seed`). With either exposure-aware weight a *dark*
//! unit (no pixel well exposed, none saturated, flagged [`CLIPPED_LOW`]) whose exposures are known
//! or filled reports its weighted Eq. 13 mean, which leans on the most-exposed pixel, instead of
//! the pair sums. Eq. 9's low-end gain lives exactly there (codes ≈ 2..12). On the synthetic scene
//! (`tests/synthetic.rs`, 40 (d, θ) bands, gains over one unpolarized pixel, which is Eq. 9's
//! reference) Eq. 16 + fill gains 2.41 bits on average with `Exposure` (every band within 0.25
//! stop of Eq. 9; Eq. 9's mean 1.41), 1.78 with `Seed` (three d = 0.9 bands 0.5 stop short: the
//! Gaussian of the code gives the dim pixels' coarse codes as much say as the bright one's) and
//! 2.43 with `NoiseOptimal`, which needs the sensor's full well and read noise. On the real sweep
//! (`tests/xie2023.rs`) `Exposure` and `Seed` score within 0.1 dB of each other.
//!
//! **Clipped samples** (with [`HdrParams::reject_clipped`], the default): in Eq. 13 codes 0 and
//! `2^bits − 1` get weight 0 (as in every hdrkit merge); in Eq. 16 a pair with a saturated member
//! gets weight 0, and a pair with both members black too. Without it the formulas are applied
//! literally (the Gaussian never vanishes), and no completion is done.
//!
//! **Validity** ([`HdrResult::validity`]): a channel of a unit is valid when its estimate used a
//! *well-exposed* sample, i.e. a code (Eq. 13) or pair mean (Eq. 16) within
//! [`HdrParams::well_exposed`] (normalised, default `[0.05, 0.95]`), and, for Eq. 13 with
//! d, θ from the unit, at most one pixel is saturated. Otherwise it takes the model's bound
//! `max over pairs (g_i + g_{i+2})/t₀` — a **lower bound** of I₀ where a pixel saturated (each
//! clipped `g` is itself a lower bound), the dark estimate otherwise — and the pixel is flagged
//! [`CLIPPED_HIGH`] (some channel had a saturated pixel) or [`CLIPPED_LOW`]. As in the merge
//! crate, a colour channel clipped high is raised to the pixel's brightest channel so highlights
//! go white rather than take a false hue.
//!
//! One fused pass over the units, rows in parallel (rayon), lookup tables for `g` and `W` per code
//! level (and per pair sum for Eq. 16), no per-pixel allocation.

use crate::angles::AngleCodes;
use crate::error::{PolarError, Result};
use hdrkit_core::filter::{gaussian_blur, pyr_down, pyr_up, Border};
use hdrkit_core::{CodeData, Image, Radiance, Response};
use rayon::prelude::*;

mod fast;
pub use fast::{reconstruct_mosaic, reconstruct_mosaic_into};

/// [`HdrResult::validity`] value of a unit whose every channel had a well-exposed estimate.
pub const VALID: u8 = 0;
/// [`HdrResult::validity`] value of a unit with a channel that only saturated pixels could have
/// measured: its radiance is a lower bound.
pub const CLIPPED_HIGH: u8 = 255;
/// [`HdrResult::validity`] value of a unit with a channel too dark for any well-exposed estimate
/// (and none clipped high).
pub const CLIPPED_LOW: u8 = 128;

/// Which estimate combines the four pixels of a unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HdrMethod {
    /// Seed Eq. 13: weighted mean of `gᵢ/tᵢ` with the Eq. 7 exposures from the unit's d, θ.
    Eq13,
    /// Seed Eq. 16: weighted mean of the exposure-independent pair sums `(g_i + g_{i+2})/t₀`.
    /// The default: it never divides by a small `tᵢ` (Eq. 13's dim pixel amplifies the noise of
    /// all four through d and θ), needs no d, θ, and on the synthetic acceptance scene its median
    /// error is the lowest of the three (figures in `tests/synthetic.rs`).
    #[default]
    Eq16,
    /// Eq. 13 where all four pixels are well exposed, Eq. 16 elsewhere, and Eq. 13 again where
    /// Eq. 16 has no well-exposed pair (useful only with known polarization).
    Hybrid,
}

impl HdrMethod {
    /// Parses `eq13`, `eq16` or `hybrid` (case-insensitive; `13` and `16` also work).
    pub fn parse(s: &str) -> Option<HdrMethod> {
        match s.trim().to_ascii_lowercase().as_str() {
            "eq13" | "13" => Some(HdrMethod::Eq13),
            "eq16" | "16" => Some(HdrMethod::Eq16),
            "hybrid" => Some(HdrMethod::Hybrid),
            _ => None,
        }
    }
    /// Name as accepted by [`HdrMethod::parse`].
    pub fn name(&self) -> &'static str {
        match self {
            HdrMethod::Eq13 => "eq13",
            HdrMethod::Eq16 => "eq16",
            HdrMethod::Hybrid => "hybrid",
        }
    }
}

impl std::fmt::Display for HdrMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Per-sample weights of Eq. 13 (and of Eq. 16's pairs), see the module docs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Weighting {
    /// The seed's `W(Lᵢ)`: the Gaussian of the normalised code alone, as Eq. 13 states it.
    Seed,
    /// `W(Lᵢ)·tᵢ` (Robertson's / HDR Toolbox's "time" weighting): a pixel's signal-to-noise
    /// grows with its exposure. Eq. 16's pairs all have exposure `t₀`, so it equals `Seed` there.
    /// The default: it reaches Eq. 9's range in the shadows.
    #[default]
    Exposure,
    /// Inverse variance of `gᵢ/tᵢ`, `tᵢ²/σ²(gᵢ)`, under [`NoiseModel`] (no Gaussian); for
    /// Eq. 16 `1/(σ²(g_i) + σ²(g_{i+2}))`.
    NoiseOptimal(NoiseModel),
}

impl Weighting {
    /// Parses `seed`, `exposure` or `noise` (`noise-optimal`; the default [`NoiseModel`]).
    pub fn parse(s: &str) -> Option<Weighting> {
        match s.trim().to_ascii_lowercase().as_str() {
            "seed" | "gaussian" => Some(Weighting::Seed),
            "exposure" | "time" => Some(Weighting::Exposure),
            "noise" | "noise-optimal" | "noiseoptimal" => {
                Some(Weighting::NoiseOptimal(NoiseModel::default()))
            }
            _ => None,
        }
    }
    /// Name as accepted by [`Weighting::parse`].
    pub fn name(&self) -> &'static str {
        match self {
            Weighting::Seed => "seed",
            Weighting::Exposure => "exposure",
            Weighting::NoiseOptimal(_) => "noise",
        }
    }
}

/// Shot + read + quantisation noise of one pixel, for [`Weighting::NoiseOptimal`]: with
/// `k = full_well/g(top)` electrons per unit of `g`, `σ²(g) = (read² + k·g + (k·q)²/12)/k²`,
/// `q` the local step of the inverse response per code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseModel {
    /// Electrons at the saturation code. Default: 20 000 (a mid-size CMOS pixel, as the
    /// simulate crate's camera).
    pub full_well: f64,
    /// Read noise, electrons. Default: 5.
    pub read_noise: f64,
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel {
            full_well: 20_000.0,
            read_noise: 5.0,
        }
    }
}

/// Parameters of [`reconstruct`].
#[derive(Clone, Debug, PartialEq)]
pub struct HdrParams {
    /// Estimate. Default: [`HdrMethod::Eq16`].
    pub method: HdrMethod,
    /// σ of the Gaussian weight on normalised codes. Default: 0.2 (the seed's).
    pub sigma: f64,
    /// Normalised code band `[low, high]` that counts as well exposed (validity). Default:
    /// `[0.05, 0.95]`.
    pub well_exposed: [f64; 2],
    /// Give black and saturated codes no weight and complete a single saturated pixel from the
    /// model (see the module docs). Default: true. False applies Eq. 13/16 literally.
    pub reject_clipped: bool,
    /// Estimate d, θ of under-determined units (two or more saturated or black pixels) from the
    /// determined units around them and run Eq. 13 there (module docs). Default:
    /// `Some(FillParams::default())`; `None` keeps such units flagged (the unit-alone
    /// reconstruction). Ignored by [`reconstruct_with_polarization`].
    pub fill_polarization: Option<FillParams>,
    /// Sample weights of Eq. 13 / Eq. 16. Default: [`Weighting::Exposure`], the seed's W(L) ×
    /// tᵢ/t₀.
    pub weighting: Weighting,
}

impl Default for HdrParams {
    fn default() -> Self {
        HdrParams {
            method: HdrMethod::default(),
            sigma: 0.2,
            well_exposed: [0.05, 0.95],
            reject_clipped: true,
            fill_polarization: Some(FillParams::default()),
            weighting: Weighting::Exposure,
        }
    }
}

/// How [`HdrParams::fill_polarization`] estimates d, θ from the neighbourhood.
#[derive(Clone, Debug, PartialEq)]
pub struct FillParams {
    /// σ of the normalised Gaussian, in units (output pixels), at most [`MAX_FILL_SIGMA`].
    /// Default: 2.
    pub sigma: f64,
    /// Smallest confidence `G_σ⊗w` (the Gaussian mass on determined units, 0..=1) at which a
    /// filled value is used, at the finest level that reaches it. Default: 0.05.
    pub min_confidence: f64,
    /// Coarser pull-push levels (each halves the resolution) consulted where the σ-Gaussian's
    /// confidence is below the floor; 0 uses the Gaussian alone. Default: 8 (reach ≈ 500 units
    /// at σ = 2).
    pub levels: usize,
}

impl Default for FillParams {
    fn default() -> Self {
        FillParams {
            sigma: 2.0,
            min_confidence: 0.05,
            levels: 8,
        }
    }
}

/// Figures of one reconstruction (what `--json` prints).
#[derive(Clone, Debug, PartialEq)]
pub struct HdrReport {
    /// Method used.
    pub method: HdrMethod,
    /// Units (output pixels).
    pub units: usize,
    /// Channels per unit.
    pub channels: usize,
    /// Exposure time of the shot.
    pub t0: f64,
    /// Units flagged [`VALID`].
    pub valid: usize,
    /// Units flagged [`CLIPPED_HIGH`].
    pub clipped_high: usize,
    /// Units flagged [`CLIPPED_LOW`].
    pub clipped_low: usize,
    /// Channel values estimated by Eq. 13 (all of them for `eq13`, the well-exposed ones for
    /// `hybrid`, none for `eq16`).
    pub eq13_values: usize,
    /// Channel values where one saturated pixel was completed from the model.
    pub completed: usize,
    /// Channel values of under-determined units whose d, θ came from the neighbourhood
    /// ([`HdrParams::fill_polarization`]) and that became valid.
    pub filled: usize,
    /// Channel values of under-determined units with a well-exposed pixel left flagged because
    /// the fill's confidence was below [`FillParams::min_confidence`] at every level (0 without
    /// the fill).
    pub fill_low_confidence: usize,
    /// Mean DoP over valid units (all channels).
    pub mean_dop: f64,
    /// Smallest and largest radiance over valid units (0, 0 when none is valid).
    pub radiance_range: (f64, f64),
}

/// Output of [`reconstruct`]: all maps have the units' size; radiance, DoP, AoP and weight have
/// the codes' channel count, validity one channel.
#[derive(Clone, Debug)]
pub struct HdrResult {
    /// Irradiance `I₀` (relative units of the response, per second of `t0`).
    pub radiance: Radiance,
    /// Degree of polarization, 0..=1 (the given one with known polarization).
    pub dop: Image<f32>,
    /// Angle of polarization, radians in `[0, π)` (the given one with known polarization).
    pub aop: Image<f32>,
    /// Σ of the weights of the samples the estimate used (0 where none).
    pub weight: Image<f32>,
    /// [`VALID`], [`CLIPPED_HIGH`] or [`CLIPPED_LOW`] per unit.
    pub validity: Image<u8>,
    /// Per unit, how many of its channels took d, θ from the neighbourhood (0 = none; all 0
    /// without [`HdrParams::fill_polarization`]).
    pub filled: Image<u8>,
    /// Counts and means.
    pub report: HdrReport,
}

/// Algorithm 1 on one shot: `codes` (0°, 45°, 90°, 135° planes), exposure time `t0` (> 0), the
/// camera's inverse response (resampled to the codes' bit depth; one channel serves all). Fails
/// on a bad `t0`/parameter or a response whose channels do not fit.
pub fn reconstruct(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    params: &HdrParams,
) -> Result<HdrResult> {
    run(codes, t0, response, None, params)
}

/// [`reconstruct`] with the polarization known from elsewhere (DoP 0..=1 and AoP in radians, one
/// channel or the codes' count, the units' size): Eq. 13 then uses the Eq. 7 exposures of the
/// given d, θ, so a unit stays valid as long as any one pixel is well exposed and the output
/// reaches the Eq. 9 range. Eq. 16 does not depend on d, θ.
pub fn reconstruct_with_polarization(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    dop: &Image<f32>,
    aop: &Image<f32>,
    params: &HdrParams,
) -> Result<HdrResult> {
    for (name, m) in [("DoP", dop), ("AoP", aop)] {
        if m.width() != codes.width()
            || m.height() != codes.height()
            || (m.channels() != 1 && m.channels() != codes.channels())
        {
            return Err(PolarError::Mismatch(format!(
                "{name} map is {}x{}x{}, the angle planes {}x{}x{}",
                m.width(),
                m.height(),
                m.channels(),
                codes.width(),
                codes.height(),
                codes.channels()
            )));
        }
    }
    run(codes, t0, response, Some((dop, aop)), params)
}

/// Per-level tables and thresholds shared by all units.
struct Kernel {
    /// g per channel and code.
    g: Vec<Vec<f32>>,
    /// Eq. 13 base weight per channel and code: W (seed, exposure) or 1/σ²(g) (noise).
    w13: Vec<Vec<f32>>,
    /// Power of tᵢ/t₀ multiplying `w13`: 0 seed, 1 exposure, 2 noise.
    tpow: u8,
    /// σ²(g) per channel and code (noise weighting only; empty otherwise).
    var: Vec<Vec<f32>>,
    /// W per pair sum `z_i + z_{i+2}` (of the pair mean).
    wp: Vec<f32>,
    top: u32,
    /// Well-exposed codes `lo..=hi`, pair sums `plo..=phi`.
    lo: u32,
    hi: u32,
    plo: u32,
    phi: u32,
    reject: bool,
    method: HdrMethod,
}

/// Result of one channel of one unit.
#[derive(Clone, Copy, Default)]
struct Unit {
    value: f32,
    dop: f32,
    aop: f32,
    weight: f32,
    /// 0 valid, 1 clipped high, 2 clipped low.
    status: u8,
    eq13: bool,
    completed: bool,
    filled: bool,
}

/// Smallest relative equivalent exposure `tᵢ/t₀` Eq. 13 divides by.
const MIN_REL_EXPOSURE: f32 = 1e-4;

impl Kernel {
    fn new(bits: u8, channels: usize, response: &Response, p: &HdrParams) -> Result<Kernel> {
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(PolarError::Parameter(format!(
                "weight sigma {} must be positive",
                p.sigma
            )));
        }
        let [lo, hi] = p.well_exposed;
        if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo > hi {
            return Err(PolarError::Parameter(format!(
                "well-exposed band [{lo}, {hi}] must satisfy 0 <= low <= high <= 1"
            )));
        }
        let r = response.resample(bits)?.with_channels(channels)?;
        let levels = r.levels();
        let top = (levels - 1) as f64;
        let gauss = |x: f64| (-(x - 0.5).powi(2) / (2.0 * p.sigma * p.sigma)).exp() as f32;
        let w: Vec<f32> = (0..levels).map(|z| gauss(z as f64 / top)).collect();
        let var: Vec<Vec<f32>> = match p.weighting {
            Weighting::NoiseOptimal(nm) => {
                if !(nm.full_well.is_finite()
                    && nm.full_well > 0.0
                    && nm.read_noise.is_finite()
                    && nm.read_noise >= 0.0)
                {
                    return Err(PolarError::Parameter(format!(
                        "noise model {nm:?}: full well must be positive, read noise non-negative"
                    )));
                }
                r.tables()
                    .iter()
                    .map(|t| {
                        let k = nm.full_well / t[levels - 1].max(1e-12);
                        (0..levels)
                            .map(|z| {
                                let (a, b) = (z.saturating_sub(1), (z + 1).min(levels - 1));
                                let q = (t[b] - t[a]) / (b - a) as f64;
                                let e2 = nm.read_noise.powi(2)
                                    + k * t[z].max(0.0)
                                    + (k * q).powi(2) / 12.0;
                                // Floor so a flat response piece cannot give infinite weight.
                                (e2 / (k * k)).max(1e-12) as f32
                            })
                            .collect()
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        Ok(Kernel {
            g: r.tables()
                .iter()
                .map(|t| t.iter().map(|&v| v as f32).collect())
                .collect(),
            w13: if var.is_empty() {
                vec![w; channels]
            } else {
                var.iter()
                    .map(|v| v.iter().map(|&s| s.recip()).collect())
                    .collect()
            },
            tpow: match p.weighting {
                Weighting::Seed => 0,
                Weighting::Exposure => 1,
                Weighting::NoiseOptimal(_) => 2,
            },
            var,
            wp: (0..2 * levels - 1)
                .map(|s| gauss(s as f64 / (2.0 * top)))
                .collect(),
            top: top as u32,
            lo: (lo * top).ceil() as u32,
            hi: (hi * top).floor() as u32,
            plo: (2.0 * lo * top).ceil() as u32,
            phi: (2.0 * hi * top).floor() as u32,
            reject: p.reject_clipped,
            method: p.method,
        })
    }

    /// Normalised Stokes `(s₁, s₂)` of a *determined* channel of a unit — all four pixels well
    /// exposed, or three and a saturated fourth completed from the model — the fill's source;
    /// `None` otherwise.
    #[inline]
    fn determined(&self, z: [u32; 4], g: &[f32]) -> Option<(f32, f32)> {
        let mut gs = z.map(|c| g[c as usize]);
        let well = z.map(|c| (self.lo..=self.hi).contains(&c));
        let n_well = well.iter().filter(|&&b| b).count();
        if n_well < 3 {
            return None;
        }
        if n_well == 3 {
            let k = well.iter().position(|&b| !b).unwrap_or(0);
            let model = gs[(k + 1) % 4] + gs[(k + 3) % 4] - gs[(k + 2) % 4];
            if !(self.reject && z[k] == self.top && model > gs[k]) {
                return None;
            }
            gs[k] = model;
        }
        let s0 = 0.5 * (gs[0] + gs[1] + gs[2] + gs[3]);
        (s0 > 1e-12).then(|| ((gs[0] - gs[2]) / s0, (gs[1] - gs[3]) / s0))
    }

    /// One channel of one unit: codes `z` (0°, 45°, 90°, 135°), its g table, the known
    /// `(d·cos 2θ, d·sin 2θ, d, θ)` if any, and the estimate to run.
    #[inline]
    fn unit(&self, z: [u32; 4], c: usize, known: Option<[f32; 4]>, method: HdrMethod) -> Unit {
        let g = &self.g[c];
        let w13 = &self.w13[c];
        let gv = z.map(|c| g[c as usize]);
        let sat = z.map(|c| self.reject && c == self.top);
        let black = z.map(|c| self.reject && c == 0);
        let n_sat = sat.iter().filter(|&&s| s).count();
        let mut u = Unit::default();

        // Stokes (in units of t0): complete a single saturated pixel from g1 + g3 = g2 + g4.
        let mut gs = gv;
        if n_sat == 1 {
            let k = sat.iter().position(|&s| s).unwrap_or(0);
            let model = gv[(k + 1) % 4] + gv[(k + 3) % 4] - gv[(k + 2) % 4];
            if model > gs[k] {
                gs[k] = model;
                u.completed = true;
            }
        }
        let (dc, ds) = match known {
            Some([dc, ds, d, th]) => {
                u.dop = d;
                u.aop = th;
                (dc, ds)
            }
            None => {
                let s0 = 0.5 * (gs[0] + gs[1] + gs[2] + gs[3]);
                let s1 = gs[0] - gs[2];
                let s2 = gs[1] - gs[3];
                if s0 > 1e-12 {
                    // Noise or misregistration can give d > 1: keep the angle, clamp d to 1.
                    let [dc, ds, d, th] = polarization_of(s1 / s0, s2 / s0);
                    u.dop = d;
                    u.aop = th;
                    (dc, ds)
                } else {
                    (0.0, 0.0)
                }
            }
        };

        // Eq. 13 with the exposures of Eq. 7, relative to t0.
        let eq13 = || {
            let e = [
                0.5 * (1.0 + dc),
                0.5 * (1.0 + ds),
                0.5 * (1.0 - dc),
                0.5 * (1.0 - ds),
            ];
            let (mut num, mut den, mut good) = (0f32, 0f32, false);
            for i in 0..4 {
                if sat[i] || black[i] || e[i] < MIN_REL_EXPOSURE {
                    continue;
                }
                let w = match self.tpow {
                    0 => w13[z[i] as usize],
                    1 => w13[z[i] as usize] * e[i],
                    _ => w13[z[i] as usize] * e[i] * e[i],
                };
                num += w * gv[i] / e[i];
                den += w;
                good |= (self.lo..=self.hi).contains(&z[i]);
            }
            // d, θ from the unit are only sound with at most one saturated pixel.
            let ok = den > 0.0 && good && (known.is_some() || n_sat <= 1);
            (num, den, ok)
        };
        // Eq. 16: the exposure-independent pair sums. A black member is only a bound (its g
        // may sit on the response's floor g(0) > 0), so pairs without one are preferred.
        let eq16 = || {
            let complete = |i: usize| !(sat[i] || sat[i + 2] || black[i] || black[i + 2]);
            let strict = complete(0) || complete(1);
            let (mut num, mut den, mut good) = (0f32, 0f32, false);
            for i in 0..2 {
                let j = i + 2;
                if sat[i] || sat[j] || (black[i] && black[j]) || (strict && !complete(i)) {
                    continue;
                }
                let s = z[i] + z[j];
                let w = match self.var.get(c) {
                    Some(v) => (v[z[i] as usize] + v[z[j] as usize]).recip(),
                    None => self.wp[s as usize],
                };
                num += w * (gv[i] + gv[j]);
                den += w;
                good |= (self.plo..=self.phi).contains(&s);
            }
            (num, den, den > 0.0 && good)
        };
        let (num, den, ok, used13) = match method {
            HdrMethod::Eq13 => {
                let (n, d, ok) = eq13();
                (n, d, ok, true)
            }
            HdrMethod::Eq16 => {
                let (n, d, ok) = eq16();
                (n, d, ok, false)
            }
            HdrMethod::Hybrid => {
                if z.iter().all(|c| (self.lo..=self.hi).contains(c)) {
                    let (n, d, ok) = eq13();
                    (n, d, ok, true)
                } else {
                    let (n, d, ok) = eq16();
                    if ok {
                        (n, d, ok, false)
                    } else {
                        let (n, d, ok) = eq13();
                        (n, d, ok, true)
                    }
                }
            }
        };
        u.weight = den;
        u.eq13 = used13 && ok;
        if ok {
            u.value = num / den;
            if used13 && n_sat > 0 {
                if let Some([dc, ds, _, _]) = known {
                    // d, θ from elsewhere may disagree with the clipped pixels: never report
                    // less than they prove, the clipped pairs and g(top)/tₖ of each one.
                    let e = [1.0 + dc, 1.0 + ds, 1.0 - dc, 1.0 - ds];
                    let mut lb = (gv[0] + gv[2]).max(gv[1] + gv[3]);
                    for k in 0..4 {
                        if sat[k] && e[k] > 2.0 * MIN_REL_EXPOSURE {
                            lb = lb.max(2.0 * gv[k] / e[k]);
                        }
                    }
                    u.value = u.value.max(lb);
                }
            }
        } else {
            // The model's bound: each pair sums to I0·t0, a clipped g is a lower bound.
            u.value = (gv[0] + gv[2]).max(gv[1] + gv[3]);
            u.status = if z.contains(&self.top) { 1 } else { 2 };
            // Dark (nothing saturated) with d, θ from elsewhere: the exposure-aware weights'
            // mean leans on the most-exposed pixel, a better dark estimate than the pair sums.
            if u.status == 2 && self.tpow > 0 && used13 && den > 0.0 && known.is_some() {
                u.value = num / den;
            }
        }
        u
    }
}

/// Borrowed code planes of either storage.
enum Planes<'a> {
    U8([&'a [u8]; 4]),
    U16([&'a [u16]; 4]),
}

impl Planes<'_> {
    #[inline]
    fn get(&self, k: usize) -> [u32; 4] {
        match self {
            Planes::U8(p) => p.map(|v| u32::from(v[k])),
            Planes::U16(p) => p.map(|v| u32::from(v[k])),
        }
    }
}

/// Wraps an angle to `[0, π)`.
#[inline]
fn wrap_pi(mut th: f32) -> f32 {
    if th < 0.0 {
        th += std::f32::consts::PI;
    }
    if th >= std::f32::consts::PI {
        th -= std::f32::consts::PI;
    }
    th
}

/// `(d·cos 2θ, d·sin 2θ, d, θ)` of normalised Stokes `(s₁, s₂)`, d clamped to 1.
#[inline]
fn polarization_of(mut dc: f32, mut ds: f32) -> [f32; 4] {
    let n2 = dc * dc + ds * ds;
    if n2 > 1.0 {
        let k = n2.sqrt().recip();
        dc *= k;
        ds *= k;
    }
    [
        dc,
        ds,
        (dc * dc + ds * ds).sqrt(),
        wrap_pi(0.5 * ds.atan2(dc)),
    ]
}

/// Filled normalised Stokes per channel value (interleaved like the output), with the
/// confidence they were obtained at.
struct Fill {
    s1: Vec<f32>,
    s2: Vec<f32>,
    conf: Vec<f32>,
    floor: f32,
}

impl Fill {
    /// `(d·cos 2θ, d·sin 2θ, d, θ)` at value `k`, or `None` below the confidence floor.
    #[inline]
    fn at(&self, k: usize) -> Option<[f32; 4]> {
        (self.conf[k] >= self.floor).then(|| polarization_of(self.s1[k], self.s2[k]))
    }
}

/// Pull-push hole filling of one channel's `[w·s₁, w·s₂, w]` planes (already σ-blurred): where
/// the confidence (third plane) is below `floor`, the values of the next coarser level
/// (`pyr_down`, then `pyr_up` back) replace all three, coarsest first.
fn pull_push(base: [Vec<f32>; 3], w: usize, h: usize, levels: usize, floor: f32) -> [Vec<f32>; 3] {
    let mut pyr = vec![(base, w, h)];
    for _ in 0..levels {
        let (p, lw, lh) = pyr.last().expect("level 0");
        if (*lw <= 1 && *lh <= 1) || p[2].iter().all(|&c| c >= floor) {
            break;
        }
        let (lw, lh) = (*lw, *lh);
        let down = [0, 1, 2].map(|i| pyr_down(&p[i], lw, lh).0);
        pyr.push((down, lw.div_ceil(2), lh.div_ceil(2)));
    }
    let (mut cur, mut cw, mut chh) = pyr.pop().expect("level 0");
    while let Some((mut fine, fw, fh)) = pyr.pop() {
        if fine[2].iter().any(|&c| c < floor) {
            let up = [0, 1, 2].map(|i| pyr_up(&cur[i], cw, chh, fw, fh));
            for k in 0..fw * fh {
                if fine[2][k] < floor {
                    for i in 0..3 {
                        fine[i][k] = up[i][k];
                    }
                }
            }
        }
        (cur, cw, chh) = (fine, fw, fh);
    }
    cur
}

/// Largest [`FillParams::sigma`]: wider reach comes from the pull-push levels (each doubles
/// it), while the Gaussian's cost per unit grows with σ (a 385-tap kernel at 64).
pub const MAX_FILL_SIGMA: f64 = 64.0;

/// Fails on fill parameters outside their domain.
fn check_fill(fp: &FillParams) -> Result<()> {
    if !(fp.sigma.is_finite() && (0.0..=MAX_FILL_SIGMA).contains(&fp.sigma)) {
        return Err(PolarError::Parameter(format!(
            "fill sigma {} must be in 0..={MAX_FILL_SIGMA} units (reach further with more levels)",
            fp.sigma
        )));
    }
    if !(fp.min_confidence.is_finite() && fp.min_confidence > 0.0 && fp.min_confidence <= 1.0) {
        return Err(PolarError::Parameter(format!(
            "fill confidence floor {} must be in (0, 1]",
            fp.min_confidence
        )));
    }
    Ok(())
}

/// The neighbourhood fill (module docs): one pass for the determined units' `w·s₁, w·s₂, w`,
/// then per channel three σ-blurs and the pull-push. `None` when no unit is a candidate (two or
/// more pixels saturated or below the well-exposed band), so well-exposed frames pay one pass.
fn fill_maps(
    kernel: &Kernel,
    planes: &Planes,
    (w, h, ch): (usize, usize, usize),
    fp: &FillParams,
) -> Result<Option<Fill>> {
    check_fill(fp)?;
    let n = w * h * ch;
    let (mut ws1, mut ws2, mut wt) = (vec![0f32; n], vec![0f32; n], vec![0f32; n]);
    let row = w * ch;
    let (candidates, determined) = ws1
        .par_chunks_mut(row)
        .zip(ws2.par_chunks_mut(row))
        .zip(wt.par_chunks_mut(row))
        .enumerate()
        .map(|(y, ((a, b), c))| {
            let (mut cand, mut det) = (0usize, 0usize);
            for o in 0..row {
                let z = planes.get(y * row + o);
                if let Some((s1, s2)) = kernel.determined(z, &kernel.g[o % ch]) {
                    (a[o], b[o], c[o]) = (s1, s2, 1.0);
                    det += 1;
                } else {
                    let sat = z
                        .iter()
                        .filter(|&&v| kernel.reject && v == kernel.top)
                        .count();
                    let dim = z.iter().filter(|&&v| v < kernel.lo).count();
                    cand += usize::from(sat >= 2 || dim >= 2);
                }
            }
            (cand, det)
        })
        .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
    if candidates == 0 {
        return Ok(None);
    }
    let floor = fp.min_confidence as f32;
    if determined > 0 {
        let mut bufs = [ws1, ws2, wt];
        for c in 0..ch {
            let blur = |p: &[f32]| gaussian_blur(p, w, h, fp.sigma, Border::Reflect101);
            let blurred = if ch == 1 {
                [blur(&bufs[0]), blur(&bufs[1]), blur(&bufs[2])]
            } else {
                let pick =
                    |v: &[f32]| -> Vec<f32> { v.iter().skip(c).step_by(ch).copied().collect() };
                [
                    blur(&pick(&bufs[0])),
                    blur(&pick(&bufs[1])),
                    blur(&pick(&bufs[2])),
                ]
            };
            let [n1, n2, cf] = pull_push(blurred, w, h, fp.levels, floor);
            // Normalise in place: s = G⊗(w·s) / G⊗w, the confidence stays G⊗w.
            let [b1, b2, bw] = &mut bufs;
            for k in 0..w * h {
                let o = k * ch + c;
                let d = cf[k];
                (b1[o], b2[o], bw[o]) = if d > 0.0 {
                    (n1[k] / d, n2[k] / d, d)
                } else {
                    (0.0, 0.0, 0.0)
                };
            }
        }
        let [s1, s2, conf] = bufs;
        Ok(Some(Fill {
            s1,
            s2,
            conf,
            floor,
        }))
    } else {
        Ok(Some(Fill {
            s1: ws1,
            s2: ws2,
            conf: wt,
            floor,
        }))
    }
}

/// Counts and sums of the fused pass.
#[derive(Clone, Copy)]
struct Acc {
    valid: usize,
    high: usize,
    low: usize,
    eq13: usize,
    completed: usize,
    filled: usize,
    low_conf: usize,
    dop_sum: f64,
    min: f32,
    max: f32,
}

impl Acc {
    const ZERO: Acc = Acc {
        valid: 0,
        high: 0,
        low: 0,
        eq13: 0,
        completed: 0,
        filled: 0,
        low_conf: 0,
        dop_sum: 0.0,
        min: f32::INFINITY,
        max: 0.0,
    };
    fn merge(a: Acc, b: Acc) -> Acc {
        Acc {
            valid: a.valid + b.valid,
            high: a.high + b.high,
            low: a.low + b.low,
            eq13: a.eq13 + b.eq13,
            completed: a.completed + b.completed,
            filled: a.filled + b.filled,
            low_conf: a.low_conf + b.low_conf,
            dop_sum: a.dop_sum + b.dop_sum,
            min: a.min.min(b.min),
            max: a.max.max(b.max),
        }
    }

    /// The report of a whole frame of `units` units with `channels` channels each.
    fn report(&self, method: HdrMethod, units: usize, channels: usize, t0: f64) -> HdrReport {
        let any = self.valid > 0;
        HdrReport {
            method,
            units,
            channels,
            t0,
            valid: self.valid,
            clipped_high: self.high,
            clipped_low: self.low,
            eq13_values: self.eq13,
            completed: self.completed,
            filled: self.filled,
            fill_low_confidence: self.low_conf,
            mean_dop: if any {
                self.dop_sum / (self.valid * channels) as f64
            } else {
                0.0
            },
            radiance_range: if any {
                (f64::from(self.min), f64::from(self.max))
            } else {
                (0.0, 0.0)
            },
        }
    }
}

fn run(
    codes: &AngleCodes,
    t0: f64,
    response: &Response,
    known: Option<(&Image<f32>, &Image<f32>)>,
    params: &HdrParams,
) -> Result<HdrResult> {
    if !(t0.is_finite() && t0 > 0.0) {
        return Err(PolarError::Parameter(format!(
            "exposure time t0 = {t0} is not a positive finite number"
        )));
    }
    let (w, h, ch) = (codes.width(), codes.height(), codes.channels());
    let kernel = Kernel::new(codes.bits(), ch, response, params)?;
    let pl = codes.planes();
    let planes = match (pl[0].data(), pl[1].data(), pl[2].data(), pl[3].data()) {
        (CodeData::U8(a), CodeData::U8(b), CodeData::U8(c), CodeData::U8(d)) => {
            Planes::U8([a, b, c, d])
        }
        (CodeData::U16(a), CodeData::U16(b), CodeData::U16(c), CodeData::U16(d)) => {
            Planes::U16([a, b, c, d])
        }
        _ => {
            return Err(PolarError::Mismatch(
                "angle planes mix 8-bit and 16-bit storage".into(),
            ))
        }
    };
    let n = w * h * ch;
    let fill = match (&params.fill_polarization, known) {
        (Some(fp), None) if n > 0 => fill_maps(&kernel, &planes, (w, h, ch), fp)?,
        _ => None,
    };
    let mut rad = vec![0f32; n];
    let mut dop = vec![0f32; n];
    let mut aop = vec![0f32; n];
    let mut wt = vec![0f32; n];
    let mut valid = vec![VALID; w * h];
    let mut filled = vec![0u8; w * h];
    let inv_t0 = (1.0 / t0) as f32;
    let row = w * ch;
    let acc = if n == 0 {
        Acc::ZERO
    } else {
        rad.par_chunks_mut(row)
            .zip(dop.par_chunks_mut(row))
            .zip(aop.par_chunks_mut(row))
            .zip(wt.par_chunks_mut(row))
            .zip(valid.par_chunks_mut(w).zip(filled.par_chunks_mut(w)))
            .enumerate()
            .map(|(y, ((((r, d), a), wr), (v, fl)))| {
                let mut acc = Acc::ZERO;
                for x in 0..w {
                    let (mut high, mut low) = (0u64, false);
                    for c in 0..ch {
                        let k = (y * w + x) * ch + c;
                        let kn = known.map(|(dm, am)| {
                            let kk = if dm.channels() == 1 { y * w + x } else { k };
                            let ka = if am.channels() == 1 { y * w + x } else { k };
                            let (dd, th) = (dm.data()[kk].clamp(0.0, 1.0), am.data()[ka]);
                            let (s, co) = (2.0 * th).sin_cos();
                            [dd * co, dd * s, dd, th]
                        });
                        let z = planes.get(k);
                        let mut u = kernel.unit(z, c, kn, kernel.method);
                        if u.status != 0 {
                            if let Some(f) = &fill {
                                match f.at(k) {
                                    Some(p) => {
                                        let mut e = kernel.unit(z, c, Some(p), HdrMethod::Eq13);
                                        if e.status == 0 {
                                            e.filled = true;
                                            e.completed = u.completed;
                                            u = e;
                                        } else if e.status == 2 && u.status == 2 && kernel.tpow > 0
                                        {
                                            // Still dark, but the filled exposures give the
                                            // better estimate (flag and counts unchanged).
                                            u.value = e.value;
                                        }
                                    }
                                    // Count only values the fill could have made valid.
                                    None => {
                                        acc.low_conf += usize::from((0..4).any(|i| {
                                            (kernel.lo..=kernel.hi).contains(&z[i])
                                                && z[i] != kernel.top
                                        }))
                                    }
                                }
                            }
                        }
                        let o = x * ch + c;
                        r[o] = u.value * inv_t0;
                        d[o] = u.dop;
                        a[o] = u.aop;
                        wr[o] = u.weight;
                        high |= u64::from(u.status == 1) << c.min(63);
                        low |= u.status == 2;
                        acc.eq13 += usize::from(u.eq13);
                        acc.completed += usize::from(u.completed);
                        acc.filled += usize::from(u.filled);
                        fl[x] += u8::from(u.filled);
                    }
                    let px = x * ch..(x + 1) * ch;
                    if high != 0 {
                        // Raise clipped-high channels to the brightest one (module docs).
                        let top = r[px.clone()].iter().cloned().fold(0f32, f32::max);
                        for (c, v) in r[px].iter_mut().enumerate() {
                            if high & (1 << c.min(63)) != 0 {
                                *v = v.max(top);
                            }
                        }
                        v[x] = CLIPPED_HIGH;
                        acc.high += 1;
                    } else if low {
                        v[x] = CLIPPED_LOW;
                        acc.low += 1;
                    } else {
                        acc.valid += 1;
                        for o in px {
                            acc.dop_sum += f64::from(d[o]);
                            acc.min = acc.min.min(r[o]);
                            acc.max = acc.max.max(r[o]);
                        }
                    }
                }
                acc
            })
            .reduce(|| Acc::ZERO, Acc::merge)
    };
    let report = acc.report(params.method, w * h, ch, t0);
    Ok(HdrResult {
        radiance: Radiance::from_vec(w, h, ch, rad)?,
        dop: Image::from_vec(w, h, ch, dop)?,
        aop: Image::from_vec(w, h, ch, aop)?,
        weight: Image::from_vec(w, h, ch, wt)?,
        validity: Image::from_vec(w, h, 1, valid)?,
        filled: Image::from_vec(w, h, 1, filled)?,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exposure::equivalent_exposures;
    use hdrkit_core::CodeImage;

    /// Codes of a noiseless linear camera (f⁻¹(z) = z/2^(bits−1), Response::linear) for units of
    /// irradiance `i0`, DoP `d`, AoP `th`, exposed for t0: zᵢ = round(I₀·tᵢ·2^(bits−1)), clipped.
    fn linear_codes(units: &[(f64, f64, f64)], t0: f64, bits: u8) -> AngleCodes {
        let half = f64::from(1u32 << (bits - 1));
        let top = f64::from((1u32 << bits) - 1);
        let planes: [CodeImage; 4] = std::array::from_fn(|i| {
            let v: Vec<u16> = units
                .iter()
                .map(|&(i0, d, th)| {
                    (i0 * equivalent_exposures(t0, d, th)[i] * half)
                        .round()
                        .min(top) as u16
                })
                .collect();
            CodeImage::new(units.len(), 1, 1, bits, CodeData::U16(v)).unwrap()
        });
        AngleCodes::new(planes).unwrap()
    }

    fn params(method: HdrMethod) -> HdrParams {
        HdrParams {
            method,
            ..HdrParams::default()
        }
    }

    #[test]
    fn gaussian_weights_on_normalised_codes_and_pair_means() {
        let r = Response::linear(8, 1).unwrap();
        let k = Kernel::new(8, 1, &r, &HdrParams::default()).unwrap();
        // W(x) = exp(−(x − ½)²/(2·0.2²)) at x = z/255.
        for z in [0usize, 51, 128, 200, 255] {
            let x = z as f64 / 255.0;
            let want = (-(x - 0.5).powi(2) / 0.08).exp();
            assert!((f64::from(k.w13[0][z]) - want).abs() < 1e-6, "{z}");
        }
        // A pair is weighted by its mean code: (0, 255) weighs like 127.5.
        let want = (-(127.5f64 / 255.0 - 0.5).powi(2) / 0.08).exp();
        assert!((f64::from(k.wp[255]) - want).abs() < 1e-6);
        assert_eq!(k.wp[510], k.w13[0][255]);
        assert_eq!((k.lo, k.hi), (13, 242)); // ceil(0.05·255), floor(0.95·255)
    }

    #[test]
    fn noiseless_linear_camera_is_reconstructed_exactly() {
        // 16-bit linear codes, nothing clipped: Eq. 13, Eq. 16 and hybrid all return I0 to the
        // quantisation error, and d, θ come back.
        let units: Vec<(f64, f64, f64)> = (0..60)
            .map(|k| {
                let d = 0.9 * (k % 10) as f64 / 9.0;
                let th = 0.05 + (k / 10) as f64 * 0.5;
                (0.8 + 0.024 * k as f64, d, th)
            })
            .collect();
        let t0 = 0.5;
        let codes = linear_codes(&units, t0, 16);
        let resp = Response::linear(16, 1).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Eq16, HdrMethod::Hybrid] {
            let out = reconstruct(&codes, t0, &resp, &params(m)).unwrap();
            assert_eq!(out.report.valid, units.len(), "{m:?} {:?}", out.report);
            for (k, &(i0, d, th)) in units.iter().enumerate() {
                let got = f64::from(out.radiance.data()[k]);
                assert!(
                    (got - i0).abs() < 2e-4 * i0,
                    "{m:?} unit {k}: {got} vs {i0}"
                );
                let gd = f64::from(out.dop.data()[k]);
                assert!((gd - d).abs() < 1e-3, "{m:?} dop {gd} vs {d}");
                if d > 0.05 {
                    let ga = f64::from(out.aop.data()[k]);
                    let want = th.rem_euclid(std::f64::consts::PI);
                    assert!((ga - want).abs() < 1e-2, "{m:?} aop {ga} vs {want} (d {d})");
                }
            }
        }
    }

    #[test]
    fn one_saturated_pixel_is_completed_from_the_model() {
        // d = 0.8, θ = 0: t = t0·(0.9, 0.5, 0.1, 0.5). With I0·t0 = 1.2 (8-bit, f⁻¹(255) ≈ 1.99)
        // the 0° pixel (code 1.08·128 → 138) is fine; at I0·t0 = 2.4 it saturates (2.16 > 1.99)
        // while 45°/135° (1.2) and 90° (0.24) do not.
        let t0 = 1.0;
        let codes = linear_codes(&[(2.4, 0.8, 0.0)], t0, 8);
        assert_eq!(codes.planes()[0].code(0, 0), 255);
        let resp = Response::linear(8, 1).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Eq16] {
            let out = reconstruct(&codes, t0, &resp, &params(m)).unwrap();
            let got = out.radiance.data()[0];
            assert!((got - 2.4).abs() < 0.02, "{m:?}: {got}");
            assert_eq!(out.validity.data()[0], VALID, "{m:?}");
            assert!(
                (out.dop.data()[0] - 0.8).abs() < 0.02,
                "{m:?} {}",
                out.dop.data()[0]
            );
        }
        // Literal Eq. 13 (no rejection, the seed's weights) is biased low by the clipped pixel;
        // the exposure weight would hide most of that (the clipped pixel is the most exposed).
        let seed = HdrParams {
            weighting: Weighting::Seed,
            ..params(HdrMethod::Eq13)
        };
        let out = reconstruct(&codes, t0, &resp, &seed).unwrap();
        assert_eq!(out.report.completed, 1);
        let err = (out.radiance.data()[0] - 2.4).abs();
        let lit = HdrParams {
            reject_clipped: false,
            ..seed
        };
        let got = reconstruct(&codes, t0, &resp, &lit)
            .unwrap()
            .radiance
            .data()[0];
        assert!(
            (got - 2.4).abs() > 3.0 * err,
            "literal Eq. 13 should be biased: {got} (completed error {err})"
        );
    }

    #[test]
    fn two_saturated_pixels_need_known_polarization() {
        // d = 0.8, θ = 0, I0·t0 = 4.8: 0°, 45°, 135° saturate, only 90° (0.48 → code 61) is seen.
        let t0 = 1.0;
        let (i0, d, th) = (4.8, 0.8, 0.0);
        let codes = linear_codes(&[(i0, d, th)], t0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let out = reconstruct(&codes, t0, &resp, &HdrParams::default()).unwrap();
        assert_eq!(out.validity.data()[0], CLIPPED_HIGH);
        assert_eq!(out.report.clipped_high, 1);
        let bound = f64::from(out.radiance.data()[0]);
        assert!(bound < i0 && bound > 2.0, "lower bound {bound}");
        // The same unit with d, θ known: Eq. 13 divides the 90° pixel by t3 = 0.1·t0.
        let dm = Image::from_vec(1, 1, 1, vec![d as f32]).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![th as f32]).unwrap();
        for m in [HdrMethod::Eq13, HdrMethod::Hybrid] {
            let k = reconstruct_with_polarization(&codes, t0, &resp, &dm, &am, &params(m)).unwrap();
            let got = f64::from(k.radiance.data()[0]);
            assert!((got - i0).abs() < 0.02 * i0, "{m:?} {got}");
            assert_eq!(k.validity.data()[0], VALID);
        }
    }

    #[test]
    fn fill_takes_polarization_from_determined_neighbours() {
        // One row of 240 units, d = 0.6, θ = 0.3 everywhere, irradiance rising 2% per unit: the
        // left units are determined, towards the right two or more pixels saturate (8-bit linear
        // camera, noiseless) while the least-exposed one is still well exposed.
        let (d, th, t0) = (0.6, 0.3, 1.0);
        let units: Vec<(f64, f64, f64)> =
            (0..240).map(|k| (0.3 * 1.02f64.powi(k), d, th)).collect();
        let codes = linear_codes(&units, t0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let off = HdrParams {
            fill_polarization: None,
            ..HdrParams::default()
        };
        let alone = reconstruct(&codes, t0, &resp, &off).unwrap();
        let out = reconstruct(&codes, t0, &resp, &HdrParams::default()).unwrap();
        let t = crate::exposure::equivalent_exposures(t0, d, th);
        let (mut checked, mut flagged_alone) = (0, 0);
        for (k, &(i0, _, _)) in units.iter().enumerate() {
            let z: [u16; 4] = std::array::from_fn(|i| codes.planes()[i].code(k, 0));
            let n_sat = z.iter().filter(|&&c| c == 255).count();
            // The least-exposed unsaturated pixel is well exposed (13..=242).
            let usable = (0..4).any(|i| z[i] != 255 && (13..=242).contains(&z[i]));
            if n_sat >= 2 && usable {
                flagged_alone += usize::from(alone.validity.data()[k] == CLIPPED_HIGH);
                assert_eq!(out.validity.data()[k], VALID, "unit {k} codes {z:?}");
                assert_eq!(out.filled.data()[k], 1);
                let got = f64::from(out.radiance.data()[k]);
                // Quantisation of the dim pixel (code ≥ 13) bounds the error by ~4%.
                assert!((got - i0).abs() < 0.04 * i0, "unit {k}: {got} vs {i0}");
                assert!((f64::from(out.dop.data()[k]) - d).abs() < 0.02);
                assert!((f64::from(out.aop.data()[k]) - th).abs() < 0.02);
                checked += 1;
            } else if n_sat < 2 {
                assert_eq!(out.filled.data()[k], 0, "unit {k}");
            }
        }
        // The row reaches far enough for the 90° pixel alone (t₃ = 0.09·t0 of t₁ = 0.91).
        assert!(
            checked > 30 && flagged_alone == checked,
            "{checked} {flagged_alone}"
        );
        assert_eq!(out.report.filled, checked);
        assert!(t[2] < t[1] && t[2] < t[3]);
        assert_eq!(alone.report.filled, 0);
    }

    #[test]
    fn fill_below_the_confidence_floor_stays_flagged() {
        // Determined units only at the left end; with the Gaussian alone (no coarser levels,
        // σ = 1 unit, reach 3 units) the far right stays flagged and is counted.
        let units: Vec<(f64, f64, f64)> = (0..60)
            .map(|k| (if k < 10 { 1.0 } else { 4.8 }, 0.6, 0.0))
            .collect();
        let codes = linear_codes(&units, 1.0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let p = HdrParams {
            fill_polarization: Some(FillParams {
                sigma: 1.0,
                min_confidence: 0.05,
                levels: 0,
            }),
            ..HdrParams::default()
        };
        let out = reconstruct(&codes, 1.0, &resp, &p).unwrap();
        assert_eq!(out.validity.data()[11], VALID);
        assert_eq!(out.validity.data()[59], CLIPPED_HIGH);
        assert!(out.report.fill_low_confidence >= 40, "{:?}", out.report);
        // With the pull-push levels (default) the whole row is reached.
        let all = reconstruct(&codes, 1.0, &resp, &HdrParams::default()).unwrap();
        assert_eq!(all.report.valid, 60, "{:?}", all.report);
        assert!((all.radiance.data()[59] - 4.8).abs() < 0.1);
        let bad = HdrParams {
            fill_polarization: Some(FillParams {
                min_confidence: 0.0,
                ..FillParams::default()
            }),
            ..HdrParams::default()
        };
        assert!(reconstruct(&codes, 1.0, &resp, &bad).is_err());
    }

    #[test]
    fn polarization_from_elsewhere_never_undercuts_the_clipped_pixels() {
        // Truth d = 0.8, θ = 0 (0°, 45°, 135° saturate); a wrong d = 0.95 would put the 0° pixel
        // at t₁ = 0.975 and divide the 90° pixel by t₃ = 0.025, i.e. I₀ ≈ 0.48/0.025 = 19.2.
        // A too-low d = 0.3 would give 0.48/0.35 = 1.4, below what the clipped 45° pixel proves
        // (f⁻¹(255)/t₂ = 1.99/0.5): the estimate is raised to that bound.
        let codes = linear_codes(&[(4.8, 0.8, 0.0)], 1.0, 8);
        let resp = Response::linear(8, 1).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![0f32]).unwrap();
        let dm = Image::from_vec(1, 1, 1, vec![0.3f32]).unwrap();
        let out =
            reconstruct_with_polarization(&codes, 1.0, &resp, &dm, &am, &params(HdrMethod::Eq13))
                .unwrap();
        let bound = 2.0 * resp.channel(0)[255] as f32 / 1.0;
        assert!(
            out.radiance.data()[0] >= bound - 1e-4,
            "{}",
            out.radiance.data()[0]
        );
    }

    #[test]
    fn dark_units_are_flagged_low_and_colour_highlights_go_white() {
        let resp = Response::linear(8, 3).unwrap();
        // Pixel 0: all codes tiny (dark). Pixel 1: red saturated in all four, green/blue fine.
        let mk = |v: [u8; 6]| CodeImage::from_u8(2, 1, 3, v.to_vec()).unwrap();
        let p = mk([1, 1, 1, 255, 100, 60]);
        let codes = AngleCodes::new([p.clone(), p.clone(), p.clone(), p]).unwrap();
        let out = reconstruct(&codes, 1.0, &resp, &HdrParams::default()).unwrap();
        assert_eq!(out.validity.data(), &[CLIPPED_LOW, CLIPPED_HIGH]);
        let r = &out.radiance.data()[3..6];
        assert!(r[0] >= r[1] && r[0] >= r[2], "clipped red raised: {r:?}");
        assert_eq!((out.report.clipped_low, out.report.clipped_high), (1, 1));
    }

    #[test]
    fn weightings_follow_their_formulas() {
        // One unit whose four gᵢ/tᵢ disagree (codes not from the given d, θ): Eq. 13 must be
        // Σ wᵢ·gᵢ/tᵢ / Σ wᵢ with wᵢ = W(zᵢ), W(zᵢ)·tᵢ or tᵢ²/σ²(gᵢ), computed here from the
        // definitions (linear 8-bit response g = z/128, d = 0.5, θ = 0: t = (0.75, 0.5, 0.25, 0.5)).
        let z = [200u8, 120, 70, 140];
        let planes = z.map(|v| CodeImage::from_u8(1, 1, 1, vec![v]).unwrap());
        let codes = AngleCodes::new(planes).unwrap();
        let resp = Response::linear(8, 1).unwrap();
        let dm = Image::from_vec(1, 1, 1, vec![0.5f32]).unwrap();
        let am = Image::from_vec(1, 1, 1, vec![0f32]).unwrap();
        let t = [0.75, 0.5, 0.25, 0.5];
        let g = z.map(|v| resp.channel(0)[usize::from(v)]);
        let gauss = |v: u8| (-(f64::from(v) / 255.0 - 0.5).powi(2) / 0.08).exp();
        let nm = NoiseModel::default();
        let k = nm.full_well / resp.channel(0)[255];
        let q = resp.channel(0)[1] - resp.channel(0)[0];
        let var = |gi: f64| (nm.read_noise.powi(2) + k * gi + (k * q).powi(2) / 12.0) / (k * k);
        for (wt, wf) in [
            (
                Weighting::Seed,
                &(|i: usize| gauss(z[i])) as &dyn Fn(usize) -> f64,
            ),
            (Weighting::Exposure, &|i: usize| gauss(z[i]) * t[i]),
            (Weighting::NoiseOptimal(nm), &|i: usize| {
                t[i] * t[i] / var(g[i])
            }),
        ] {
            let p = HdrParams {
                weighting: wt,
                ..params(HdrMethod::Eq13)
            };
            let out = reconstruct_with_polarization(&codes, 1.0, &resp, &dm, &am, &p).unwrap();
            let (num, den) =
                (0..4).fold((0.0, 0.0), |(n, d), i| (n + wf(i) * g[i] / t[i], d + wf(i)));
            let got = f64::from(out.radiance.data()[0]);
            assert!(
                (got - num / den).abs() < 1e-5 * got,
                "{wt:?}: {got} vs {}",
                num / den
            );
            assert_eq!(
                Weighting::parse(wt.name()).map(|w| w.name()),
                Some(wt.name())
            );
        }
        // A dark unit (no code in 13..=242, none saturated) stays CLIPPED_LOW; the seed reports
        // the pair sums, the noise-optimal weight its Eq. 13 mean under the given exposures.
        let zd = [10u8, 6, 2, 6];
        let dark =
            AngleCodes::new(zd.map(|v| CodeImage::from_u8(1, 1, 1, vec![v]).unwrap())).unwrap();
        let gd = zd.map(|v| resp.channel(0)[usize::from(v)]);
        for (wt, want) in [
            (Weighting::Seed, (gd[0] + gd[2]).max(gd[1] + gd[3])),
            (Weighting::NoiseOptimal(nm), {
                let w = |i: usize| t[i] * t[i] / var(gd[i]);
                (0..4).map(|i| w(i) * gd[i] / t[i]).sum::<f64>() / (0..4).map(w).sum::<f64>()
            }),
        ] {
            let p = HdrParams {
                weighting: wt,
                ..params(HdrMethod::Eq13)
            };
            let out = reconstruct_with_polarization(&dark, 1.0, &resp, &dm, &am, &p).unwrap();
            assert_eq!(out.validity.data()[0], CLIPPED_LOW, "{wt:?}");
            let got = f64::from(out.radiance.data()[0]);
            assert!((got - want).abs() < 1e-5 * want, "{wt:?}: {got} vs {want}");
        }
        let bad = HdrParams {
            weighting: Weighting::NoiseOptimal(NoiseModel {
                full_well: 0.0,
                read_noise: 1.0,
            }),
            ..HdrParams::default()
        };
        assert!(reconstruct(&codes, 1.0, &resp, &bad).is_err());
    }

    #[test]
    fn bad_parameters_are_errors() {
        let codes = linear_codes(&[(1.0, 0.0, 0.0)], 1.0, 8);
        let resp = Response::linear(8, 1).unwrap();
        assert!(reconstruct(&codes, 0.0, &resp, &HdrParams::default()).is_err());
        let p = HdrParams {
            sigma: 0.0,
            ..HdrParams::default()
        };
        assert!(reconstruct(&codes, 1.0, &resp, &p).is_err());
        let two = Response::linear(8, 2).unwrap();
        assert!(reconstruct(&codes, 1.0, &two, &HdrParams::default()).is_err());
        assert_eq!(HdrMethod::parse("EQ13"), Some(HdrMethod::Eq13));
        assert_eq!(
            HdrMethod::parse(HdrMethod::Hybrid.name()),
            Some(HdrMethod::Hybrid)
        );
    }
}
