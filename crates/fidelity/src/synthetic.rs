//! The synthetic half of the corpus: a grid of virtual cameras covering what real cameras do, each
//! stack scored against its true radiance and against the oracle estimator.

use crate::pipeline::Pipeline;
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame, Radiance};
use hdrkit_merge::{merge, MergeMethod, Merged, NoiseMergeParams, NoiseModel, NoiseSource};
use hdrkit_simulate::{Camera, Curve, Scene};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

/// Sensor noise of a case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Noise {
    /// Full-well capacity, electrons.
    pub full_well: f64,
    /// Read noise, electrons.
    pub read: f64,
}

/// The three noise levels of the grid: a large clean pixel, a mid-size CMOS pixel, a small noisy one.
pub const NOISE_LEVELS: [Noise; 3] = [
    Noise {
        full_well: 80_000.0,
        read: 3.0,
    },
    Noise {
        full_well: 20_000.0,
        read: 5.0,
    },
    Noise {
        full_well: 4_000.0,
        read: 10.0,
    },
];

/// One virtual camera and bracket.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Response family name (`srgb`, `sigmoid long toe`, …).
    pub family: &'static str,
    /// The forward response.
    pub curve: Curve,
    /// Bits per code.
    pub bits: u8,
    /// Black pedestal code.
    pub black: u16,
    /// Sensor noise.
    pub noise: Noise,
    /// Exposure times, shortest first.
    pub times: Vec<f64>,
    /// JPEG quality of the frames (8-bit only); `None` = lossless.
    pub jpeg: Option<u8>,
    /// Dynamic range of the scene, stops.
    pub scene_stops: f64,
    /// Noise seed.
    pub seed: u64,
}

impl Case {
    /// A one-line description.
    pub fn describe(&self) -> String {
        let steps: Vec<f64> = self
            .times
            .windows(2)
            .map(|p| (p[1] / p[0]).log2())
            .collect();
        let (lo, hi) = steps
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &s| (l.min(s), h.max(s)));
        let spacing = if hi - lo < 0.01 {
            format!("{lo:.1} EV")
        } else {
            format!("{lo:.1}-{hi:.1} EV")
        };
        format!(
            "{} ({}) {}-bit{}, fw {} e- read {} e-, {} exp {}{}, scene {:.0} stops",
            self.family,
            self.curve.name(),
            self.bits,
            if self.black > 0 {
                format!(" black {}", self.black)
            } else {
                String::new()
            },
            self.noise.full_well,
            self.noise.read,
            self.times.len(),
            spacing,
            self.jpeg.map_or(String::new(), |q| format!(", JPEG q{q}")),
            self.scene_stops
        )
    }

    fn camera(&self) -> Camera {
        Camera {
            curve: self.curve.clone(),
            bits: self.bits,
            full_well_electrons: self.noise.full_well,
            shot_noise: true,
            read_noise_electrons: self.noise.read,
            black_level: self.black,
            seed: self.seed,
        }
    }
}

/// The response families of the grid, with the bit depths they are tried at. Each is a shape
/// real cameras have: display gammas and sRGB (JPEG/PNG cameras), a filmic S-curve, sigmoids in
/// log exposure with long toes and shoulders at several contrasts and positions (film, camera
/// picture styles), a linear sensor on a black pedestal (raw data), a logarithmic sensor.
/// The third field says whether the sensor has a black pedestal.
pub fn families() -> Vec<(&'static str, Curve, bool)> {
    let sig = |contrast, centre| Curve::Sigmoid { contrast, centre };
    vec![
        ("srgb", Curve::Srgb, false),
        ("gamma 1.8", Curve::Gamma(1.8), false),
        ("gamma 2.2", Curve::Gamma(2.2), false),
        ("gamma 2.6", Curve::Gamma(2.6), false),
        ("filmic", Curve::Filmic(1.6), false),
        ("sigmoid long toe", sig(0.8, 4.0), false),
        ("sigmoid steep", sig(2.0, 2.0), false),
        ("sigmoid low shoulder", sig(1.2, 1.0), false),
        ("linear pedestal", Curve::Linear, true),
        ("log sensor", Curve::Log(14.0), false),
    ]
}

/// How large the grid is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridSize {
    /// Every family at 8 and 12 bits, one bracket each (20 cases): a smoke run.
    Quick,
    /// Every family at 8, 10, 12, 14 and 16 bits, two brackets each (100 cases).
    Full,
}

/// The grid of cases: every response family at every bit depth, with noise level, bracket
/// (3 to 15 exposures, 0.5 to 3 stops apart, even or uneven), JPEG compression (8-bit) and scene
/// range (8 to 25 stops) drawn deterministically so that each dimension's whole range is covered.
pub fn grid(size: GridSize) -> Vec<Case> {
    let (depths, per): (&[u8], usize) = match size {
        GridSize::Quick => (&[8, 12], 1),
        GridSize::Full => (&[8, 10, 12, 14, 16], 2),
    };
    let mut rng = Pcg64Mcg::seed_from_u64(2026);
    let mut out = Vec::new();
    let mut k = 0usize;
    for (family, curve, pedestal) in families() {
        for &bits in depths {
            for _ in 0..per {
                // Cycle the discrete dimensions so that every value occurs; draw the rest.
                let noise = NOISE_LEVELS[k % 3];
                let uneven = k % 2 == 1;
                let jpeg = (bits == 8 && k % 4 < 2).then_some(if k % 8 < 4 { 90 } else { 75 });
                let n: usize = rng.random_range(3..=15);
                let spacing: f64 = rng.random_range(0.5..=3.0);
                let scene_stops: f64 = rng.random_range(8.0..=25.0);
                // No more exposures than the scene needs plus a few stops each side.
                let n = n
                    .min(((scene_stops + 8.0) / spacing).floor() as usize + 1)
                    .max(3);
                let steps: Vec<f64> = (1..n)
                    .map(|_| {
                        if uneven {
                            spacing * rng.random_range(0.6..=1.4)
                        } else {
                            spacing
                        }
                    })
                    .collect();
                let black_code = if pedestal {
                    // A pedestal of about 1/16 of the range, as raw files carry (64 of 1023,
                    // 256 of 4095, 1024 of 16383), at least one code.
                    ((1u32 << bits) / 16).max(1) as u16
                } else {
                    0
                };
                let mut times = vec![1.0];
                for s in steps {
                    let last = *times.last().expect("one time");
                    times.push(last * s.exp2());
                }
                out.push(Case {
                    family,
                    curve: curve.clone(),
                    bits,
                    black: black_code,
                    noise,
                    times,
                    jpeg,
                    scene_stops,
                    seed: k as u64,
                });
                k += 1;
            }
        }
    }
    out
}

/// Width and height of the grid's scenes.
pub const SCENE_SIZE: (usize, usize) = (192, 144);

/// The scene of `stops` stops: the built-in window scene (sky, lamp, sun, a room in shadow:
/// textures, edges, colours) with its log radiance scaled about its brightest value so that the
/// 0.5th to 99.9th percentile spans `stops` stops, normalised to a brightest value of 1.
pub fn scene(stops: f64) -> Radiance {
    let (w, h) = SCENE_SIZE;
    let base = Scene::Window
        .render(w, h, 3)
        .expect("the window scene renders at any size");
    let lum: Vec<f32> = base.data().iter().copied().filter(|v| *v > 0.0).collect();
    let p = hdrkit_core::stats::percentiles(&lum, &[0.5, 99.9]).expect("values");
    let native = (p[1] / p[0]).log2().max(1.0);
    let gamma = stops / native;
    let top = p[1];
    base.map(|&v| (((v.max(1e-12) as f64) / top).powf(gamma)).min(64.0) as f32)
}

/// A case's stack, truth and true noise model.
pub struct Rendered {
    /// The frames.
    pub stack: ExposureStack,
    /// The true radiance (relative).
    pub truth: Radiance,
    /// The true inverse response.
    pub response: hdrkit_core::Response,
    /// The true noise in the response's units.
    pub noise: NoiseModel,
}

/// Renders `case`: the scene exposed so that its brightest values sit just below saturation in
/// the shortest exposure, frames JPEG-compressed where the case says so.
pub fn render(case: &Case) -> Result<Rendered, String> {
    let camera = case.camera();
    let truth = scene(case.scene_stops);
    let max = truth.data().iter().fold(0.0f32, |m, &v| m.max(v)) as f64;
    let t0 = 0.9 / max;
    let times: Vec<f64> = case.times.iter().map(|t| t * t0).collect();
    let mut stack = camera.stack(&truth, &times).map_err(|e| e.to_string())?;
    if let Some(q) = case.jpeg {
        let frames = stack
            .frames()
            .iter()
            .map(|f| {
                Ok(Frame {
                    image: jpeg_round_trip(&f.image, q)?,
                    time: f.time,
                    name: f.name.clone(),
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        stack = ExposureStack::new(frames).map_err(|e| e.to_string())?;
    }
    let response = camera.inverse_response(3).map_err(|e| e.to_string())?;
    // v = x / x_mid with x_mid = 1 / f⁻¹(top): Var(v) = v/(fw·x_mid) + (read/(fw·x_mid))².
    let x_mid = 1.0 / response.channel(0)[response.levels() - 1];
    let unit = case.noise.full_well * x_mid;
    let noise = NoiseModel {
        shot: 1.0 / unit,
        read: case.noise.read / unit,
        model_error: 0.0,
    };
    Ok(Rendered {
        stack,
        truth,
        response,
        noise,
    })
}

/// Encodes an 8-bit RGB image as JPEG at quality `q` and decodes it again.
fn jpeg_round_trip(img: &CodeImage, q: u8) -> Result<CodeImage, String> {
    let CodeData::U8(data) = img.data() else {
        return Err("JPEG frames need 8-bit codes".into());
    };
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, q)
        .encode(
            data,
            img.width() as u32,
            img.height() as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| e.to_string())?;
    let back = image::load_from_memory_with_format(&buf, image::ImageFormat::Jpeg)
        .map_err(|e| e.to_string())?
        .into_rgb8();
    CodeImage::from_u8(img.width(), img.height(), 3, back.into_raw()).map_err(|e| e.to_string())
}

/// Which values of the truth a stack measures: some frame records them strictly inside its code
/// range (2 % above the black level, 2 % below the top), so no estimator only bounds them.
pub fn measurable(stack: &ExposureStack, black: u16) -> Vec<bool> {
    let top = (stack.levels() - 1) as f64;
    let b = f64::from(black);
    let (lo, hi) = (b + 0.02 * (top - b), 0.98 * top);
    let n = stack.frames()[0].image.data().len();
    (0..n)
        .map(|i| {
            stack.frames().iter().any(|f| {
                let z = f64::from(f.image.data().get(i));
                z >= lo && z <= hi
            })
        })
        .collect()
}

/// Per channel, the scale that best maps `est` onto `truth` (median ratio over `valid` values).
fn scales(est: &Radiance, truth: &Radiance, valid: &[bool]) -> Vec<f64> {
    let ch = truth.channels();
    (0..ch)
        .map(|c| {
            let r: Vec<f32> = (c..truth.data().len())
                .step_by(ch)
                .filter(|&i| valid[i] && est.data()[i] > 0.0 && est.data()[i].is_finite())
                .map(|i| truth.data()[i] / est.data()[i])
                .collect();
            hdrkit_core::stats::median(&r).unwrap_or(1.0)
        })
        .collect()
}

/// Median relative error of `est` against `truth` over `valid` values, after one scale per
/// channel. A value the estimate cannot give (not finite) counts as a 100 % error.
pub fn median_relative_error(est: &Radiance, truth: &Radiance, valid: &[bool]) -> f64 {
    let s = scales(est, truth, valid);
    let ch = truth.channels();
    let e: Vec<f32> = (0..truth.data().len())
        .filter(|&i| valid[i])
        .map(|i| {
            let x = est.data()[i] as f64 * s[i % ch];
            let t = truth.data()[i] as f64;
            if x.is_finite() {
                ((x - t).abs() / t) as f32
            } else {
                1.0
            }
        })
        .collect();
    hdrkit_core::stats::median(&e).unwrap_or(f64::NAN)
}

/// How often the true error lies within one and two reported standard deviations (after the
/// same per-channel scale as the error): `(within 1σ, within 2σ)` as fractions of `valid`.
pub fn coverage(merged: &Merged, truth: &Radiance, valid: &[bool]) -> Option<(f64, f64)> {
    let var = merged.variance.as_ref()?;
    let s = scales(&merged.radiance, truth, valid);
    let ch = truth.channels();
    let (mut n, mut one, mut two) = (0usize, 0usize, 0usize);
    for i in (0..truth.data().len()).filter(|&i| valid[i]) {
        let k = s[i % ch];
        let err = (merged.radiance.data()[i] as f64 * k - truth.data()[i] as f64).abs();
        let sd = (var.data()[i] as f64).sqrt() * k;
        n += 1;
        one += usize::from(err <= sd);
        two += usize::from(err <= 2.0 * sd);
    }
    (n > 0).then(|| (one as f64 / n as f64, two as f64 / n as f64))
}

/// One case's scores.
#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    /// [`Case::describe`].
    pub case: String,
    /// Response family.
    pub family: String,
    /// Bits per code.
    pub bits: u8,
    /// The oracle's median relative error (true response, true noise model, noise-optimal merge).
    pub oracle: f64,
    /// Per pipeline (in [`crate::pipelines`] order): its median relative error, `None` if it failed.
    pub errors: Vec<Option<f64>>,
    /// Per pipeline: why it failed.
    pub failures: Vec<Option<String>>,
    /// What the automatic choice picked.
    pub choice: Option<String>,
    /// Uncertainty coverage of the default pipeline: fractions within 1σ and 2σ.
    pub coverage: Option<(f64, f64)>,
}

/// Scores every pipeline on `case`.
pub fn score_case(case: &Case, pipelines: &[Pipeline]) -> Result<CaseResult, String> {
    let r = render(case)?;
    let valid = measurable(&r.stack, case.black);
    let oracle_merge = MergeMethod::NoiseOptimal(NoiseMergeParams {
        noise: NoiseSource::Given(r.noise),
        ..NoiseMergeParams::default()
    });
    let oracle = merge(
        &r.stack,
        &r.response,
        &oracle_merge,
        None,
        &hdrkit_core::no_progress,
    )
    .map_err(|e| e.to_string())?;
    let oracle = median_relative_error(&oracle.radiance, &r.truth, &valid);
    let mut errors = Vec::new();
    let mut failures = Vec::new();
    let mut choice = None;
    let mut cov = None;
    for p in pipelines {
        match p.run(&r.stack) {
            Ok(out) => {
                errors.push(Some(median_relative_error(
                    &out.merged.radiance,
                    &r.truth,
                    &valid,
                )));
                failures.push(None);
                if out.choice.is_some() {
                    choice = out.choice;
                    cov = coverage(&out.merged, &r.truth, &valid);
                }
            }
            Err(e) => {
                errors.push(None);
                failures.push(Some(e));
            }
        }
    }
    Ok(CaseResult {
        case: case.describe(),
        family: case.family.to_string(),
        bits: case.bits,
        oracle,
        errors,
        failures,
        choice,
        coverage: cov,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_covers_every_dimension() {
        let g = grid(GridSize::Full);
        assert_eq!(g.len(), families().len() * 5 * 2);
        for bits in [8, 10, 12, 14, 16] {
            assert!(g.iter().any(|c| c.bits == bits));
        }
        assert!(g.iter().any(|c| c.jpeg == Some(75)) && g.iter().any(|c| c.jpeg == Some(90)));
        assert!(g.iter().all(|c| c.jpeg.is_none() || c.bits == 8));
        for n in NOISE_LEVELS {
            assert!(g.iter().any(|c| c.noise == n));
        }
        let counts: Vec<usize> = g.iter().map(|c| c.times.len()).collect();
        assert!(counts.iter().all(|&n| (3..=15).contains(&n)));
        assert!(*counts.iter().min().unwrap() <= 4 && *counts.iter().max().unwrap() >= 12);
        let stops: Vec<f64> = g.iter().map(|c| c.scene_stops).collect();
        assert!(stops.iter().any(|&s| s < 11.0) && stops.iter().any(|&s| s > 22.0));
    }

    #[test]
    fn the_scene_spans_the_asked_range() {
        for stops in [8.0, 25.0] {
            let s = scene(stops);
            let v: Vec<f32> = s.data().to_vec();
            let p = hdrkit_core::stats::percentiles(&v, &[0.5, 99.9]).unwrap();
            let got = (p[1] / p[0]).log2();
            assert!((got - stops).abs() < 0.3, "{stops}: {got}");
        }
    }

    #[test]
    fn the_oracle_and_the_true_noise_model_are_consistent() {
        // A linear camera without pedestal: v = code / mid, Var(v) from electrons.
        let case = Case {
            family: "linear",
            curve: Curve::Linear,
            bits: 12,
            black: 0,
            noise: NOISE_LEVELS[1],
            times: vec![1.0, 4.0, 16.0],
            jpeg: None,
            scene_stops: 10.0,
            seed: 1,
        };
        let r = render(&case).unwrap();
        // x_mid = 2048/4095 of full well.
        let unit = 20_000.0 * 2048.0 / 4095.0;
        assert!((r.noise.shot - 1.0 / unit).abs() < 1e-12);
        let valid = measurable(&r.stack, 0);
        let m = merge(
            &r.stack,
            &r.response,
            &MergeMethod::NoiseOptimal(NoiseMergeParams {
                noise: NoiseSource::Given(r.noise),
                ..Default::default()
            }),
            None,
            &hdrkit_core::no_progress,
        )
        .unwrap();
        let e = median_relative_error(&m.radiance, &r.truth, &valid);
        assert!(e < 0.02, "{e}");
        // The true model's uncertainty covers the true error as a Gaussian's would.
        let (one, two) = coverage(&m, &r.truth, &valid).unwrap();
        assert!(
            (one - 0.68).abs() < 0.06 && (two - 0.95).abs() < 0.04,
            "{one} {two}"
        );
    }
}
