//! The documented range of every operator parameter, checked before any work.
//!
//! The operators themselves never fail on odd parameters: a key of ∞ or a saturation of NaN
//! just gives a uniform picture. Each parameter type's `validate` refuses such values with the
//! parameter's name, its value and its range, so a caller can stop before mapping anything.

use thiserror::Error;

use crate::{
    ClaheParams, ClaheTonemapParams, ContrastProcessing, DevlinParams, DragoParams, Encoding,
    ExposureParams, Mantiuk06Params, ReinhardLocalParams, ReinhardParams, RetinaParams,
};

/// A parameter outside its documented range.
#[derive(Debug, Error, PartialEq)]
#[error("{name} = {value} is outside its range: {range}")]
pub struct ParamError {
    /// The parameter's name (its field name).
    pub name: &'static str,
    /// The value given.
    pub value: String,
    /// The range, in words.
    pub range: &'static str,
}

/// A parameter set whose values can be checked against their documented ranges.
pub trait Validate {
    /// `Ok` when every value is within its range; otherwise the first one that is not.
    fn validate(&self) -> Result<(), ParamError>;
}

/// Largest colour saturation exponent accepted: `(C/L)^s` beyond this only saturates to the
/// primaries.
pub const MAX_SATURATION: f32 = 10.0;

fn fail(name: &'static str, value: impl ToString, range: &'static str) -> ParamError {
    ParamError {
        name,
        value: value.to_string(),
        range,
    }
}

/// `value` finite and `> 0`.
fn positive(name: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(fail(name, value, "a finite number > 0"))
    }
}

/// `value` finite and within `[lo, hi]`.
fn within(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    range: &'static str,
) -> Result<(), ParamError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(fail(name, value, range))
    }
}

fn saturation(value: f32) -> Result<(), ParamError> {
    within(
        "saturation",
        value.into(),
        0.0,
        MAX_SATURATION.into(),
        "0 ..= 10",
    )
}

fn white(value: Option<f32>) -> Result<(), ParamError> {
    value.map_or(Ok(()), |w| positive("white", w.into()))
}

/// A gamma must be finite and positive.
impl Validate for Encoding {
    fn validate(&self) -> Result<(), ParamError> {
        match *self {
            Encoding::Gamma(g) => positive("gamma", g.into()),
            _ => Ok(()),
        }
    }
}

/// Key, white and δ positive and finite.
impl Validate for ReinhardParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("key", self.key.into())?;
        white(self.white)?;
        positive("delta", self.delta.into())
    }
}

/// Key, φ, ε, white and δ positive and finite; 1..=32 scales of ratio in (1, 4].
impl Validate for ReinhardLocalParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("key", self.key.into())?;
        within("phi", self.phi.into(), 0.0, 1e3, "0 ..= 1000")?;
        positive("epsilon", self.epsilon.into())?;
        if !(1..=32).contains(&self.scales) {
            return Err(fail("scales", self.scales, "1 ..= 32"));
        }
        if !(self.ratio.is_finite() && self.ratio > 1.0 && self.ratio <= 4.0) {
            return Err(fail("ratio", self.ratio, "1 < ratio <= 4"));
        }
        white(self.white)?;
        positive("delta", self.delta.into())
    }
}

/// Intensity in [−8, 8], adaptations in [0, 1], contrast in (0, 1], δ positive.
impl Validate for DevlinParams {
    fn validate(&self) -> Result<(), ParamError> {
        within("intensity", self.intensity.into(), -8.0, 8.0, "-8 ..= 8")?;
        within("light_adapt", self.light_adapt.into(), 0.0, 1.0, "0 ..= 1")?;
        within("color_adapt", self.color_adapt.into(), 0.0, 1.0, "0 ..= 1")?;
        if let Some(m) = self.contrast {
            if !(m.is_finite() && m > 0.0 && m <= 1.0) {
                return Err(fail("contrast", m, "0 < contrast <= 1 (0.3 ..= 1 useful)"));
            }
        }
        positive("delta", self.delta.into())
    }
}

/// Bias in (0, 1), display maximum, exposure and δ positive, saturation in [0, 10].
impl Validate for DragoParams {
    fn validate(&self) -> Result<(), ParamError> {
        if !(self.bias.is_finite() && self.bias > 0.0 && self.bias < 1.0) {
            return Err(fail("bias", self.bias, "0 < bias < 1 (0.7 ..= 0.9 useful)"));
        }
        positive("ld_max", self.ld_max.into())?;
        positive("exposure", self.exposure.into())?;
        positive("delta", self.delta.into())?;
        saturation(self.saturation)
    }
}

/// Exposure within ±64 stops, target in (0, 1], δ positive.
impl Validate for ExposureParams {
    fn validate(&self) -> Result<(), ParamError> {
        within("ev", self.ev.into(), -64.0, 64.0, "-64 ..= 64 stops")?;
        if !(self.target.is_finite() && self.target > 0.0 && self.target <= 1.0) {
            return Err(fail("target", self.target, "0 < target <= 1"));
        }
        positive("delta", self.delta.into())
    }
}

/// Contrast factor in (0, 10], saturation in [0, 10], positive iteration limit, tolerance
/// and display range, cut percent in [0, 50).
impl Validate for Mantiuk06Params {
    fn validate(&self) -> Result<(), ParamError> {
        let factor = match self.processing {
            ContrastProcessing::Mapping { factor }
            | ContrastProcessing::Equalization { factor } => factor,
        };
        if !(factor.is_finite() && factor > 0.0 && factor <= 10.0) {
            return Err(fail("contrast", factor, "0 < contrast <= 10"));
        }
        saturation(self.saturation)?;
        if self.max_iterations == 0 || self.max_iterations > 100_000 {
            return Err(fail("max_iterations", self.max_iterations, "1 ..= 100000"));
        }
        positive("tolerance", self.tolerance.into())?;
        if self.min_level_size < 1 {
            return Err(fail("min_level_size", self.min_level_size, ">= 1"));
        }
        positive("display_range", self.display_range.into())?;
        if !(self.cut_percent.is_finite() && (0.0..50.0).contains(&self.cut_percent)) {
            return Err(fail("cut_percent", self.cut_percent, "0 <= cut < 50"));
        }
        Ok(())
    }
}

/// σs, γ positive; k, global weight non-negative; 0 ≤ t_low < t_high ≤ 1; saturation in
/// [0, 10].
impl Validate for RetinaParams {
    fn validate(&self) -> Result<(), ParamError> {
        within("sigma_h", self.sigma_h, 1e-3, 1e3, "0.001 ..= 1000 pixels")?;
        within("sigma_a", self.sigma_a, 1e-3, 1e3, "0.001 ..= 1000 pixels")?;
        within("k", self.k.into(), 0.0, 1e6, "0 ..= 1e6")?;
        within("global", self.global.into(), 0.0, 1e6, "0 ..= 1e6")?;
        positive("gamma", self.gamma.into())?;
        if !(self.t_low.is_finite()
            && self.t_high.is_finite()
            && 0.0 <= self.t_low
            && self.t_low < self.t_high
            && self.t_high <= 1.0)
        {
            return Err(fail(
                "t_low, t_high",
                format!("{}, {}", self.t_low, self.t_high),
                "0 <= t_low < t_high <= 1",
            ));
        }
        saturation(self.saturation)
    }
}

/// Clip limit finite and non-negative (0 disables clipping); tiles at least 1×1 (the
/// tile count against the image size is checked by the operator).
impl Validate for ClaheParams {
    fn validate(&self) -> Result<(), ParamError> {
        within(
            "clip_limit",
            self.clip_limit,
            0.0,
            f64::MAX,
            "a finite number >= 0",
        )?;
        if self.tiles.0 == 0 || self.tiles.1 == 0 {
            return Err(fail(
                "tiles",
                format!("{}x{}", self.tiles.0, self.tiles.1),
                "at least 1x1",
            ));
        }
        Ok(())
    }
}

/// Percentiles 0 ≤ low < high ≤ 100, a valid display encoding, saturation in [0, 10].
impl Validate for ClaheTonemapParams {
    fn validate(&self) -> Result<(), ParamError> {
        let (lo, hi) = self.range_pct;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi && hi <= 100.0) {
            return Err(fail(
                "range_pct",
                format!("{lo}, {hi}"),
                "0 <= low < high <= 100",
            ));
        }
        self.display.validate()?;
        saturation(self.saturation)
    }
}

/// `gamma` of [`crate::gamma_minmax`]: finite and positive.
pub fn validate_gamma(gamma: f32) -> Result<(), ParamError> {
    positive("gamma", gamma.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ReinhardParams::default().validate().unwrap();
        ReinhardLocalParams::default().validate().unwrap();
        DevlinParams::default().validate().unwrap();
        DragoParams::default().validate().unwrap();
        ExposureParams::default().validate().unwrap();
        Mantiuk06Params::default().validate().unwrap();
        RetinaParams::default().validate().unwrap();
        ClaheParams::default().validate().unwrap();
        ClaheTonemapParams::default().validate().unwrap();
        Encoding::Gamma(2.2).validate().unwrap();
    }

    #[test]
    fn non_finite_and_out_of_range_values_are_named() {
        let e = ReinhardParams {
            key: f32::INFINITY,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.name, "key");
        let e = DevlinParams {
            intensity: 100.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("intensity = 100"), "{e}");
        assert!(Encoding::Gamma(f32::INFINITY).validate().is_err());
        assert!(DragoParams {
            saturation: f32::NAN,
            ..Default::default()
        }
        .validate()
        .is_err());
        assert!(RetinaParams {
            t_low: 0.5,
            t_high: 0.5,
            ..Default::default()
        }
        .validate()
        .is_err());
        assert!(validate_gamma(0.0).is_err());
    }
}
