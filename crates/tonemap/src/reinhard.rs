//! Reinhard, Stark, Shirley & Ferwerda 2002, "Photographic tone reproduction", global operator
//! (REFERENCE §5.1). Note: OpenCV's `TonemapReinhard` is the different 2005 Reinhard–Devlin operator.

use crate::apply_luminance;
use crate::reinhard_local::{clean_luminance, log_average, reinhard_auto_key, reinhard_auto_white};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// Parameters of [`reinhard_global`] with the paper's defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct ReinhardParams {
    /// Key `a`: the display value the log-average luminance is mapped to before compression.
    /// Paper default 0.18 (0.09 low-key … 0.36/0.72 high-key).
    pub key: f32,
    /// White point `L_white` in scaled luminance units (the smallest luminance mapped to pure
    /// white). `None`: the largest scaled luminance, so the maximum maps to exactly 1 (the paper's
    /// default; pfstools does the same).
    pub white: Option<f32>,
    /// δ in the log-average `exp(mean ln(δ + L))`, keeping black pixels finite. Default 1e-6
    /// (HDR Toolbox; pfstools uses 1e-5).
    pub delta: f32,
    /// Estimate the key from the image (Reinhard JGT 2002, [`reinhard_auto_key`](crate::reinhard_auto_key))
    /// instead of `key`. Default false.
    pub auto_key: bool,
    /// Use the JGT 2002 white point ([`reinhard_auto_white`](crate::reinhard_auto_white)) instead of
    /// `white`. Default false.
    pub auto_white: bool,
}

impl Default for ReinhardParams {
    fn default() -> Self {
        ReinhardParams {
            key: 0.18,
            white: None,
            delta: 1e-6,
            auto_key: false,
            auto_white: false,
        }
    }
}

/// Figures of one application.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ReinhardReport {
    /// Log-average world luminance L̄_w.
    pub log_average: f64,
    /// White point used, in scaled units.
    pub white: f64,
    /// Key used (the fixed one or the estimate).
    pub key: f64,
}

/// `L = (a/L̄_w)·L_w`, `L_d = L(1 + L/L_white²)/(1 + L)`, colours scaled with the luminance.
/// Non-finite and negative luminances are treated as 0.
pub fn reinhard_global(img: &Radiance, p: &ReinhardParams) -> (Radiance, ReinhardReport) {
    let lum = clean_luminance(img);
    let log_average = log_average(&lum, p.delta);
    let key = if p.auto_key {
        reinhard_auto_key(&lum, p.delta) as f64
    } else {
        p.key as f64
    };
    let scale = key / log_average;
    let max_scaled = lum.par_iter().copied().reduce(|| 0.0, f32::max) as f64 * scale;
    let white = if p.auto_white {
        reinhard_auto_white(&lum) as f64
    } else {
        p.white.map(f64::from).unwrap_or(max_scaled)
    }
    .max(f64::MIN_POSITIVE);
    let inv_w2 = 1.0 / (white * white);
    let out_l: Vec<f32> = lum
        .par_iter()
        .map(|&l| {
            let s = l as f64 * scale;
            (s * (1.0 + s * inv_w2) / (1.0 + s)) as f32
        })
        .collect();
    (
        apply_luminance(img, &lum, &out_l),
        ReinhardReport {
            log_average,
            white,
            key,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_average_maps_to_the_key_and_max_to_white() {
        // Luminances 1, 4, 16 (grey): log-average 4.
        let img = Radiance::from_vec(3, 1, 1, vec![1.0, 4.0, 16.0]).unwrap();
        let (out, rep) = reinhard_global(
            &img,
            &ReinhardParams {
                delta: 0.0,
                ..Default::default()
            },
        );
        assert!((rep.log_average - 4.0).abs() < 1e-6);
        let a = 0.18f64;
        let w = 16.0 * a / 4.0;
        let expect_mid = a * (1.0 + a / (w * w)) / (1.0 + a);
        assert!(
            (out.data()[1] as f64 - expect_mid).abs() < 1e-6,
            "{:?}",
            out.data()
        );
        assert!((out.data()[2] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn colour_ratios_are_kept() {
        let img = Radiance::from_vec(1, 1, 3, vec![2.0, 1.0, 0.5]).unwrap();
        let (out, _) = reinhard_global(&img, &ReinhardParams::default());
        let d = out.data();
        assert!((d[0] / d[1] - 2.0).abs() < 1e-5 && (d[1] / d[2] - 2.0).abs() < 1e-5);
    }
}
