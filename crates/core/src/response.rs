use crate::error::{CoreError, Result};

/// An inverse camera response f⁻¹: for every code `0..2^bits` and channel, the linear relative
/// exposure (irradiance × time) that produced it. Channels are in image order (R, G, B or Y).
///
/// The absolute scale is arbitrary; hdrkit's calibrations fix it with f⁻¹(mid code) = 1, as Debevec
/// and OpenCV do.
#[derive(Clone, Debug, PartialEq)]
pub struct Response {
    bits: u8,
    channels: Vec<Vec<f64>>,
}

impl Response {
    /// Builds a response from one table per channel, each `2^bits` long, finite and non-negative.
    pub fn new(bits: u8, channels: Vec<Vec<f64>>) -> Result<Self> {
        if !(1..=16).contains(&bits) {
            return Err(CoreError::BitDepth(format!(
                "response bit depth {bits} is outside 1..=16"
            )));
        }
        if channels.is_empty() {
            return Err(CoreError::Response("response has no channels".into()));
        }
        let levels = 1usize << bits;
        for (c, t) in channels.iter().enumerate() {
            if t.len() != levels {
                return Err(CoreError::Response(format!(
                    "channel {c} has {} entries, a {bits}-bit response needs {levels}",
                    t.len()
                )));
            }
            if let Some(z) = t.iter().position(|v| !v.is_finite() || *v < 0.0) {
                return Err(CoreError::Response(format!(
                    "channel {c} has an invalid value {} at code {z}",
                    t[z]
                )));
            }
        }
        Ok(Response { bits, channels })
    }

    /// Checks that every channel can order radiance: `f⁻¹` must rise from the first code to the
    /// last. A constant, all-zero or reversed (decreasing) table would merge every pixel to the
    /// same or an inverted value, so merges and response readers refuse it. Local dips are
    /// allowed (recovered curves have them at the rarely used ends; calibrations repair them).
    pub fn check_increasing(&self) -> Result<()> {
        for (c, t) in self.channels.iter().enumerate() {
            let (first, last) = (t[0], t[t.len() - 1]);
            if last <= first {
                let what = if t.iter().all(|&v| v == 0.0) {
                    "is zero at every code".to_string()
                } else if last == first {
                    format!("is {first} at both the first and the last code (a constant curve?)")
                } else {
                    format!("decreases from {first} at code 0 to {last} at the last code")
                };
                return Err(CoreError::Response(format!(
                    "channel {c} of the response {what}; f⁻¹ must increase with the code"
                )));
            }
        }
        Ok(())
    }

    /// The linear response `f⁻¹(z) = z / (levels/2)`, so that the middle code maps to 1.
    pub fn linear(bits: u8, channels: usize) -> Result<Self> {
        let levels = 1usize << bits.min(16);
        let half = (levels / 2) as f64;
        let t: Vec<f64> = (0..levels).map(|z| z as f64 / half).collect();
        Self::new(bits, vec![t; channels.max(1)])
    }

    /// Declared bit depth of the codes this response maps.
    pub fn bits(&self) -> u8 {
        self.bits
    }
    /// Number of code levels.
    pub fn levels(&self) -> usize {
        1usize << self.bits
    }
    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.channels.len()
    }
    /// Table of channel `c`.
    pub fn channel(&self, c: usize) -> &[f64] {
        &self.channels[c]
    }
    /// All channel tables.
    pub fn tables(&self) -> &[Vec<f64>] {
        &self.channels
    }

    /// The same curve laid out over `2^bits` codes, by linear interpolation on normalised codes
    /// `z / (levels − 1)`. A 16-bit image whose codes are 8-bit codes × 257 therefore sees exactly
    /// the 8-bit table.
    pub fn resample(&self, bits: u8) -> Result<Response> {
        if bits == self.bits {
            return Ok(self.clone());
        }
        let src = self.levels();
        let dst = 1usize << bits;
        let scale = (src - 1) as f64 / (dst - 1) as f64;
        let channels = self
            .channels
            .iter()
            .map(|t| {
                (0..dst)
                    .map(|z| {
                        let x = z as f64 * scale;
                        let i = (x.floor() as usize).min(src - 2);
                        let f = x - i as f64;
                        t[i] * (1.0 - f) + t[i + 1] * f
                    })
                    .collect()
            })
            .collect();
        Response::new(bits, channels)
    }

    /// This response with `channels` channels: a one-channel curve is repeated, an equal count is kept.
    pub fn with_channels(&self, channels: usize) -> Result<Response> {
        match (self.channels.len(), channels) {
            (a, b) if a == b => Ok(self.clone()),
            (1, b) => Response::new(self.bits, vec![self.channels[0].clone(); b]),
            (a, b) => Err(CoreError::Response(format!(
                "response has {a} channels but the images have {b}"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_8_to_16_bits_hits_the_x257_codes_exactly() {
        let r = Response::new(
            8,
            vec![(0..256).map(|z| ((z as f64) / 255.0).powf(2.2)).collect()],
        )
        .unwrap();
        let r16 = r.resample(16).unwrap();
        for z in 0..256 {
            assert!((r16.channel(0)[z * 257] - r.channel(0)[z]).abs() < 1e-12);
        }
    }

    #[test]
    fn wrong_lengths_and_values_are_rejected() {
        assert!(Response::new(8, vec![vec![1.0; 255]]).is_err());
        let mut t = vec![1.0; 256];
        t[3] = f64::NAN;
        assert!(Response::new(8, vec![t]).is_err());
    }
}
