//! Re-exposure (seed 002 §3.3): radiance × time through the forward response, back to codes.

use crate::error::Result;
use hdrkit_core::{CodeData, CodeImage, CoreError, Radiance, Response};
use rayon::prelude::*;

/// The forward response of an inverse-response table: the code a camera with this response
/// records for a relative exposure v.
///
/// The table is made non-decreasing (running maximum) and code z is returned for v between the
/// midpoints of f⁻¹(z−1), f⁻¹(z) and f⁻¹(z), f⁻¹(z+1) — the nearest code in exposure. Exposures
/// above the top of the table clip to the largest code, below its bottom to 0.
pub struct Reexposer {
    bits: u8,
    /// Per channel, the `levels − 1` decision thresholds.
    thresholds: Vec<Vec<f32>>,
}

impl Reexposer {
    /// Prepares the forward lookup of `response`.
    pub fn new(response: &Response) -> Self {
        let thresholds = response
            .tables()
            .iter()
            .map(|t| {
                let mut run = f64::NEG_INFINITY;
                let mono: Vec<f64> = t
                    .iter()
                    .map(|&v| {
                        run = run.max(v);
                        run
                    })
                    .collect();
                mono.windows(2)
                    .map(|p| (0.5 * (p[0] + p[1])) as f32)
                    .collect()
            })
            .collect();
        Reexposer {
            bits: response.bits(),
            thresholds,
        }
    }

    /// The code of relative exposure `v` in channel `c` (NaN gives 0).
    #[inline]
    pub fn code(&self, c: usize, v: f32) -> u16 {
        if v.is_nan() {
            return 0;
        }
        self.thresholds[c].partition_point(|&m| m < v) as u16
    }

    /// Bit depth of the codes produced.
    pub fn bits(&self) -> u8 {
        self.bits
    }
}

/// The image a camera with inverse response `response` records of `radiance` in `time` seconds:
/// `z = f(E · t)`, at the response's bit depth. A one-channel response serves every channel.
pub fn reexpose(radiance: &Radiance, response: &Response, time: f64) -> Result<CodeImage> {
    if !(time.is_finite() && time > 0.0) {
        return Err(CoreError::Parameter(format!(
            "exposure time {time} s is not a positive finite number"
        ))
        .into());
    }
    let ch = radiance.channels();
    let r = response.with_channels(ch)?;
    let fwd = Reexposer::new(&r);
    let t = time as f32;
    let codes: Vec<u16> = radiance
        .data()
        .par_iter()
        .enumerate()
        .map(|(k, &e)| fwd.code(k % ch, e * t))
        .collect();
    let data = if r.bits() <= 8 {
        CodeData::U8(codes.into_iter().map(|z| z as u8).collect())
    } else {
        CodeData::U16(codes)
    };
    Ok(CodeImage::new(
        radiance.width(),
        radiance.height(),
        ch,
        r.bits(),
        data,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_codes_through_the_response() {
        // A gamma camera: f⁻¹(z) = (z/255)^2.2; the exposure of each code must give that code.
        let table: Vec<f64> = (0..256).map(|z| (z as f64 / 255.0).powf(2.2)).collect();
        let r = Response::new(8, vec![table.clone()]).unwrap();
        let fwd = Reexposer::new(&r);
        for (z, &v) in table.iter().enumerate() {
            assert_eq!(fwd.code(0, v as f32), z as u16);
        }
        assert_eq!(fwd.code(0, 10.0), 255, "over-exposure clips");
        let img = Radiance::from_vec(2, 1, 1, vec![table[100] as f32 / 4.0, 1e6]).unwrap();
        let codes = reexpose(&img, &r, 4.0).unwrap();
        assert_eq!((codes.code(0, 0), codes.code(1, 0)), (100, 255));
        assert!(reexpose(&img, &r, 0.0).is_err());
    }
}
