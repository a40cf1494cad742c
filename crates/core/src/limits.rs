//! Resource limits: how large an image any reader or kernel may create.
//!
//! A file's header (or a command-line size) declares how many pixels follow; hostile or corrupt
//! files declare billions. Every reader and every kernel that allocates an image from a declared
//! size asks [`check_image`] first, so a bad size is a clear error before any memory is taken,
//! not an allocation abort.
//!
//! Two limits apply to each image: its pixel count ([`Limits::max_pixels`]) and the memory its
//! samples need as f32 values ([`Limits::max_bytes`]) — every stage computes in f32, so even a
//! file of 8-bit codes is counted at 4 bytes a sample.
//!
//! The defaults are 1 gigapixel and 384 MiB: 33-megapixel RGB or 100-megapixel mono images.
//! The memory limit is what keeps a hostile file bounded: a small file may declare any size, and
//! the commands need several times the image's f32 size (measured on files declaring the largest
//! allowed image: `info` 3.1×, `convert` 2.1×, `tonemap` 2.7–4.1× for the global operators and
//! 5.4× for Mantiuk's, `polar stokes` 4.4×), so 384 MiB keeps every single-file command under
//! 2 GiB. Larger frames (45-megapixel RGB and up) need the limit raised. They are process-wide:
//! set them with [`Limits::set`] (the CLI's `--max-pixels` and `--max-memory`), or the
//! `HDRKIT_MAX_PIXELS` and `HDRKIT_MAX_BYTES` environment variables.

use crate::error::{CoreError, Result};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// The limits in force.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most pixels (width × height) one image may have.
    pub max_pixels: u64,
    /// Most bytes one image's samples may need as f32 values.
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_pixels: 1 << 30,
            max_bytes: 384 << 20,
        }
    }
}

static MAX_PIXELS: AtomicU64 = AtomicU64::new(0);
static MAX_BYTES: AtomicU64 = AtomicU64::new(0);
static FROM_ENV: OnceLock<()> = OnceLock::new();

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&v| v > 0)
        .unwrap_or(default)
}

impl Limits {
    /// The limits in force: those last [`set`](Limits::set), else the environment's, else the
    /// defaults.
    pub fn current() -> Limits {
        FROM_ENV.get_or_init(|| {
            let d = Limits::default();
            let _ = MAX_PIXELS.compare_exchange(
                0,
                env_or("HDRKIT_MAX_PIXELS", d.max_pixels),
                Ordering::Relaxed,
                Ordering::Relaxed,
            );
            let _ = MAX_BYTES.compare_exchange(
                0,
                env_or("HDRKIT_MAX_BYTES", d.max_bytes),
                Ordering::Relaxed,
                Ordering::Relaxed,
            );
        });
        Limits {
            max_pixels: MAX_PIXELS.load(Ordering::Relaxed),
            max_bytes: MAX_BYTES.load(Ordering::Relaxed),
        }
    }

    /// Makes `self` the limits for the rest of the process. Zero fields are refused.
    pub fn set(self) -> Result<()> {
        if self.max_pixels == 0 || self.max_bytes == 0 {
            return Err(CoreError::Parameter(
                "the pixel and memory limits must be positive".into(),
            ));
        }
        FROM_ENV.get_or_init(|| ());
        MAX_PIXELS.store(self.max_pixels, Ordering::Relaxed);
        MAX_BYTES.store(self.max_bytes, Ordering::Relaxed);
        Ok(())
    }
}

/// Checks that an image of `width × height` pixels with `channels` samples of
/// `bytes_per_sample` each is within the [`Limits`] in force; `what` names it in the error
/// ("a 100000×100000 image (the file's header) exceeds ...").
pub fn check_image(
    width: usize,
    height: usize,
    channels: usize,
    bytes_per_sample: usize,
    what: &str,
) -> Result<()> {
    let limits = Limits::current();
    let pixels = (width as u128) * (height as u128);
    let bytes = pixels
        .saturating_mul(channels as u128)
        .saturating_mul(bytes_per_sample as u128);
    if pixels > limits.max_pixels as u128 {
        return Err(CoreError::Limit(format!(
            "{what}: {width}×{height} is {pixels} pixels, more than the limit of {} \
             (raise it with --max-pixels or HDRKIT_MAX_PIXELS)",
            limits.max_pixels
        )));
    }
    if bytes > limits.max_bytes as u128 {
        return Err(CoreError::Limit(format!(
            "{what}: {width}×{height}×{channels} needs {} MiB, more than the limit of {} MiB \
             (raise it with --max-memory or HDRKIT_MAX_BYTES)",
            bytes >> 20,
            limits.max_bytes >> 20
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_past_either_limit_are_refused_and_named() {
        // The defaults (nothing in this test process sets other limits).
        assert!(check_image(6000, 4000, 3, 4, "frame").is_ok());
        assert!(check_image(8192, 5464, 3, 4, "45 Mpx").is_err());
        let e = check_image(100_000, 100_000, 3, 4, "the header").unwrap_err();
        assert!(e.to_string().contains("the header") && e.to_string().contains("pixels"));
        // Within the pixel count but not the memory: 1 Gpx of f32 RGB is 12 GiB.
        let e = check_image(1 << 15, 1 << 15, 3, 4, "x").unwrap_err();
        assert!(e.to_string().contains("MiB"), "{e}");
        // No overflow on absurd declarations.
        assert!(check_image(usize::MAX, usize::MAX, usize::MAX, 8, "y").is_err());
    }
}
