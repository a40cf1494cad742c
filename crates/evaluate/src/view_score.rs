//! The stereo seed's score of an HDR view against a reference (§4.2.2, Fig. 4.6): both shown on
//! its linear HDR display (0.03–2500 cd/m², the reference's maximum at the top), then a PU21
//! metric (banding + glare variant) on the displayed luminance.

use crate::error::Result;
use hdrkit_core::Radiance;
use hdrkit_metrics::{pu21_psnr, pu21_ssim, LinearHdrDisplay, Pu21Variant};

/// How an HDR view is scored against its reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum ViewMetric {
    /// PU21-SSIM (higher is better, 1 = identical; the seed's choice and the default).
    #[default]
    Pu21Ssim,
    /// PU21-PSNR in dB (higher is better).
    Pu21Psnr,
}

hdrkit_core::named_enum!(ViewMetric, "view metric", {
    Pu21Ssim => "pu21-ssim",
    Pu21Psnr => "pu21-psnr",
});

impl ViewMetric {
    /// The score's name with its unit, for tables and plots.
    pub fn label(self) -> &'static str {
        match self {
            ViewMetric::Pu21Ssim => "PU21-SSIM",
            ViewMetric::Pu21Psnr => "PU21-PSNR dB",
        }
    }

    /// Decimals that show the score's meaningful differences.
    pub fn decimals(self) -> usize {
        match self {
            ViewMetric::Pu21Ssim => 3,
            ViewMetric::Pu21Psnr => 1,
        }
    }

    /// Whether a higher score is better (true of both).
    pub fn higher_is_better(self) -> bool {
        true
    }

    /// The score of `test` against `reference` (same size and channels).
    pub fn score(self, reference: &Radiance, test: &Radiance) -> Result<f64> {
        let (r, t) = LinearHdrDisplay::default().apply_pair_srgb(reference, test)?;
        Ok(match self {
            ViewMetric::Pu21Ssim => pu21_ssim(&r, &t, Pu21Variant::BandingGlare)?,
            ViewMetric::Pu21Psnr => pu21_psnr(&r, &t, Pu21Variant::BandingGlare, true)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(k: f32) -> Radiance {
        let v = (0..64 * 64 * 3)
            .map(|i| k * (1.0 + (i % 97) as f32))
            .collect();
        Radiance::from_vec(64, 64, 3, v).unwrap()
    }

    #[test]
    fn a_view_scores_best_against_itself() {
        let r = ramp(1.0);
        let mut worse = r.clone();
        worse
            .data_mut()
            .iter_mut()
            .step_by(5)
            .for_each(|v| *v *= 3.0);
        for m in ViewMetric::ALL {
            let same = m.score(&r, &r).unwrap();
            let other = m.score(&r, &worse).unwrap();
            assert!(same > other, "{m}: {same} vs {other}");
        }
        assert!((ViewMetric::Pu21Ssim.score(&r, &r).unwrap() - 1.0).abs() < 1e-6);
        assert_eq!("PU21-PSNR".parse::<ViewMetric>(), Ok(ViewMetric::Pu21Psnr));
    }
}
