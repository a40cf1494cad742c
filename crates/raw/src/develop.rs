//! From a RAW bracket to a scene-linear colour radiance map: merge on the CFA, demosaic, white
//! balance, colour matrix — or demosaic each frame first and merge the colour images. Both
//! orders give the same scale (see [`crate::merge`]).

use hdrkit_core::Radiance;
use rayon::prelude::*;
use serde::Serialize;

use crate::colour::{ColourSpace, ColourTransform};
use crate::demosaic::{demosaic, Demosaic};
use crate::error::Result;
use crate::frame::{Bayer, RawFrame};
use crate::merge::{
    first_pass_row, fit_noise, merge_raw, Bracket, RawMergeOptions, RawMergeReport, RawMerged,
    RawNoiseSource,
};

/// Whether the bracket is merged on the CFA and then demosaiced, or each frame is demosaiced
/// and the colour images merged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// Merge the CFA, then demosaic once: every site's estimate is a measurement, the noise
    /// model applies exactly and the demosaicing sees the merged, low-noise CFA (the default).
    #[default]
    MergeFirst,
    /// Demosaic every frame, then merge: what pipelines that develop each frame do. A frame's
    /// pixel counts only where no site the demosaicing read is clipped.
    DemosaicFirst,
}

hdrkit_core::named_enum!(Order, "RAW merge order", {
    MergeFirst => "merge-first",
    DemosaicFirst => "demosaic-first",
});

/// Options of [`develop_bracket`] after the merge.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DevelopOptions {
    /// Demosaicing method. Default: Hamilton–Adams.
    pub demosaic: Demosaic,
    /// Output colour space. Default: linear sRGB (Rec. 709 primaries, D65).
    pub space: ColourSpace,
    /// Merge order. Default: merge first.
    pub order: Order,
}

/// A developed bracket.
#[derive(Clone, Debug)]
pub struct Developed {
    /// Scene-linear radiance, 3 channels in `transform.space`, on the scale of [`crate::merge`]
    /// (a neutral surface reads its green raw signal in every channel).
    pub radiance: Radiance,
    /// Per value, the variance of the estimate: the CFA variance demosaiced bilinearly (merge
    /// first) or the merged per-frame estimates' (demosaic first), carried through the white
    /// balance and matrix without covariances. +∞ where every frame clipped.
    pub variance: Radiance,
    /// The colour transform applied.
    pub transform: ColourTransform,
    /// What the merge found.
    pub report: RawMergeReport,
    /// The merged CFA (merge first only): what a DNG output holds.
    pub cfa: Option<RawMerged>,
}

impl Developed {
    /// The uncertainty of every value as `kind`: the variance, or the relative standard error
    /// σ/x (+∞ where the estimate is not positive or every frame clipped).
    pub fn uncertainty(&self, kind: hdrkit_merge::UncertaintyKind) -> Radiance {
        let mut map = self.variance.clone();
        if kind == hdrkit_merge::UncertaintyKind::Relative {
            hdrkit_merge::to_relative(map.data_mut(), self.radiance.data());
        }
        map
    }
}

/// Merges and develops a RAW bracket. `progress(done, total)` follows the merge.
pub fn develop_bracket(
    frames: &[RawFrame],
    merge: &RawMergeOptions,
    develop: &DevelopOptions,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Developed> {
    // Fail on the colour metadata before the work.
    if let Some(f) = frames.first() {
        ColourTransform::new(&f.info, develop.space)?;
    }
    match develop.order {
        Order::MergeFirst => {
            let merged = merge_raw(frames, merge, progress)?;
            let (radiance, variance, transform) = develop_cfa(&merged, develop)?;
            Ok(Developed {
                radiance,
                variance,
                transform,
                report: merged.report.clone(),
                cfa: Some(merged),
            })
        }
        Order::DemosaicFirst => demosaic_first(frames, merge, develop, progress),
    }
}

/// Demosaics a merged CFA and applies the colour transform; returns radiance, variance and the
/// transform.
pub fn develop_cfa(
    merged: &RawMerged,
    opts: &DevelopOptions,
) -> Result<(Radiance, Radiance, ColourTransform)> {
    let transform = ColourTransform::new(&merged.info, opts.space)?;
    let mut radiance = demosaic(
        &merged.radiance,
        merged.width,
        merged.height,
        merged.cfa,
        opts.demosaic,
    )?;
    transform.apply(&mut radiance)?;
    // Bilinear weights are non-negative, so the interpolated variance stays a variance.
    let mut variance = demosaic(
        &merged.variance,
        merged.width,
        merged.height,
        merged.cfa,
        Demosaic::Bilinear,
    )?;
    apply_to_variance(&transform, &mut variance);
    Ok((radiance, variance, transform))
}

/// `Var(out_c) = Σ_k (M_ck · wb_k)² Var(cam_k)`.
fn apply_to_variance(t: &ColourTransform, variance: &mut Radiance) {
    let mut m2 = [[0f64; 3]; 3];
    for (c, row) in m2.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = (t.matrix[c][k] * t.white_balance[k]).powi(2);
        }
    }
    variance.data_mut().par_chunks_mut(3).for_each(|p| {
        let v = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
        for (c, out) in p.iter_mut().enumerate() {
            *out = (m2[c][0] * v[0] + m2[c][1] * v[1] + m2[c][2] * v[2]) as f32;
        }
    });
}

/// Radius (pixels) of the neighbourhood a demosaicing method reads.
fn support(method: Demosaic) -> usize {
    match method {
        Demosaic::Bilinear => 1,
        Demosaic::HamiltonAdams => 3,
    }
}

/// Per pixel, whether any site within `r` of it is clipped in `f`.
fn clipped_near(f: &RawFrame, clip: &[f32; 4], limit_code: &[f32; 4], r: usize) -> Vec<bool> {
    let (w, h) = (f.width, f.height);
    let mut bad = vec![false; w * h];
    bad.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, b) in row.iter_mut().enumerate() {
            let s = Bayer::site(x, y);
            let z = f32::from(f.data[y * w + x]);
            *b = z >= clip[s] || z >= limit_code[s];
        }
    });
    // Horizontal then vertical dilation.
    let horizontal: Vec<bool> = (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let row = &bad[y * w..(y + 1) * w];
            (0..w).map(move |x| {
                row[x.saturating_sub(r)..(x + r + 1).min(w)]
                    .iter()
                    .any(|&b| b)
            })
        })
        .collect();
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let (lo, hi) = (y.saturating_sub(r), (y + r + 1).min(h));
            let horizontal = &horizontal;
            (0..w).map(move |x| (lo..hi).any(|yy| horizontal[yy * w + x]))
        })
        .collect()
}

fn demosaic_first(
    frames: &[RawFrame],
    opts: &RawMergeOptions,
    develop: &DevelopOptions,
    progress: hdrkit_core::Progress<'_>,
) -> Result<Developed> {
    let bracket = Bracket::new(frames, opts)?;
    let transform = ColourTransform::new(&frames[0].info, develop.space)?;
    let (w, h) = (frames[0].width, frames[0].height);
    let n = w * h;
    // The noise model, as merge-first finds it (from the CFA).
    let noise = match opts.noise {
        RawNoiseSource::Given(m) => m,
        RawNoiseSource::Fit => {
            let mut first = vec![0f32; n];
            first
                .par_chunks_mut(w)
                .enumerate()
                .for_each(|(y, out)| first_pass_row(&bracket, y, out));
            fit_noise(&bracket, &first)
        }
    };
    let floor = noise.read * noise.read + bracket.quant;
    let r = support(develop.demosaic);
    let passes = opts.passes.max(1);
    let total = (passes + 1) as u64;
    let mut estimate = vec![0f32; 3 * n];
    let mut variance = vec![f32::INFINITY; 3 * n];
    // Pass 0: Σ e·X / Σ e over usable frames (photon noise); then inverse-variance passes.
    for pass in 0..=passes {
        let mut sw = vec![0f64; 3 * n];
        let mut swx = vec![0f64; 3 * n];
        for (f, l) in frames.iter().zip(&bracket.levels) {
            let mut x = vec![0f32; n];
            x.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                for (xx, o) in row.iter_mut().enumerate() {
                    let s = Bayer::site(xx, y);
                    let z = f32::from(f.data[y * w + xx]);
                    *o = ((f64::from(z - l.black[s]) * bracket.inv_range) / l.e) as f32;
                }
            });
            let rgb = demosaic(&x, w, h, f.cfa, develop.demosaic)?;
            let limit_code: [f32; 4] = std::array::from_fn(|s| {
                (f64::from(l.black[s]) + l.limit[s] / bracket.inv_range) as f32
            });
            let bad = clipped_near(f, &l.clip, &limit_code, r);
            sw.par_chunks_mut(3)
                .zip(swx.par_chunks_mut(3))
                .zip(rgb.data().par_chunks(3))
                .zip(estimate.par_chunks(3))
                .zip(bad.par_iter())
                .for_each(|((((sw, swx), v), est), &bad)| {
                    if bad {
                        return;
                    }
                    for c in 0..3 {
                        let wt = if pass == 0 {
                            l.e
                        } else {
                            let xhat = f64::from(est[c]).max(0.0);
                            l.e * l.e / (noise.shot * xhat * l.e + floor)
                        };
                        sw[c] += wt;
                        swx[c] += wt * f64::from(v[c]);
                    }
                });
        }
        let saturated: Vec<f32> = (0..4)
            .map(|s| {
                let l = &bracket.levels[bracket.shortest];
                ((f64::from(l.clip[s]) - f64::from(l.black[s])) * bracket.inv_range / l.e) as f32
            })
            .collect();
        estimate
            .par_chunks_mut(3)
            .zip(variance.par_chunks_mut(3))
            .enumerate()
            .for_each(|(i, (est, var))| {
                for c in 0..3 {
                    let (a, b) = (sw[3 * i + c], swx[3 * i + c]);
                    if a > 0.0 {
                        est[c] = (b / a) as f32;
                        var[c] = if pass == 0 {
                            f32::INFINITY
                        } else {
                            (1.0 / a) as f32
                        };
                    } else {
                        // Clipped in every frame: the shortest frame's clip level of this
                        // colour (a lower bound).
                        let s = colour_site(frames[0].cfa, c);
                        est[c] = saturated[s];
                        var[c] = f32::INFINITY;
                    }
                }
            });
        progress(pass as u64 + 1, total);
    }
    let mut radiance = Radiance::from_vec(w, h, 3, estimate)?;
    let mut variance = Radiance::from_vec(w, h, 3, variance)?;
    transform.apply(&mut radiance)?;
    apply_to_variance(&transform, &mut variance);
    let saturated_everywhere = variance.data().iter().filter(|v| v.is_infinite()).count();
    Ok(Developed {
        radiance,
        variance,
        transform,
        report: RawMergeReport {
            frames: bracket.reports,
            noise,
            noise_fitted: matches!(opts.noise, RawNoiseSource::Fit),
            saturated_everywhere,
            scale: crate::merge::SCALE.into(),
        },
        cfa: None,
    })
}

/// A site of colour channel `c` in the pattern.
fn colour_site(bayer: Bayer, c: usize) -> usize {
    bayer
        .sites()
        .iter()
        .position(|s| s.index() == c)
        .unwrap_or(0)
}
