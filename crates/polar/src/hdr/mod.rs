//! HDR reconstruction from the four polarizer planes of one shot (seed §II.D, Algorithm 1).
//!
//! Per calculation unit and channel, with `gᵢ = f⁻¹(Lᵢ)` (any [`Response`](hdrkit_core::Response)):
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
//! (hdrkit-repro's `tests/xie2023.rs`) `Exposure` and `Seed` score within 0.1 dB of each other.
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
//!
//! Modules: `params` (options and flags), `kernel` (the per-unit estimate), `fill` (the
//! neighbourhood fill of the planes path), `reference` (the planes path), `fused` (the
//! mosaic-reading path for video, with its tiled fill and AVX2 build).

use hdrkit_core::{Image, Radiance};

mod fill;
mod fused;
mod kernel;
mod params;
mod reference;

pub use fused::{reconstruct_mosaic, reconstruct_mosaic_into};
pub use params::{
    FillParams, HdrMethod, HdrOptions, HdrParams, NoiseModel, Weighting, CLIPPED_HIGH, CLIPPED_LOW,
    MAX_FILL_SIGMA, VALID,
};
pub use reference::{reconstruct, reconstruct_with_polarization};

/// Figures of one reconstruction (what `--json` prints).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
    /// Smallest and largest radiance written, every unit included (the bounds of flagged units
    /// too): what the radiance file holds (0, 0 when empty).
    pub written_range: (f64, f64),
}

/// Smallest and largest finite value of `values` ((0, 0) when none).
fn written_range(values: &[f32]) -> (f64, f64) {
    use rayon::prelude::*;
    let (lo, hi) = values
        .par_chunks(1 << 16)
        .map(|c| {
            c.iter()
                .filter(|v| v.is_finite())
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                })
        })
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    if lo <= hi {
        (f64::from(lo), f64::from(hi))
    } else {
        (0.0, 0.0)
    }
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
    fn report(
        &self,
        method: HdrMethod,
        units: usize,
        channels: usize,
        t0: f64,
        radiance: &[f32],
    ) -> HdrReport {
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
            written_range: written_range(radiance),
        }
    }
}
