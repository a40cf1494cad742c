//! Sample-pixel selection for response recovery.

use crate::error::{CalibrateError, Result};
use rand::{Rng, SeedableRng};

/// How calibration picks the pixels whose codes it follows through the exposures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// A regular grid laid out as OpenCV's `CalibrateDebevec(random=false)` does:
    /// `nx = floor(sqrt(n·W/H))`, `ny = n / nx`, integer steps `W/nx`, `H/ny`, first point at half
    /// a step. The count can fall below `n` (640×480 with 70 gives 9×7 = 63).
    Grid,
    /// `n` uniformly random pixel positions from a seeded PCG generator (reproducible; duplicates
    /// are removed).
    Random {
        /// Generator seed.
        seed: u64,
    },
}

impl Sampling {
    /// Parses `grid` or `random` (seed 0); `random:SEED` sets the seed.
    pub fn parse(s: &str) -> Option<Sampling> {
        let s = s.to_ascii_lowercase();
        match s.split_once(':') {
            None if s == "grid" => Some(Sampling::Grid),
            None if s == "random" => Some(Sampling::Random { seed: 0 }),
            Some(("random", seed)) => seed.parse().ok().map(|seed| Sampling::Random { seed }),
            _ => None,
        }
    }

    /// Short name (`grid`, `random`).
    pub fn name(&self) -> &'static str {
        match self {
            Sampling::Grid => "grid",
            Sampling::Random { .. } => "random",
        }
    }
}

/// Pixel indices (row-major `y·W + x`) of about `n` sample positions in a `width × height` image.
pub fn select_samples(method: Sampling, n: usize, width: usize, height: usize) -> Result<Vec<usize>> {
    if n == 0 || width == 0 || height == 0 {
        return Err(CalibrateError::Parameter(format!(
            "need a positive sample count and image size (samples {n}, image {width}x{height})"
        )));
    }
    match method {
        Sampling::Grid => {
            let nx = ((n as f64 * width as f64 / height as f64).sqrt() as usize).clamp(1, width);
            let ny = (n / nx).clamp(1, height);
            let (sx, sy) = (width / nx, height / ny);
            let mut out = Vec::with_capacity(nx * ny);
            for i in 0..nx {
                for j in 0..ny {
                    let (x, y) = (sx / 2 + i * sx, sy / 2 + j * sy);
                    if x < width && y < height {
                        out.push(y * width + x);
                    }
                }
            }
            Ok(out)
        }
        Sampling::Random { seed } => {
            let total = width * height;
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
            let mut out: Vec<usize> = (0..n.min(total)).map(|_| rng.random_range(0..total)).collect();
            out.sort_unstable();
            out.dedup();
            Ok(out)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_reproduces_opencv_counts() {
        // REFERENCE §1.1: 640×480 with 70 samples gives 9×7 = 63 points; 1500×1000 gives 70.
        assert_eq!(select_samples(Sampling::Grid, 70, 640, 480).unwrap().len(), 63);
        assert_eq!(select_samples(Sampling::Grid, 70, 1500, 1000).unwrap().len(), 70);
        let p = select_samples(Sampling::Grid, 70, 640, 480).unwrap();
        // First point at half a step: steps are 640/9 = 71 and 480/7 = 68.
        assert_eq!(p[0], 34 * 640 + 35);
    }

    #[test]
    fn random_is_seeded_and_in_range() {
        let a = select_samples(Sampling::Random { seed: 7 }, 500, 100, 50).unwrap();
        let b = select_samples(Sampling::Random { seed: 7 }, 500, 100, 50).unwrap();
        let c = select_samples(Sampling::Random { seed: 8 }, 500, 100, 50).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|&i| i < 5000) && a.len() > 400);
    }
}
