//! Polarization from the neighbourhood for the planes path ([`HdrParams::fill_polarization`](super::HdrParams::fill_polarization),
//! [module docs](super)): the determined units' normalised Stokes, their normalised convolution
//! and the pull-push pyramid where its confidence is too low.

use super::kernel::{polarization_of, Kernel};
use super::params::{check_fill, FillParams};
use super::reference::Planes;
use crate::error::Result;
use hdrkit_core::filter::{gaussian_blur, pyr_down, pyr_up, Border};
use rayon::prelude::*;

/// Filled normalised Stokes per channel value (interleaved like the output), with the
/// confidence they were obtained at.
pub(super) struct Fill {
    pub(super) s1: Vec<f32>,
    pub(super) s2: Vec<f32>,
    pub(super) conf: Vec<f32>,
    pub(super) floor: f32,
}

impl Fill {
    /// `(d·cos 2θ, d·sin 2θ, d, θ)` at value `k`, or `None` below the confidence floor.
    #[inline]
    pub(super) fn at(&self, k: usize) -> Option<[f32; 4]> {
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

/// The neighbourhood fill (module docs): one pass for the determined units' `w·s₁, w·s₂, w`,
/// then per channel three σ-blurs and the pull-push. `None` when no unit is a candidate (two or
/// more pixels saturated or below the well-exposed band), so well-exposed frames pay one pass.
pub(super) fn fill_maps(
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

#[cfg(test)]
mod tests {
    use super::super::reference::tests::linear_codes;
    use super::super::{reconstruct, FillParams, HdrParams, CLIPPED_HIGH, VALID};
    use hdrkit_core::Response;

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
}
