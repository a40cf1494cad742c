//! The reconstruction's options ([`HdrParams`], [`FillParams`], [`HdrMethod`], [`Weighting`],
//! [`NoiseModel`]), their checks, and the validity flags of [`HdrResult`](super::HdrResult).

use crate::error::{PolarError, Result};

/// [`HdrResult::validity`](super::HdrResult::validity) value of a unit whose every channel had a well-exposed estimate.
pub const VALID: u8 = 0;
/// [`HdrResult::validity`](super::HdrResult::validity) value of a unit with a channel that only saturated pixels could have
/// measured: its radiance is a lower bound.
pub const CLIPPED_HIGH: u8 = 255;
/// [`HdrResult::validity`](super::HdrResult::validity) value of a unit with a channel too dark for any well-exposed estimate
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

/// Serialised as its [`HdrMethod::name`].
#[cfg(feature = "serde")]
impl serde::Serialize for HdrMethod {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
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

/// Parameters of [`reconstruct`](super::reconstruct).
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
    /// reconstruction). Ignored by [`reconstruct_with_polarization`](super::reconstruct_with_polarization).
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

/// The reconstruction's options as a user states them; each one left unset keeps
/// [`HdrParams`]'s default. [`HdrOptions::resolve`] refuses what does not apply.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HdrOptions {
    /// The estimate.
    pub method: Option<HdrMethod>,
    /// σ of the Gaussian weight on normalised codes.
    pub sigma: Option<f64>,
    /// The well-exposed band of normalised codes.
    pub well_exposed: Option<[f64; 2]>,
    /// The sample weights.
    pub weighting: Option<Weighting>,
    /// The noise weighting's full well, electrons (that weighting only).
    pub full_well: Option<f64>,
    /// The noise weighting's read noise, electrons (that weighting only).
    pub read_noise: Option<f64>,
    /// No polarization fill (the unit-alone reconstruction).
    pub no_fill: bool,
    /// σ of the polarization fill, units.
    pub fill_sigma: Option<f64>,
    /// The fill's confidence floor.
    pub fill_min_confidence: Option<f64>,
}

impl HdrOptions {
    /// The parameters these options ask for.
    pub fn resolve(&self) -> Result<HdrParams> {
        let d = HdrParams::default();
        let mut weighting = self.weighting.unwrap_or(d.weighting);
        match &mut weighting {
            Weighting::NoiseOptimal(m) => {
                m.full_well = self.full_well.unwrap_or(m.full_well);
                m.read_noise = self.read_noise.unwrap_or(m.read_noise);
            }
            other if self.full_well.is_some() || self.read_noise.is_some() => {
                return Err(PolarError::Parameter(format!(
                    "full well and read noise apply to the noise weighting, not {}",
                    other.name()
                )))
            }
            _ => {}
        }
        if self.no_fill && (self.fill_sigma.is_some() || self.fill_min_confidence.is_some()) {
            return Err(PolarError::Parameter(
                "the fill's sigma and confidence floor do not apply without the fill".into(),
            ));
        }
        let fill = FillParams::default();
        Ok(HdrParams {
            method: self.method.unwrap_or(d.method),
            sigma: self.sigma.unwrap_or(d.sigma),
            well_exposed: self.well_exposed.unwrap_or(d.well_exposed),
            weighting,
            fill_polarization: (!self.no_fill).then(|| FillParams {
                sigma: self.fill_sigma.unwrap_or(fill.sigma),
                min_confidence: self.fill_min_confidence.unwrap_or(fill.min_confidence),
                ..fill
            }),
            ..d
        })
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

/// Largest [`FillParams::sigma`]: wider reach comes from the pull-push levels (each doubles
/// it), while the Gaussian's cost per unit grows with σ (a 385-tap kernel at 64).
pub const MAX_FILL_SIGMA: f64 = 64.0;

/// Fails on fill parameters outside their domain.
pub(super) fn check_fill(fp: &FillParams) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_resolve_over_the_defaults_and_refuse_what_does_not_apply() {
        assert_eq!(
            HdrOptions::default().resolve().unwrap(),
            HdrParams::default()
        );
        let noise = HdrOptions {
            weighting: Some(Weighting::NoiseOptimal(NoiseModel::default())),
            full_well: Some(9000.0),
            no_fill: true,
            ..Default::default()
        }
        .resolve()
        .unwrap();
        match noise.weighting {
            Weighting::NoiseOptimal(m) => assert_eq!(m.full_well, 9000.0),
            w => panic!("{w:?}"),
        }
        assert_eq!(noise.fill_polarization, None);
        let seed = HdrOptions {
            weighting: Some(Weighting::Seed),
            read_noise: Some(2.0),
            ..Default::default()
        };
        assert!(seed.resolve().unwrap_err().to_string().contains("not seed"));
        let unfilled = HdrOptions {
            no_fill: true,
            fill_sigma: Some(3.0),
            ..Default::default()
        };
        assert!(unfilled.resolve().is_err());
    }
}
