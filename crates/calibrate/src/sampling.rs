//! Sample selection for response recovery: which pixels to follow through the exposures, and the
//! code each one shows in every frame.

use crate::error::{CalibrateError, Result};
use hdrkit_core::ExposureStack;
use rand::{Rng, SeedableRng};

/// How calibration picks the pixels whose codes it follows through the exposures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// Single pixels on a regular grid laid out as OpenCV's `CalibrateDebevec(random=false)`:
    /// `nx = floor(sqrt(n·W/H))`, `ny = n / nx`, integer steps `W/nx`, `H/ny`, first point at half
    /// a step. The count can fall below `n` (640×480 with 70 gives 9×7 = 63).
    Grid,
    /// `n` single pixels at uniformly random positions from a seeded PCG generator (duplicates
    /// removed).
    Random {
        /// Generator seed.
        seed: u64,
    },
    /// `n` small square patches at seeded random positions; each observation is the patch's
    /// **mean code**, a fractional code level. Averaging `(2r+1)²` pixels divides sensor
    /// noise by `2r+1` and dithers quantisation, which single-pixel samples carry straight into
    /// the curve. A frame in which any pixel of the patch is black (0) or clipped (max) gives no
    /// observation for that patch (a mean over a clipped pixel is biased).
    Patches {
        /// Generator seed.
        seed: u64,
        /// Patch half-width r (patches are `(2r+1)²` pixels).
        radius: usize,
    },
}

impl Default for Sampling {
    /// 3×3 patches, seed 0.
    fn default() -> Self {
        Sampling::Patches { seed: 0, radius: 1 }
    }
}

impl Sampling {
    /// Short name (`grid`, `random`, `patches`).
    pub fn name(&self) -> &'static str {
        match self {
            Sampling::Grid => "grid",
            Sampling::Random { .. } => "random",
            Sampling::Patches { .. } => "patches",
        }
    }
}

/// Chosen sample positions: pixel indices `y·W + x` (patch centres) and the patch half-width.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    /// Pixel index of every sample (the centre of its patch).
    pub points: Vec<usize>,
    /// Patch half-width; 0 for single pixels.
    pub radius: usize,
}

/// Picks about `n` samples in `stack` with `method`.
pub fn select_samples(method: Sampling, n: usize, stack: &ExposureStack) -> Result<Samples> {
    let (width, height) = (stack.width(), stack.height());
    if n == 0 {
        return Err(CalibrateError::Parameter(
            "the sample count must be positive".into(),
        ));
    }
    match method {
        Sampling::Grid => {
            let nx = ((n as f64 * width as f64 / height as f64).sqrt() as usize).clamp(1, width);
            let ny = (n / nx).clamp(1, height);
            let (sx, sy) = (width / nx, height / ny);
            let mut points = Vec::with_capacity(nx * ny);
            for i in 0..nx {
                for j in 0..ny {
                    let (x, y) = (sx / 2 + i * sx, sy / 2 + j * sy);
                    if x < width && y < height {
                        points.push(y * width + x);
                    }
                }
            }
            Ok(Samples { points, radius: 0 })
        }
        Sampling::Random { seed } => {
            let points = random_points(seed, n, 0, width, height);
            Ok(Samples { points, radius: 0 })
        }
        Sampling::Patches { seed, radius } => {
            if 2 * radius + 1 > width.min(height) {
                return Err(CalibrateError::Parameter(format!(
                    "patch radius {radius} does not fit a {width}x{height} image"
                )));
            }
            Ok(Samples {
                points: random_points(seed, n, radius, width, height),
                radius,
            })
        }
    }
}

/// Up to `n` distinct random pixel indices at least `margin` pixels from every border.
fn random_points(seed: u64, n: usize, margin: usize, width: usize, height: usize) -> Vec<usize> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let (w, h) = (width - 2 * margin, height - 2 * margin);
    let mut out: Vec<usize> = (0..n.min(w * h))
        .map(|_| {
            let (x, y) = (
                margin + rng.random_range(0..w),
                margin + rng.random_range(0..h),
            );
            y * width + x
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The code every sample shows in every frame, for channel `c`: `obs[i][j]` is sample i in frame
/// j, the mean code of its patch (exact integer codes for single pixels), or `None` where a
/// patch touches a black or clipped pixel.
pub fn observe(stack: &ExposureStack, samples: &Samples, c: usize) -> Vec<Vec<Option<f64>>> {
    let w = stack.width();
    let r = samples.radius;
    let top = (stack.levels() - 1) as u16;
    samples
        .points
        .iter()
        .map(|&p| {
            let (cx, cy) = (p % w, p / w);
            stack
                .frames()
                .iter()
                .map(|f| {
                    if r == 0 {
                        return Some(f.image.code(p, c) as f64);
                    }
                    let mut sum = 0u64;
                    for y in cy - r..=cy + r {
                        for x in cx - r..=cx + r {
                            let v = f.image.code(y * w + x, c);
                            if v == 0 || v == top {
                                return None;
                            }
                            sum += u64::from(v);
                        }
                    }
                    Some(sum as f64 / ((2 * r + 1) * (2 * r + 1)) as f64)
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::{CodeImage, Frame};

    fn flat_stack(w: usize, h: usize) -> ExposureStack {
        let frames = [1.0, 2.0]
            .iter()
            .map(|&t| Frame {
                image: CodeImage::from_u8(
                    w,
                    h,
                    1,
                    (0..w * h).map(|i| (i % 200) as u8 + 20).collect(),
                )
                .unwrap(),
                time: t,
                name: format!("{t}"),
            })
            .collect();
        ExposureStack::new(frames).unwrap()
    }

    #[test]
    fn grid_reproduces_opencv_counts() {
        // REFERENCE §1.1: 640×480 with 70 samples gives 9×7 = 63 points; 1500×1000 gives 70.
        let s = select_samples(Sampling::Grid, 70, &flat_stack(640, 480)).unwrap();
        assert_eq!(s.points.len(), 63);
        assert_eq!(
            select_samples(Sampling::Grid, 70, &flat_stack(1500, 1000))
                .unwrap()
                .points
                .len(),
            70
        );
        // First point at half a step: steps are 640/9 = 71 and 480/7 = 68.
        assert_eq!(s.points[0], 34 * 640 + 35);
    }

    #[test]
    fn random_is_seeded_and_in_range() {
        let st = flat_stack(100, 50);
        let a = select_samples(Sampling::Random { seed: 7 }, 500, &st).unwrap();
        let b = select_samples(Sampling::Random { seed: 7 }, 500, &st).unwrap();
        let c = select_samples(Sampling::Random { seed: 8 }, 500, &st).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.points.iter().all(|&i| i < 5000) && a.points.len() > 400);
    }

    #[test]
    fn patches_average_codes_and_skip_clipped_frames() {
        // One 3×3 patch: codes 10..18 around the centre in frame 0; one clipped pixel in frame 1.
        let (w, h) = (5, 5);
        let mut a = vec![100u8; w * h];
        let mut b = vec![100u8; w * h];
        for (k, (y, x)) in (1..4).flat_map(|y| (1..4).map(move |x| (y, x))).enumerate() {
            a[y * w + x] = 10 + k as u8;
        }
        b[2 * w + 3] = 255;
        let frames = vec![
            Frame {
                image: CodeImage::from_u8(w, h, 1, a).unwrap(),
                time: 1.0,
                name: "a".into(),
            },
            Frame {
                image: CodeImage::from_u8(w, h, 1, b).unwrap(),
                time: 2.0,
                name: "b".into(),
            },
        ];
        let stack = ExposureStack::new(frames).unwrap();
        let s = Samples {
            points: vec![2 * w + 2],
            radius: 1,
        };
        assert_eq!(observe(&stack, &s, 0), vec![vec![Some(14.0), None]]);
        let picked = select_samples(Sampling::Patches { seed: 1, radius: 1 }, 3, &stack).unwrap();
        assert!(picked
            .points
            .iter()
            .all(|&p| (1..4).contains(&(p % w)) && (1..4).contains(&(p / w))));
    }
}
