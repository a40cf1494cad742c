//! Demosaicing: a Bayer CFA of scene-linear values to three-channel camera RGB.
//!
//! Two methods, both linear in the CFA's scale and exact on constant colour fields:
//!
//! - [`Demosaic::Bilinear`]: every missing value is the mean of the nearest sites of its colour
//!   (green: the 4 edge neighbours; red/blue: the 2 edge or 4 diagonal neighbours).
//! - [`Demosaic::HamiltonAdams`] (the default): green by Hamilton & Adams's adaptive
//!   interpolation (J. F. Hamilton Jr. and J. E. Adams Jr., "Adaptive color plan interpolation
//!   in single sensor color electronic camera", US patent 5,629,734, 1997; the usual edge-directed
//!   baseline of the demosaicing literature), then red and blue by bilinear interpolation of the
//!   colour differences R − G and B − G. At a red or blue site the horizontal estimate of green
//!   is `(G₋₁ + G₊₁)/2 + (2C₀ − C₋₂ − C₊₂)/4` (C the site's own colour), with gradient
//!   `|G₋₁ − G₊₁| + |2C₀ − C₋₂ − C₊₂|`; the vertical one likewise; the estimate along the smaller
//!   gradient wins, and both are averaged on a tie. Interpolating differences rather than values
//!   makes red and blue follow green's edges, which removes most of bilinear's false colour there.
//!
//! Every site keeps its measured value exactly. Borders are mirrored about the edge pixel
//! (`x = −1` reads `x = 1`), which keeps the Bayer phase, so border pixels are interpolated as well
//! as the interior and a constant field stays constant up to the frame's edge.
//!
//! Neither method changes the scale: over a scene without strong texture, the mean of each output
//! channel is the mean of that colour's sites (within 0.1 %; each site's weights in the bilinear
//! kernels sum to one cell, and the Laplacian corrections of Hamilton–Adams sum to about zero),
//! so demosaicing commutes with the exposure merge's scale.

use hdrkit_core::Radiance;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{RawError, Result};
use crate::frame::{Bayer, CfaColour};

/// A demosaicing method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Demosaic {
    /// Mean of the nearest sites of the missing colour: fast, soft, false colour at edges.
    Bilinear,
    /// Hamilton–Adams edge-directed green, then bilinear colour differences (see the module
    /// docs).
    #[default]
    HamiltonAdams,
}

hdrkit_core::named_enum!(Demosaic, "demosaicing method", {
    Bilinear => "bilinear",
    HamiltonAdams => "hamilton-adams",
});

/// Demosaics a `width × height` CFA (row-major, one scene-linear value per pixel, black
/// subtracted, any scale) whose top-left pixel has the pattern `bayer`'s site 0. The result is
/// camera RGB: channel 0 is the red filter's signal, 1 the green's, 2 the blue's.
///
/// Errors when the size is not whole Bayer cells (even and at least 2 each way) or `cfa` does
/// not hold `width × height` values. Non-finite inputs do not panic; they spread to the
/// neighbours that read them.
pub fn demosaic(
    cfa: &[f32],
    width: usize,
    height: usize,
    bayer: Bayer,
    method: Demosaic,
) -> Result<Radiance> {
    if width < 2 || height < 2 || width % 2 != 0 || height % 2 != 0 {
        return Err(RawError::Parameter(format!(
            "cannot demosaic a {width}×{height} CFA: width and height must be even and at least 2 \
             (whole Bayer cells)"
        )));
    }
    if width.checked_mul(height) != Some(cfa.len()) {
        return Err(RawError::Parameter(format!(
            "a {width}×{height} CFA needs {} values; {} given",
            width.saturating_mul(height),
            cfa.len()
        )));
    }

    // The CFA mirrored by 2 pixels: every kernel below reads at most 2 pixels away.
    let c = Plane::mirrored(cfa, width, height, 2);

    // Green, mirrored by 1 pixel (the red/blue pass reads it one pixel away). The mirrored CFA is
    // symmetric about the edge pixels, so green interpolated there is green at the mirror image:
    // border rows are computed again, border columns copied.
    let stride = width + 2;
    let mut green = vec![0f32; stride * (height + 2)];
    green
        .par_chunks_mut(stride)
        .enumerate()
        .for_each(|(py, row)| {
            let y = mirror(py as isize - 1, height);
            let inner = &mut row[1..=width];
            match method {
                Demosaic::Bilinear => green_bilinear_row(&c, bayer, y, inner),
                Demosaic::HamiltonAdams => green_hamilton_adams_row(&c, bayer, y, inner),
            }
            row[0] = row[2];
            row[width + 1] = row[width - 1];
        });
    let g = Plane {
        data: green,
        stride,
        pad: 1,
    };

    let differences = method == Demosaic::HamiltonAdams;
    let mut out = vec![0f32; width * height * 3];
    out.par_chunks_mut(width * 3)
        .enumerate()
        .for_each(|(y, row)| red_blue_row(&c, &g, bayer, y, row, differences));
    Radiance::from_vec(width, height, 3, out)
        .map_err(|e| RawError::Parameter(format!("demosaic output: {e}")))
}

/// A plane padded on every side by mirroring about the edge pixel (`−1 → 1`).
struct Plane {
    data: Vec<f32>,
    stride: usize,
    pad: usize,
}

impl Plane {
    fn mirrored(src: &[f32], w: usize, h: usize, pad: usize) -> Plane {
        let stride = w + 2 * pad;
        let mut data = vec![0f32; stride * (h + 2 * pad)];
        data.par_chunks_mut(stride)
            .enumerate()
            .for_each(|(py, row)| {
                let s = &src[mirror(py as isize - pad as isize, h) * w..][..w];
                row[pad..pad + w].copy_from_slice(s);
                for p in 0..pad {
                    row[p] = s[mirror(p as isize - pad as isize, w)];
                    row[pad + w + p] = s[mirror((w + p) as isize, w)];
                }
            });
        Plane { data, stride, pad }
    }

    /// Index of pixel (x, y) of the unpadded plane.
    #[inline]
    fn at(&self, x: usize, y: usize) -> usize {
        (y + self.pad) * self.stride + x + self.pad
    }

    #[inline]
    fn v(&self, i: usize) -> f64 {
        f64::from(self.data[i])
    }
}

/// Mirror index `i` into `0..n` about the end pixels (period `2(n − 1)`, which is even, so the
/// Bayer phase of the index is kept).
fn mirror(i: isize, n: usize) -> usize {
    if n < 2 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let m = i.rem_euclid(period);
    if m >= n as isize {
        (period - m) as usize
    } else {
        m as usize
    }
}

fn green_bilinear_row(c: &Plane, bayer: Bayer, y: usize, row: &mut [f32]) {
    let s = c.stride;
    for (x, out) in row.iter_mut().enumerate() {
        let i = c.at(x, y);
        *out = if bayer.colour(x, y) == CfaColour::Green {
            c.data[i]
        } else {
            ((c.v(i - 1) + c.v(i + 1) + c.v(i - s) + c.v(i + s)) * 0.25) as f32
        };
    }
}

fn green_hamilton_adams_row(c: &Plane, bayer: Bayer, y: usize, row: &mut [f32]) {
    let s = c.stride;
    for (x, out) in row.iter_mut().enumerate() {
        let i = c.at(x, y);
        if bayer.colour(x, y) == CfaColour::Green {
            *out = c.data[i];
            continue;
        }
        // f64 so that a constant field comes back bit-exact (2C − C − C = 0, (G + G)/2 = G).
        let c0 = 2.0 * c.v(i);
        let (w, e, n, so) = (c.v(i - 1), c.v(i + 1), c.v(i - s), c.v(i + s));
        let lap_h = c0 - c.v(i - 2) - c.v(i + 2);
        let lap_v = c0 - c.v(i - 2 * s) - c.v(i + 2 * s);
        let grad_h = (w - e).abs() + lap_h.abs();
        let grad_v = (n - so).abs() + lap_v.abs();
        let est_h = (w + e) * 0.5 + lap_h * 0.25;
        let est_v = (n + so) * 0.5 + lap_v * 0.25;
        *out = if grad_h < grad_v {
            est_h
        } else if grad_v < grad_h {
            est_v
        } else {
            (est_h + est_v) * 0.5
        } as f32;
    }
}

/// Writes one output row: the site's own value, green from `g`, and the other two colours as the
/// mean of their nearest sites — of their values (`differences` false: bilinear) or of their
/// differences from green, added to green here (`differences` true).
fn red_blue_row(c: &Plane, g: &Plane, bayer: Bayer, y: usize, row: &mut [f32], differences: bool) {
    let (s, gs) = (c.stride, g.stride);
    let k = if differences { 1.0 } else { 0.0 };
    // The value of a neighbouring site, less green there when interpolating differences.
    let d = |ci: usize, gi: usize| c.v(ci) - k * g.v(gi);
    for (x, px) in row.chunks_exact_mut(3).enumerate() {
        let (ci, gi) = (c.at(x, y), g.at(x, y));
        let g0 = g.v(gi);
        let base = k * g0;
        px[1] = g.data[gi];
        match bayer.colour(x, y) {
            CfaColour::Green => {
                let across = bayer.colour(x + 1, y).index();
                let down = 2 - across;
                let h = base + (d(ci - 1, gi - 1) + d(ci + 1, gi + 1)) * 0.5;
                let v = base + (d(ci - s, gi - gs) + d(ci + s, gi + gs)) * 0.5;
                px[across] = h as f32;
                px[down] = v as f32;
            }
            own => {
                let own = own.index();
                let diag = d(ci - s - 1, gi - gs - 1)
                    + d(ci - s + 1, gi - gs + 1)
                    + d(ci + s - 1, gi + gs - 1)
                    + d(ci + s + 1, gi + gs + 1);
                px[own] = c.data[ci];
                px[2 - own] = (base + diag * 0.25) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATTERNS: [Bayer; 4] = [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG];
    const METHODS: [Demosaic; 2] = [Demosaic::Bilinear, Demosaic::HamiltonAdams];

    /// The CFA of the RGB image `f(x, y)` and the image itself (interleaved).
    fn mosaic(
        w: usize,
        h: usize,
        bayer: Bayer,
        f: impl Fn(usize, usize) -> [f32; 3],
    ) -> (Vec<f32>, Vec<f32>) {
        let mut cfa = Vec::with_capacity(w * h);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let p = f(x, y);
                cfa.push(p[bayer.colour(x, y).index()]);
                rgb.extend_from_slice(&p);
            }
        }
        (cfa, rgb)
    }

    /// RMS error and RMS chroma error ((R − G, B − G) of the output against the truth's) over
    /// the pixels at least `margin` from the border.
    fn errors(out: &Radiance, truth: &[f32], margin: usize) -> (f64, f64) {
        let (w, h) = (out.width(), out.height());
        let (mut e, mut ce, mut n) = (0f64, 0f64, 0usize);
        for y in margin..h - margin {
            for x in margin..w - margin {
                let o = out.pixel(x, y);
                let t = &truth[(y * w + x) * 3..][..3];
                let d: Vec<f64> = (0..3).map(|c| f64::from(o[c]) - f64::from(t[c])).collect();
                e += d.iter().map(|v| v * v).sum::<f64>() / 3.0;
                ce += ((d[0] - d[1]).powi(2) + (d[2] - d[1]).powi(2)) / 2.0;
                n += 1;
            }
        }
        ((e / n as f64).sqrt(), (ce / n as f64).sqrt())
    }

    #[test]
    fn names_parse_and_print() {
        for m in METHODS {
            assert_eq!(m.name().parse::<Demosaic>(), Ok(m));
        }
        assert_eq!(Demosaic::default(), Demosaic::HamiltonAdams);
        assert_eq!("Bilinear".parse::<Demosaic>(), Ok(Demosaic::Bilinear));
        let err = "ahd".parse::<Demosaic>().unwrap_err();
        assert!(
            err.contains("bilinear") && err.contains("hamilton-adams"),
            "{err}"
        );
    }

    #[test]
    fn constant_colour_is_exact_everywhere() {
        for colour in [[0.3f32, 0.7, 0.12], [1234.5, 3e-4, 77.0], [-0.01, 0.0, 5.0]] {
            for bayer in PATTERNS {
                for method in METHODS {
                    for (w, h) in [(2, 2), (2, 6), (8, 2), (10, 8)] {
                        let (cfa, rgb) = mosaic(w, h, bayer, |_, _| colour);
                        let out = demosaic(&cfa, w, h, bayer, method).unwrap();
                        assert_eq!(out.data(), &rgb[..], "{method:?} {bayer:?} {w}×{h}");
                    }
                }
            }
        }
    }

    #[test]
    fn sites_keep_their_values() {
        let (w, h) = (34, 22);
        for bayer in PATTERNS {
            let (cfa, _) = mosaic(w, h, bayer, |x, y| {
                let v = ((x * 7919 + y * 104729) % 1000) as f32 / 999.0;
                [v, 1.0 - v, v * v]
            });
            for method in METHODS {
                let out = demosaic(&cfa, w, h, bayer, method).unwrap();
                for y in 0..h {
                    for x in 0..w {
                        let c = bayer.colour(x, y).index();
                        assert_eq!(out.pixel(x, y)[c], cfa[y * w + x], "{method:?} ({x}, {y})");
                    }
                }
            }
        }
    }

    #[test]
    fn linear_ramps_are_exact_in_the_interior() {
        let (w, h) = (40, 30);
        for bayer in PATTERNS {
            // Different gradients per channel: also checks that the colour differences interpolate
            // linearly.
            let (cfa, rgb) = mosaic(w, h, bayer, |x, y| {
                let (x, y) = (x as f32, y as f32);
                [
                    0.5 + 0.01 * x + 0.02 * y,
                    1.0 + 0.03 * x - 0.01 * y,
                    0.2 + 0.005 * (x + y),
                ]
            });
            for method in METHODS {
                let out = demosaic(&cfa, w, h, bayer, method).unwrap();
                // Hamilton–Adams reads green one pixel beyond the CFA's two: 3 pixels of border.
                let (e, _) = errors(&out, &rgb, 3);
                assert!(e < 1e-6, "{method:?} {bayer:?}: rms {e}");
            }
        }
    }

    #[test]
    fn smooth_fields_are_close() {
        // A sine of wavelength 48 pixels per channel with its own phase and direction, amplitude
        // 0.4 about 1. Measured rms (worst pattern, borders included): bilinear 4.9e-3,
        // Hamilton–Adams 6.3e-3 (its Laplacian correction assumes the channels vary together; here
        // they do not).
        let (w, h) = (96, 64);
        let k = std::f32::consts::TAU / 48.0;
        for bayer in PATTERNS {
            let (cfa, rgb) = mosaic(w, h, bayer, |x, y| {
                let (x, y) = (x as f32, y as f32);
                [
                    1.0 + 0.4 * (k * x).sin(),
                    1.0 + 0.4 * (k * (x + y) * 0.7 + 1.0).sin(),
                    1.0 + 0.4 * (k * y + 2.0).cos(),
                ]
            });
            for method in METHODS {
                let out = demosaic(&cfa, w, h, bayer, method).unwrap();
                let (e, _) = errors(&out, &rgb, 0);
                assert!(e < 1e-2, "{method:?} {bayer:?}: rms {e}");
            }
        }
    }

    /// A small deterministic noise in [−1, 1).
    fn noise(x: usize, y: usize) -> f32 {
        let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 32;
        (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }

    type Scene = (&'static str, Box<dyn Fn(usize, usize) -> f32>);

    /// Achromatic test scenes, 128 × 128: name and grey level at (x, y).
    fn edge_scenes() -> Vec<Scene> {
        let step = |on: bool| if on { 1.0 } else { 0.1 };
        vec![
            ("vertical step", Box::new(move |x, _| step(x >= 64))),
            ("vertical step, odd", Box::new(move |x, _| step(x >= 65))),
            ("horizontal step", Box::new(move |_, y| step(y >= 64))),
            ("horizontal step, odd", Box::new(move |_, y| step(y >= 65))),
            ("diagonal step", Box::new(move |x, y| step(x + y >= 128))),
            ("anti-diagonal step", Box::new(move |x, y| step(x + 7 >= y))),
            (
                // Local frequency k·r/π: 0.25 cycles per pixel (the red and blue sites' Nyquist
                // limit) 64 pixels from the centre.
                "zone plate",
                Box::new(|x, y| {
                    let (dx, dy) = (x as f32 - 64.0, y as f32 - 64.0);
                    let k = std::f32::consts::PI * 0.25 / 64.0;
                    0.5 + 0.4 * (k * (dx * dx + dy * dy)).cos()
                }),
            ),
        ]
    }

    /// Achromatic steps from 0.1 to 1 and a zone plate, 128 × 128, all four patterns, errors over
    /// every pixel (borders included). Measured rms error / rms chroma error (worst pattern):
    ///
    /// | scene                       | bilinear        | Hamilton–Adams  |
    /// |-----------------------------|-----------------|-----------------|
    /// | vertical/horizontal steps   | 0.0344 / 0.0344 | 0 / 0           |
    /// | diagonal step               | 0.0433 / 0.0530 | 0.0269 / 0.0357 |
    /// | anti-diagonal step          | 0.0419 / 0.0514 | 0.0259 / 0.0345 |
    /// | zone plate (to 0.25 c/px)   | 0.1227 / 0.1219 | 0.0380 / 0.0382 |
    #[test]
    fn edges_have_less_error_and_false_colour_than_bilinear() {
        let n = 128;
        for (name, grey) in edge_scenes() {
            for bayer in PATTERNS {
                let (cfa, rgb) = mosaic(n, n, bayer, |x, y| [grey(x, y); 3]);
                let bl = demosaic(&cfa, n, n, bayer, Demosaic::Bilinear).unwrap();
                let ha = demosaic(&cfa, n, n, bayer, Demosaic::HamiltonAdams).unwrap();
                let (be, bc) = errors(&bl, &rgb, 0);
                let (he, hc) = errors(&ha, &rgb, 0);
                let figures = format!(
                    "{name}, {}: bilinear rms {be:.4} chroma {bc:.4}, Hamilton–Adams rms {he:.4} \
                     chroma {hc:.4}",
                    bayer.name()
                );
                assert!(be > 0.03 && bc > 0.03, "{figures}");
                assert!(he < 0.7 * be && hc < 0.7 * bc, "{figures}");
                if name.contains("vertical") || name.contains("horizontal") {
                    assert!(he < 1e-6 && hc < 1e-6, "{figures}");
                }
            }
        }
    }

    #[test]
    /// Measured: |mean ratio − 1| at most 3.4e-5 (bilinear) and 2.3e-4 (Hamilton–Adams).
    fn scale_is_kept() {
        let n = 512;
        let base = [0.3f32, 0.6, 0.2];
        let k = std::f32::consts::TAU / 200.0;
        for bayer in PATTERNS {
            let (cfa, _) = mosaic(n, n, bayer, |x, y| {
                let t = 1.0 + 0.2 * (k * x as f32).sin() * (k * y as f32 + 1.0).cos();
                let mut p = [0f32; 3];
                for c in 0..3 {
                    p[c] = base[c] * (t + 0.05 * noise(x * 3 + c, y));
                }
                p
            });
            let mut site_mean = [0f64; 3];
            for y in 0..n {
                for x in 0..n {
                    site_mean[bayer.colour(x, y).index()] += f64::from(cfa[y * n + x]);
                }
            }
            let counts = [n * n / 4, n * n / 2, n * n / 4];
            for method in METHODS {
                let out = demosaic(&cfa, n, n, bayer, method).unwrap();
                for c in 0..3 {
                    let sites = site_mean[c] / counts[c] as f64;
                    let all = out
                        .data()
                        .iter()
                        .skip(c)
                        .step_by(3)
                        .map(|&v| f64::from(v))
                        .sum::<f64>()
                        / (n * n) as f64;
                    assert!(
                        (all / sites - 1.0).abs() < 1e-3,
                        "{method:?} {bayer:?} channel {c}: {all} vs {sites}"
                    );
                }
            }
        }
    }

    #[test]
    fn sizes_must_be_whole_bayer_cells() {
        for (w, h) in [(3, 4), (4, 3), (0, 2), (2, 0), (1, 1)] {
            let err = demosaic(&vec![0.5; w * h], w, h, Bayer::RGGB, Demosaic::default())
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&format!("{w}×{h}")) && err.contains("even"),
                "{err}"
            );
        }
        let err = demosaic(&[0.5; 7], 4, 2, Bayer::RGGB, Demosaic::Bilinear)
            .unwrap_err()
            .to_string();
        assert!(err.contains("8 values; 7 given"), "{err}");
        let out = demosaic(
            &[1.0, 2.0, 3.0, 4.0],
            2,
            2,
            Bayer::RGGB,
            Demosaic::default(),
        )
        .unwrap();
        assert_eq!((out.width(), out.height(), out.channels()), (2, 2, 3));
        assert_eq!(out.pixel(0, 0)[0], 1.0);
        assert_eq!(out.pixel(1, 1)[2], 4.0);
    }

    #[test]
    fn non_finite_values_do_not_panic() {
        let (w, h) = (16, 12);
        let mut cfa = vec![0.25f32; w * h];
        cfa[0] = f32::NAN;
        cfa[5 * w + 7] = f32::INFINITY;
        cfa[9 * w + 2] = f32::NEG_INFINITY;
        cfa[w - 1] = f32::MAX;
        for bayer in PATTERNS {
            for method in METHODS {
                let out = demosaic(&cfa, w, h, bayer, method).unwrap();
                // Far from the bad values the constant field is untouched.
                assert_eq!(out.pixel(12, 10), &[0.25; 3]);
            }
        }
    }
}
