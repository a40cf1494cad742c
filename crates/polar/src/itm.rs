//! Single-image inverse tone mapping (expansion operators): the baselines of the seed's Table II,
//! which expand one LDR picture — here one polarizer channel at one exposure — into HDR.
//!
//! Every operator first removes a display gamma, `x ← x^γ` per channel on values normalised to
//! [0, 1] (the seed: "γ = 1/0.8 = 1.25 for inverse gamma correction in all existing methods"), then
//! expands the luminance `L` (Rec. 709; grey pictures as they are) and puts the colour back with
//! `C_out = C·L_out/L`, following the HDR Toolbox (Banterle et al.), whose operators the seed ran:
//!
//! - [`ItmMethod::Linear`]: `L_out = M·L` — the inverse gamma alone, scaled to a peak `M`.
//! - [`ItmMethod::Landis`] (Landis 2002, HDR Toolbox `LandisEO`): values above a threshold `τ` are
//!   pushed towards `M·L` with a power-law blend, `w = ((L − τ)/(L_max − τ))^α`,
//!   `L_out = L(1 − w) + M·L·w`; below `τ`, `L_out = L`.
//! - [`ItmMethod::Akyuz`] (Akyüz et al. 2007, `AkyuzEO`, the seed's "AO"):
//!   `L_out = M·((L − L_min)/(L_max − L_min))^γ_a`.
//!
//! None of them knows the exposure time, so their output has no absolute scale; the scores of
//! `hdrkit_repro::Scorer` match it to the reference first.

use crate::error::{PolarError, Result};
use hdrkit_core::{CodeImage, Radiance};
use rayon::prelude::*;

/// A single-image expansion operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ItmMethod {
    /// Inverse gamma, then a linear scale to the peak.
    Linear,
    /// Landis 2002: power-law expansion of the values above a threshold.
    Landis,
    /// Akyüz et al. 2007: the normalised luminance through a gamma, scaled to the peak.
    Akyuz,
}

impl ItmMethod {
    /// Every operator, in the order of the reports.
    pub const ALL: [ItmMethod; 3] = [ItmMethod::Linear, ItmMethod::Landis, ItmMethod::Akyuz];

    /// Parses `linear`, `landis` (or `leo`) and `akyuz` (or `ao`), case-insensitive.
    pub fn parse(s: &str) -> Option<ItmMethod> {
        match s.trim().to_ascii_lowercase().as_str() {
            "linear" => Some(ItmMethod::Linear),
            "landis" | "leo" => Some(ItmMethod::Landis),
            "akyuz" | "ao" => Some(ItmMethod::Akyuz),
            _ => None,
        }
    }

    /// Name as accepted by [`ItmMethod::parse`].
    pub fn name(&self) -> &'static str {
        match self {
            ItmMethod::Linear => "linear",
            ItmMethod::Landis => "landis",
            ItmMethod::Akyuz => "akyuz",
        }
    }
}

/// Parameters of [`expand`], defaults from the seed and the HDR Toolbox.
#[derive(Clone, Debug, PartialEq)]
pub struct ItmParams {
    /// Display gamma removed first, `x^γ`. Default 1.25 (the seed's γ = 1/0.8). 1 for a linear
    /// camera's raw codes.
    pub gamma: f32,
    /// Peak `M` of the expansion (cd/m² in the HDR Toolbox, whose default for Landis and Akyüz
    /// is 3000). Default 3000. Only Landis's shape depends on it (its ratio to the unexpanded
    /// values below the threshold); for the other two it is a scale.
    pub max_output: f32,
    /// Landis's exponent α. Default 2 (`LandisEO`).
    pub landis_alpha: f32,
    /// Landis's threshold τ on the gamma-removed luminance, in (0, 1). Default 0.5 (`LandisEO`).
    pub landis_threshold: f32,
    /// Akyüz's exponent γ_a. Default 1 (linear; the paper found it preferred on an HDR display).
    pub akyuz_gamma: f32,
}

impl Default for ItmParams {
    fn default() -> Self {
        ItmParams {
            gamma: 1.25,
            max_output: 3000.0,
            landis_alpha: 2.0,
            landis_threshold: 0.5,
            akyuz_gamma: 1.0,
        }
    }
}

impl ItmParams {
    fn validate(&self) -> Result<()> {
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if pos(self.gamma)
            && pos(self.max_output)
            && pos(self.landis_alpha)
            && pos(self.akyuz_gamma)
            && self.landis_threshold > 0.0
            && self.landis_threshold < 1.0
        {
            Ok(())
        } else {
            Err(PolarError::Parameter(format!(
                "inverse tone mapping needs positive gamma, peak and exponents and a Landis \
                 threshold in (0, 1): {self:?}"
            )))
        }
    }
}

/// A picture's codes normalised to [0, 1] (`z / (2^bits − 1)`), the input of [`expand`].
pub fn codes_to_unit(codes: &CodeImage) -> Radiance {
    codes.normalized()
}

/// Expands an LDR picture (values in [0, 1], clamped; 1 or 3 channels, or any count whose
/// luminance is the channel mean) with `method`. A picture without any range (all values equal)
/// expands to zeros under Akyüz's normalisation.
pub fn expand(ldr: &Radiance, method: ItmMethod, p: &ItmParams) -> Result<Radiance> {
    p.validate()?;
    let g = p.gamma;
    let mut img = ldr.map(|&v| {
        let v = if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            0.0
        };
        v.powf(g)
    });
    let m = p.max_output;
    if method == ItmMethod::Linear {
        img.data_mut().par_iter_mut().for_each(|v| *v *= m);
        return Ok(img);
    }
    let lum = img.luminance();
    let (lmin, lmax) = lum
        .par_iter()
        .fold(|| (f32::INFINITY, 0f32), |(a, b), &l| (a.min(l), b.max(l)))
        .reduce(
            || (f32::INFINITY, 0f32),
            |x, y| (x.0.min(y.0), x.1.max(y.1)),
        );
    let out_l: Box<dyn Fn(f32) -> f32 + Sync> = match method {
        ItmMethod::Linear => unreachable!("handled above"),
        ItmMethod::Landis => {
            let (t, a) = (p.landis_threshold, p.landis_alpha);
            let span = lmax - t;
            Box::new(move |l| {
                if l >= t && span > 0.0 {
                    let w = ((l - t) / span).powf(a);
                    l * (1.0 - w) + m * l * w
                } else {
                    l
                }
            })
        }
        ItmMethod::Akyuz => {
            let (span, ga) = (lmax - lmin, p.akyuz_gamma);
            Box::new(move |l| {
                if span > 0.0 {
                    m * ((l - lmin) / span).powf(ga)
                } else {
                    0.0
                }
            })
        }
    };
    let ch = img.channels();
    img.data_mut()
        .par_chunks_mut(ch)
        .zip(lum.par_iter())
        .for_each(|(px, &l)| {
            let k = if l > 0.0 { out_l(l) / l } else { 0.0 };
            for v in px.iter_mut() {
                *v *= k;
            }
        });
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(v: Vec<f32>) -> Radiance {
        Radiance::from_vec(v.len(), 1, 1, v).unwrap()
    }

    #[test]
    fn linear_removes_the_gamma_and_scales() {
        let p = ItmParams::default();
        let out = expand(&grey(vec![0.0, 0.5, 1.0, 1.5]), ItmMethod::Linear, &p).unwrap();
        let want = [0.0, 3000.0 * 0.5f32.powf(1.25), 3000.0, 3000.0];
        for (a, b) in out.data().iter().zip(want) {
            assert!((a - b).abs() <= 1e-3 * b.max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn landis_follows_its_blend() {
        let p = ItmParams {
            gamma: 1.0,
            ..Default::default()
        };
        let x = vec![0.2, 0.5, 0.75, 0.9];
        let out = expand(&grey(x.clone()), ItmMethod::Landis, &p).unwrap();
        // τ = 0.5, L_max = 0.9, α = 2: w(0.75) = (0.25/0.4)², w(0.9) = 1.
        let w = (0.25f32 / 0.4).powi(2);
        let want = [0.2, 0.5, 0.75 * (1.0 - w) + 3000.0 * 0.75 * w, 3000.0 * 0.9];
        for (a, b) in out.data().iter().zip(want) {
            assert!((a - b).abs() <= 1e-4 * b, "{a} vs {b}");
        }
        // Monotone over the range.
        let ramp: Vec<f32> = (0..=100).map(|i| i as f32 / 100.0).collect();
        let o = expand(&grey(ramp), ItmMethod::Landis, &ItmParams::default()).unwrap();
        assert!(o.data().windows(2).all(|w| w[1] >= w[0]));
    }

    #[test]
    fn akyuz_normalises_between_min_and_max() {
        let p = ItmParams {
            gamma: 1.0,
            akyuz_gamma: 2.0,
            max_output: 100.0,
            ..Default::default()
        };
        let out = expand(&grey(vec![0.2, 0.4, 0.6]), ItmMethod::Akyuz, &p).unwrap();
        let want = [0.0, 100.0 * 0.25, 100.0];
        for (a, b) in out.data().iter().zip(want) {
            assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        }
        let flat = expand(&grey(vec![0.3; 4]), ItmMethod::Akyuz, &p).unwrap();
        assert!(flat.data().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn colour_ratios_survive_the_expansion() {
        let img = Radiance::from_vec(2, 1, 3, vec![0.9, 0.6, 0.3, 0.2, 0.1, 0.05]).unwrap();
        for m in ItmMethod::ALL {
            let out = expand(&img, m, &ItmParams::default()).unwrap();
            let g = img.map(|v| v.powf(1.25));
            for (o, i) in out.data().chunks(3).zip(g.data().chunks(3)) {
                if o[0] > 0.0 {
                    assert!((o[1] / o[0] - i[1] / i[0]).abs() < 1e-5, "{m:?}");
                    assert!((o[2] / o[0] - i[2] / i[0]).abs() < 1e-5, "{m:?}");
                }
            }
        }
    }

    #[test]
    fn names_parse_and_bad_parameters_fail() {
        for m in ItmMethod::ALL {
            assert_eq!(ItmMethod::parse(m.name()), Some(m));
        }
        assert_eq!(ItmMethod::parse("AO"), Some(ItmMethod::Akyuz));
        assert_eq!(ItmMethod::parse("nope"), None);
        let bad = ItmParams {
            landis_threshold: 1.0,
            ..Default::default()
        };
        assert!(expand(&grey(vec![0.5]), ItmMethod::Landis, &bad).is_err());
        let c = CodeImage::from_u8(2, 1, 1, vec![0, 255]).unwrap();
        assert_eq!(codes_to_unit(&c).data(), &[0.0, 1.0]);
    }
}
