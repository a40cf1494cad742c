//! The virtual camera: exposure, sensor noise, response curve, quantisation.

use crate::curve::{inverse_table, Curve, Prepared};
use crate::error::{Result, SimError};
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame, Radiance, Response};
use rand::SeedableRng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

/// Largest full-well capacity accepted (keeps Poisson means far inside the sampler's range).
pub const MAX_FULL_WELL: f64 = 1e12;

/// A virtual camera. A pixel of radiance `L` exposed for `t` seconds collects the normalised
/// exposure `x = L·t` (1 = full well; `x ≥ 1` saturates to the top code). Then, in order:
///
/// 1. **noise, in the linear domain**: `e = x·full_well` electrons; with `shot_noise`,
///    `e ~ Poisson(x·full_well)`; plus Gaussian read noise `N(0, read_noise²)`; `x' = min(e/full_well, 1)`;
/// 2. **the response curve**: `y = f(x')` ([`Curve`]); negative `x'` (read noise in the dark) stays
///    negative through a [`Curve::Linear`] curve, so it can dip below a black level, and is 0 for
///    the others;
/// 3. **quantisation**: `z = round(black + y·(M − 1 − black))`, clamped to `0..=M − 1`, `M = 2^bits`.
///
/// Noise is deterministic for a seed: every image row draws from its own PCG stream seeded from
/// `(seed, frame index, row)`, so rows render in parallel (rayon) and the codes do not depend on
/// the number of threads. To render single-threaded, call it inside a one-thread rayon pool
/// (`ThreadPoolBuilder::new().num_threads(1).build()?.install(...)`).
///
/// Radiance may come from a scene ([`crate::Scene`]) or from any file the caller has read into a
/// [`Radiance`]; any channel count works (multi-channel tables need a matching count).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Forward response curve. Default: [`Curve::Srgb`] (what an 8-bit JPEG/PNG camera applies).
    pub curve: Curve,
    /// Bits per code, 1..=16. Default: 8. Codes are stored as `u8` up to 8 bits, else `u16`.
    pub bits: u8,
    /// Electrons at the saturating exposure `x = 1`. It sets the signal-to-noise ratio of both
    /// noises (read noise is in electrons). Default: 20 000 e⁻ (a mid-size CMOS pixel).
    /// **0 means a noise-free camera** (no shot noise, and read noise is ignored as it has no scale).
    pub full_well_electrons: f64,
    /// Whether photon shot noise (Poisson on `x·full_well`) is simulated. Default: true. Turn it
    /// off for a read-noise-only sensor (the case where Robertson's t² weighting is optimal).
    pub shot_noise: bool,
    /// Standard deviation of the Gaussian read noise, electrons. Default: 5 e⁻.
    pub read_noise_electrons: f64,
    /// Code of zero exposure (the pedestal raw files carry, e.g. 512 at 14 bits); the curve spans
    /// `black..=M − 1`. Default: 0. Must be below the middle code `M/2`.
    pub black_level: u16,
    /// Seed of the noise. Default: 0.
    pub seed: u64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            curve: Curve::Srgb,
            bits: 8,
            full_well_electrons: 20_000.0,
            shot_noise: true,
            read_noise_electrons: 5.0,
            black_level: 0,
            seed: 0,
        }
    }
}

impl Camera {
    /// A camera without noise (full well 0), with the given curve and bit depth.
    pub fn noiseless(curve: Curve, bits: u8) -> Camera {
        Camera {
            curve,
            bits,
            full_well_electrons: 0.0,
            read_noise_electrons: 0.0,
            ..Camera::default()
        }
    }

    /// Number of code levels, `2^bits`.
    pub fn levels(&self) -> usize {
        1usize << self.bits.min(16)
    }

    /// Whether any noise is simulated.
    pub fn is_noisy(&self) -> bool {
        self.full_well_electrons > 0.0 && (self.shot_noise || self.read_noise_electrons > 0.0)
    }

    /// Checks every parameter (bit depth, noise, black level, curve).
    pub fn validate(&self) -> Result<()> {
        self.prepare().map(|_| ())
    }

    fn prepare(&self) -> Result<Prepared> {
        if !(1..=16).contains(&self.bits) {
            return Err(SimError::Parameter(format!(
                "bit depth {} is outside 1..=16",
                self.bits
            )));
        }
        let fw = self.full_well_electrons;
        if !(fw.is_finite() && (0.0..=MAX_FULL_WELL).contains(&fw)) {
            return Err(SimError::Parameter(format!(
                "full well {fw} e- must be finite and within 0..={MAX_FULL_WELL}"
            )));
        }
        let rn = self.read_noise_electrons;
        if !(rn.is_finite() && rn >= 0.0) {
            return Err(SimError::Parameter(format!(
                "read noise {rn} e- must be finite and non-negative"
            )));
        }
        let mid = self.levels() / 2;
        if usize::from(self.black_level) >= mid {
            return Err(SimError::Parameter(format!(
                "black level {} is not below the middle code {mid} of a {}-bit camera",
                self.black_level, self.bits
            )));
        }
        self.curve.prepare()
    }

    /// The true inverse response of this camera as a calibration would recover it from its codes:
    /// entry `z` is `f⁻¹((z − black)/(M − 1 − black))` (0 at and below the black level), scaled so
    /// that the middle code `M/2` maps to 1. Without a black level this is
    /// [`Curve::inverse_response`].
    pub fn inverse_response(&self, channels: usize) -> Result<Response> {
        let p = self.prepare()?;
        inverse_table(&p, self.bits, channels, self.black_level)
    }

    /// The noise-free code of normalised exposure `x` in channel `channel` (saturating at `x ≥ 1`).
    pub fn ideal_code(&self, x: f64, channel: usize) -> Result<u16> {
        let p = self.prepare()?;
        Ok(self.quantise(&p, if x >= 1.0 { 1.0 } else { x }, channel))
    }

    #[inline]
    fn quantise(&self, p: &Prepared, x: f64, channel: usize) -> u16 {
        let top = (self.levels() - 1) as f64;
        let y = if x < 0.0 && p.is_linear() {
            x
        } else {
            p.forward(x, channel)
        };
        let black = f64::from(self.black_level);
        (black + y * (top - black)).round().clamp(0.0, top) as u16
    }

    /// Exposes `radiance` for `time` seconds. `frame_index` selects the noise stream (use the
    /// frame's position in its stack). Negative radiance counts as 0; NaN or infinity is an error.
    pub fn expose(&self, radiance: &Radiance, time: f64, frame_index: u64) -> Result<CodeImage> {
        let p = self.prepare()?;
        if !(time.is_finite() && time > 0.0) {
            return Err(SimError::Parameter(format!(
                "exposure time {time} s is not a positive finite number"
            )));
        }
        if let Some((x, y, value)) = radiance.first_non_finite() {
            return Err(SimError::NonFinite { x, y, value });
        }
        let (w, h, ch) = (radiance.width(), radiance.height(), radiance.channels());
        p.check_channels(ch)?;
        let mut codes = vec![0u16; w * h * ch];
        if !codes.is_empty() {
            codes
                .par_chunks_mut(w * ch)
                .enumerate()
                .for_each(|(y, out)| {
                    self.expose_row(&p, radiance.row(y), ch, time, frame_index, y, out);
                });
        }
        let data = if self.bits <= 8 {
            CodeData::U8(codes.into_iter().map(|z| z as u8).collect())
        } else {
            CodeData::U16(codes)
        };
        Ok(CodeImage::new(w, h, ch, self.bits, data)?)
    }

    #[allow(clippy::too_many_arguments)]
    fn expose_row(
        &self,
        p: &Prepared,
        row: &[f32],
        ch: usize,
        time: f64,
        frame: u64,
        y: usize,
        out: &mut [u16],
    ) {
        let top = (self.levels() - 1) as u16;
        let noisy = self.is_noisy();
        let fw = self.full_well_electrons;
        let read = self.read_noise_electrons;
        let mut rng = Pcg64Mcg::seed_from_u64(row_seed(self.seed, frame, y as u64));
        for (i, (&v, z)) in row.iter().zip(out.iter_mut()).enumerate() {
            let c = i % ch;
            let mut x = f64::from(v) * time;
            if x.is_nan() || x <= 0.0 {
                x = 0.0;
            }
            if x >= 1.0 {
                *z = top;
                continue;
            }
            if noisy {
                let mut e = x * fw;
                if self.shot_noise && e > 0.0 {
                    e = match Poisson::new(e) {
                        Ok(d) => d.sample(&mut rng),
                        Err(_) => e,
                    };
                }
                if read > 0.0 {
                    let n: f64 = StandardNormal.sample(&mut rng);
                    e += read * n;
                }
                x = (e / fw).min(1.0);
            }
            *z = self.quantise(p, x, c);
        }
    }

    /// Exposes `radiance` once per time; frame `i` uses noise stream `i`.
    pub fn render_stack(&self, radiance: &Radiance, times: &[f64]) -> Result<Vec<CodeImage>> {
        times
            .iter()
            .enumerate()
            .map(|(i, &t)| self.expose(radiance, t, i as u64))
            .collect()
    }

    /// [`Camera::render_stack`] wrapped as a validated [`ExposureStack`] (frames named
    /// `simulated frame i (t s)`); needs at least two distinct times.
    pub fn stack(&self, radiance: &Radiance, times: &[f64]) -> Result<ExposureStack> {
        let frames = self
            .render_stack(radiance, times)?
            .into_iter()
            .zip(times)
            .enumerate()
            .map(|(i, (image, &time))| Frame {
                image,
                time,
                name: format!("simulated frame {i} ({time} s)"),
            })
            .collect();
        Ok(ExposureStack::new(frames)?)
    }
}

/// SplitMix64 finaliser: a bijective 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of the noise stream of one row of one frame.
fn row_seed(seed: u64, frame: u64, row: u64) -> u64 {
    mix(mix(mix(seed) ^ frame) ^ row.rotate_left(32))
}
