//! SSIM, the structural similarity index of Wang, Bovik, Sheikh & Simoncelli (IEEE TIP 2004).
//!
//! `SSIM = ((2μxμy + C1)(2σxy + C2)) / ((μx² + μy² + C1)(σx² + σy² + C2))` with local
//! statistics under a normalised Gaussian window (11×11, σ = 1.5), population (1/N) moments,
//! `C1 = (K1·L)²`, `C2 = (K2·L)²`, and the mean over the *valid* map (windows wholly inside the
//! image, Wang's `filter2(..., 'valid')`). This equals scikit-image's
//! `structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
//! data_range=L)`, which crops `(11−1)/2` pixels each side before averaging. Colour images give
//! the mean of the per-channel SSIMs (skimage's `channel_axis=-1`); SSIM of luminance is the
//! caller's choice (pass a one-channel image). MATLAB's built-in `ssim` differs: it averages the
//! full map with replicated borders.

use crate::{check_pair, planes, MetricsError, Result};
use hdrkit_core::filter::{convolve_separable, gaussian_kernel, Border};
use hdrkit_core::Radiance;
use rayon::prelude::*;

/// SSIM settings; the defaults are Wang's, with a data range of 1 (unit floats).
#[derive(Clone, Debug, PartialEq)]
pub struct SsimParams {
    /// Dynamic range `L` of the values (255 for 8-bit codes, 1 for unit floats, 256 for PU21).
    pub data_range: f64,
    /// `K1` of `C1 = (K1·L)²` (0.01).
    pub k1: f64,
    /// `K2` of `C2 = (K2·L)²` (0.03).
    pub k2: f64,
    /// Gaussian window σ in pixels (1.5).
    pub sigma: f64,
    /// Window radius (5: an 11×11 window; skimage's `truncate=3.5` gives the same for σ 1.5).
    pub radius: usize,
    /// Wang's automatic downsampling (`ssim.m`): average `f×f` boxes with a symmetric border and
    /// keep every `f`-th pixel, `f = max(1, round(min(H, W)/256))`, before SSIM. Off by default
    /// (skimage and most libraries do not downsample).
    pub downsample: bool,
}

impl Default for SsimParams {
    fn default() -> Self {
        SsimParams {
            data_range: 1.0,
            k1: 0.01,
            k2: 0.03,
            sigma: 1.5,
            radius: 5,
            downsample: false,
        }
    }
}

impl SsimParams {
    /// Wang's defaults with data range `l`.
    pub fn with_range(l: f64) -> Self {
        SsimParams {
            data_range: l,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<()> {
        let ok = self.data_range > 0.0
            && self.data_range.is_finite()
            && self.k1 >= 0.0
            && self.k2 >= 0.0
            && self.sigma > 0.0
            && self.sigma.is_finite();
        if ok {
            Ok(())
        } else {
            Err(MetricsError::Parameter(format!(
                "SSIM needs data_range > 0, K1, K2 >= 0 and sigma > 0: {self:?}"
            )))
        }
    }
}

/// SSIM of a pair.
#[derive(Clone, Debug)]
pub struct Ssim {
    /// Mean SSIM (the mean of `per_channel`).
    pub mean: f64,
    /// Mean of the valid map, per channel.
    pub per_channel: Vec<f64>,
    /// The valid SSIM map, `(W' − 2r) × (H' − 2r)` with the input's channels (W', H': after the
    /// optional downsampling), for pictures.
    pub map: Radiance,
    /// The downsampling factor used (1 unless [`SsimParams::downsample`]).
    pub factor: usize,
}

/// SSIM of `test` against `reference` (same size, finite). Fails when the (downsampled) image is
/// smaller than the window.
pub fn ssim(reference: &Radiance, test: &Radiance, params: &SsimParams) -> Result<Ssim> {
    check_pair(reference, test)?;
    params.validate()?;
    let (w, h, c) = (reference.width(), reference.height(), reference.channels());
    let factor = if params.downsample {
        ((w.min(h) as f64 / 256.0).round() as usize).max(1)
    } else {
        1
    };
    let (pa, pb) = (planes(reference), planes(test));
    let mut per_channel = Vec::with_capacity(c);
    let mut maps = Vec::with_capacity(c);
    let (mut vw, mut vh) = (0, 0);
    for (a, b) in pa.iter().zip(&pb) {
        let (a2, b2, w2, h2) = if factor > 1 {
            let (a2, w2, h2) = box_decimate(a, w, h, factor);
            let (b2, _, _) = box_decimate(b, w, h, factor);
            (a2, b2, w2, h2)
        } else {
            (a.clone(), b.clone(), w, h)
        };
        let s = ssim_plane(&a2, &b2, w2, h2, params, true)?;
        per_channel.push(s.ssim_mean);
        (vw, vh) = (s.width, s.height);
        maps.push(s.map);
    }
    let mut data = vec![0f32; vw * vh * c];
    for (k, m) in maps.iter().enumerate() {
        for (i, v) in m.iter().enumerate() {
            data[i * c + k] = *v;
        }
    }
    let map = Radiance::from_vec(vw, vh, c, data).expect("map size");
    Ok(Ssim {
        mean: per_channel.iter().sum::<f64>() / c as f64,
        per_channel,
        map,
        factor,
    })
}

/// Statistics of one plane pair over the valid region.
pub(crate) struct PlaneSsim {
    /// Mean of `l·cs`.
    pub ssim_mean: f64,
    /// Mean of `cs` alone (MS-SSIM's contrast–structure term).
    pub cs_mean: f64,
    /// The valid `l·cs` map (empty unless asked for).
    pub map: Vec<f32>,
    /// Valid width.
    pub width: usize,
    /// Valid height.
    pub height: usize,
}

/// SSIM and CS means of two `w × h` planes over the valid region.
pub(crate) fn ssim_plane(
    a: &[f32],
    b: &[f32],
    w: usize,
    h: usize,
    params: &SsimParams,
    want_map: bool,
) -> Result<PlaneSsim> {
    let r = params.radius;
    let win = 2 * r + 1;
    if w < win || h < win {
        return Err(MetricsError::TooSmall {
            width: w,
            height: h,
            why: format!("the SSIM window is {win}x{win}"),
        });
    }
    let k = gaussian_kernel(params.sigma, r);
    // Moments are blurred in f32: shifting by the common mean first keeps E[x²] − μ² from
    // cancelling away the variance of bright, flat regions.
    let n = (w * h) as f64;
    let sum: f64 = a.iter().chain(b).map(|&v| v as f64).sum();
    let shift = (sum / (2.0 * n)) as f32;
    let da: Vec<f32> = a.iter().map(|v| v - shift).collect();
    let db: Vec<f32> = b.iter().map(|v| v - shift).collect();
    let blur = |p: &[f32]| convolve_separable(p, w, h, &k, &k, Border::Reflect);
    let product = |f: &dyn Fn(f32, f32) -> f32| -> Vec<f32> {
        da.iter().zip(&db).map(|(&x, &y)| f(x, y)).collect()
    };
    let ((ma, mb), (maa, (mbb, mab))) = rayon::join(
        || rayon::join(|| blur(&da), || blur(&db)),
        || {
            rayon::join(
                || blur(&product(&|x, _| x * x)),
                || {
                    rayon::join(
                        || blur(&product(&|_, y| y * y)),
                        || blur(&product(&|x, y| x * y)),
                    )
                },
            )
        },
    );
    let c1 = (params.k1 * params.data_range).powi(2);
    let c2 = (params.k2 * params.data_range).powi(2);
    let (vw, vh) = (w - 2 * r, h - 2 * r);
    let s = shift as f64;
    let mut map = if want_map {
        vec![0f32; vw * vh]
    } else {
        Vec::new()
    };
    let row_sums = |y: usize, out: Option<&mut [f32]>| -> (f64, f64) {
        let (mut ss, mut sc) = (0.0, 0.0);
        let base = (y + r) * w + r;
        let mut out = out;
        for x in 0..vw {
            let i = base + x;
            let (ua, ub) = (ma[i] as f64, mb[i] as f64);
            let vxx = maa[i] as f64 - ua * ua;
            let vyy = mbb[i] as f64 - ub * ub;
            let vxy = mab[i] as f64 - ua * ub;
            let (mx, my) = (ua + s, ub + s);
            let l = (2.0 * mx * my + c1) / (mx * mx + my * my + c1);
            let cs = (2.0 * vxy + c2) / (vxx + vyy + c2);
            ss += l * cs;
            sc += cs;
            if let Some(o) = out.as_deref_mut() {
                o[x] = (l * cs) as f32;
            }
        }
        (ss, sc)
    };
    // Rows in parallel, their sums added in row order: the same bits on every run and thread count.
    let rows: Vec<(f64, f64)> = if want_map {
        map.par_chunks_mut(vw)
            .enumerate()
            .map(|(y, o)| row_sums(y, Some(o)))
            .collect()
    } else {
        (0..vh).into_par_iter().map(|y| row_sums(y, None)).collect()
    };
    let (ss, sc) = rows.iter().fold((0.0, 0.0), |p, q| (p.0 + q.0, p.1 + q.1));
    let nv = (vw * vh) as f64;
    Ok(PlaneSsim {
        ssim_mean: ss / nv,
        cs_mean: sc / nv,
        map,
        width: vw,
        height: vh,
    })
}

/// MATLAB `imfilter(x, ones(f)/f², 'symmetric')` followed by `x(1:f:end, 1:f:end)`: the box of
/// an even `f` covers offsets `−(f/2 − 1) ..= f/2` (MATLAB's centre `floor((f+1)/2)`), which a
/// zero-padded odd kernel expresses for the shared separable filter.
pub(crate) fn box_decimate(src: &[f32], w: usize, h: usize, f: usize) -> (Vec<f32>, usize, usize) {
    // Offsets −(c−1) ..= f−c with c = floor((f+1)/2) (1-based), c−1 = `before`.
    let before = f.div_ceil(2) - 1;
    let after = f - 1 - before;
    let radius = before.max(after);
    let mut k = vec![0f32; 2 * radius + 1];
    for o in 0..f {
        k[radius - before + o] = 1.0 / f as f32;
    }
    let blurred = convolve_separable(src, w, h, &k, &k, Border::Reflect);
    let (dw, dh) = (w.div_ceil(f), h.div_ceil(f));
    let mut out = vec![0f32; dw * dh];
    out.par_chunks_mut(dw).enumerate().for_each(|(y, o)| {
        let row = &blurred[y * f * w..y * f * w + w];
        for (x, v) in o.iter_mut().enumerate() {
            *v = row[x * f];
        }
    });
    (out, dw, dh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                0.5 + 0.3 * (0.21 * x).sin() * (0.17 * y).cos()
            })
            .collect()
    }

    #[test]
    fn the_score_has_the_same_bits_on_any_thread_count() {
        let (w, h) = (480, 360);
        let mut seed = 12345u64;
        let noise: Vec<f32> = (0..w * h)
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect();
        let a = Radiance::from_vec(w, h, 1, noise).unwrap();
        let b = a.map(|&v| 0.8 * v + 0.1 * (v * 97.0).sin());
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| ssim(&a, &b, &SsimParams::default()).unwrap().mean)
        };
        let one = on(1);
        assert!(one < 1.0);
        // Work stealing splits the rows differently from run to run: repeat to catch it.
        for run in 0..40 {
            let threads = 2 + run % 4;
            assert_eq!(
                on(threads).to_bits(),
                one.to_bits(),
                "{threads} threads, run {run}"
            );
        }
    }

    #[test]
    fn identical_images_score_one() {
        let (w, h) = (40, 30);
        let img = Radiance::from_vec(w, h, 1, ramp(w, h)).unwrap();
        let s = ssim(&img, &img, &SsimParams::default()).unwrap();
        assert!((s.mean - 1.0).abs() < 1e-6, "{}", s.mean);
        assert_eq!((s.map.width(), s.map.height()), (30, 20));
    }

    /// With a constant offset `d` on flat images the structure terms are 1 and SSIM is the
    /// luminance term `(2μ(μ+d) + C1)/(μ² + (μ+d)² + C1)` exactly.
    #[test]
    fn flat_offset_gives_the_luminance_term() {
        let (w, h) = (20, 20);
        let a = Radiance::from_vec(w, h, 1, vec![0.4; w * h]).unwrap();
        let b = Radiance::from_vec(w, h, 1, vec![0.5; w * h]).unwrap();
        let s = ssim(&a, &b, &SsimParams::default()).unwrap().mean;
        let (mx, my, c1) = (0.4f64, 0.5f64, 1e-4);
        let expect = (2.0 * mx * my + c1) / (mx * mx + my * my + c1);
        assert!((s - expect).abs() < 1e-5, "{s} vs {expect}");
    }

    /// Contrast inversion around the mean gives σxy = −σ², so cs = (C2 − 2σ²)/(2σ² + C2) < 0.
    #[test]
    fn inverted_contrast_is_negative() {
        let (w, h) = (32, 32);
        let a: Vec<f32> = (0..w * h)
            .map(|i| if (i % w + i / w) % 2 == 0 { 0.3 } else { 0.7 })
            .collect();
        let b: Vec<f32> = a.iter().map(|v| 1.0 - v).collect();
        let (a, b) = (
            Radiance::from_vec(w, h, 1, a).unwrap(),
            Radiance::from_vec(w, h, 1, b).unwrap(),
        );
        assert!(ssim(&a, &b, &SsimParams::default()).unwrap().mean < -0.9);
    }

    /// SSIM is invariant when values and L scale together; at 16-bit scale (values to 65535,
    /// squares to 4e9) the f32 moments must still agree with the 8-bit scale.
    #[test]
    fn scale_invariance_at_16_bit_magnitudes() {
        let (w, h) = (48, 40);
        let a: Vec<f32> = ramp(w, h).iter().map(|v| (v * 255.0).round()).collect();
        let b: Vec<f32> = a
            .iter()
            .enumerate()
            .map(|(i, v)| (v + ((i * 7919) % 11) as f32 - 5.0).clamp(0.0, 255.0))
            .collect();
        let img = |d: &[f32], s: f32| {
            Radiance::from_vec(w, h, 1, d.iter().map(|v| v * s).collect()).unwrap()
        };
        let s8 = ssim(&img(&a, 1.0), &img(&b, 1.0), &SsimParams::with_range(255.0))
            .unwrap()
            .mean;
        let s16 = ssim(
            &img(&a, 257.0),
            &img(&b, 257.0),
            &SsimParams::with_range(65535.0),
        )
        .unwrap()
        .mean;
        assert!((s8 - s16).abs() < 1e-5, "{s8} vs {s16}");
        assert!(s8 < 0.99, "{s8}");
    }

    #[test]
    fn box_decimate_matches_matlab_offsets() {
        // f = 2: mean of (x, x+1), symmetric border at the right edge of odd widths.
        let src = [1.0f32, 2.0, 3.0, 4.0, 5.0];
        let (d, dw, dh) = box_decimate(&src, 5, 1, 2);
        assert_eq!((dw, dh), (3, 1));
        assert_eq!(d, vec![1.5, 3.5, 5.0]);
        // f = 3: centred box.
        let (d, dw, _) = box_decimate(&src, 5, 1, 3);
        assert_eq!(dw, 2);
        assert!((d[0] - (1.0 + 1.0 + 2.0) / 3.0).abs() < 1e-6);
        assert!((d[1] - 4.0).abs() < 1e-6);
    }

    #[test]
    fn too_small_and_downsample_factor() {
        let a = Radiance::from_vec(10, 20, 1, vec![0.0; 200]).unwrap();
        assert!(matches!(
            ssim(&a, &a, &SsimParams::default()),
            Err(MetricsError::TooSmall { .. })
        ));
        let (w, h) = (700, 400);
        let img = Radiance::from_vec(w, h, 1, ramp(w, h)).unwrap();
        let p = SsimParams {
            downsample: true,
            ..Default::default()
        };
        let s = ssim(&img, &img, &p).unwrap();
        assert_eq!(s.factor, 2);
        assert_eq!((s.map.width(), s.map.height()), (340, 190));
    }
}
