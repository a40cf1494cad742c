//! Radiance maps by file extension.

use std::path::Path;

use hdrkit_core::{CodeData, Radiance};

use crate::error::{IoError, Result};
use crate::{ext_lower, openexr, pfm, rgbe, tiff_float};

/// Options of [`write_radiance_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Store OpenEXR channels as f16 (half) instead of f32. Default `false`: f32, which is exact;
    /// half keeps about 3 significant digits and overflows to ∞ above 65504.
    pub exr_half: bool,
}

/// Reads a radiance map, choosing the format by extension (case-insensitive):
///
/// | extension | format |
/// |---|---|
/// | `.hdr`, `.pic` | Radiance RGBE ([`rgbe`](crate::rgbe)) |
/// | `.exr` | OpenEXR ([`openexr`](crate::openexr)) |
/// | `.pfm` | Portable Float Map ([`pfm`](crate::pfm)) |
/// | `.tif`, `.tiff` | float TIFF (8/16-bit integer TIFF mapped to [0, 1]) |
/// | `.png`, `.jpg`, `.jpeg` | integer codes divided by `2^bits − 1` (no sRGB decoding) |
///
/// The result has 1 or 3 channels. NaN and ±∞ are returned as stored; call [`ensure_finite`] to
/// reject them. Other extensions are [`IoError::Unsupported`].
pub fn read_radiance(path: &Path) -> Result<Radiance> {
    match ext_lower(path).as_str() {
        "hdr" | "pic" | "rgbe" => rgbe::read_hdr(path),
        "exr" => openexr::read_exr(path),
        "pfm" => pfm::read_pfm(path),
        "tif" | "tiff" => tiff_float::read_tiff_float(path),
        "png" | "jpg" | "jpeg" => {
            let codes = crate::read_codes(path)?;
            let max = ((1u32 << codes.bits()) - 1) as f32;
            let data: Vec<f32> = match codes.data() {
                CodeData::U8(v) => v.iter().map(|&x| f32::from(x) / max).collect(),
                CodeData::U16(v) => v.iter().map(|&x| f32::from(x) / max).collect(),
            };
            Radiance::from_vec(codes.width(), codes.height(), codes.channels(), data)
                .map_err(|e| IoError::decode(path, e.to_string()))
        }
        ext => Err(IoError::unsupported(
            path,
            format!(
                "unsupported radiance format {ext:?} (use .hdr, .pic, .exr, .pfm, .tif or .tiff)"
            ),
        )),
    }
}

/// Writes a 1- or 3-channel radiance map with default [`WriteOptions`] (see
/// [`write_radiance_with`]).
pub fn write_radiance(path: &Path, img: &Radiance) -> Result<()> {
    write_radiance_with(path, img, &WriteOptions::default())
}

/// Writes a radiance map, choosing the format by extension (case-insensitive): `.hdr`/`.pic`
/// (RGBE: negative values refused, NaN → 0, +∞ → the largest RGBE value, ≈1% precision), `.exr` (f32, or f16
/// with [`WriteOptions::exr_half`]), `.pfm` (f32, little-endian), `.tif`/`.tiff` (f32). The last three
/// store every value as is, non-finite ones included. Other extensions are
/// [`IoError::Unsupported`]. The write is atomic: on failure no file is left and an existing
/// file is kept.
pub fn write_radiance_with(path: &Path, img: &Radiance, opts: &WriteOptions) -> Result<()> {
    check_radiance_output(path)?;
    opts.check(path)?;
    match ext_lower(path).as_str() {
        "hdr" | "pic" | "rgbe" => rgbe::write_hdr(path, img),
        "exr" => openexr::write_exr(path, img, opts.exr_half),
        "pfm" => pfm::write_pfm(path, img),
        _ => tiff_float::write_tiff_float(path, img),
    }
}

impl WriteOptions {
    /// Checks that the options apply to `path`'s format: half floats are an OpenEXR option.
    pub fn check(&self, path: &Path) -> Result<()> {
        if self.exr_half && ext_lower(path) != "exr" {
            return Err(IoError::unsupported(
                path,
                "half floats are an OpenEXR option: name the output .exr or leave out the half option",
            ));
        }
        Ok(())
    }
}

/// Checks that [`write_radiance`] can write a file with this name's extension, so a command can
/// refuse an output before doing any work.
pub fn check_radiance_output(path: &Path) -> Result<()> {
    match ext_lower(path).as_str() {
        "hdr" | "pic" | "rgbe" | "exr" | "pfm" | "tif" | "tiff" => Ok(()),
        ext => Err(IoError::unsupported(
            path,
            format!(
                "unsupported radiance output format {ext:?} (use .hdr, .exr, .pfm, .tif or .tiff)"
            ),
        )),
    }
}

/// Fails with [`IoError::NonFinite`] at the first NaN or infinite value (row-major order);
/// `path` names the image in the error.
pub fn ensure_finite(path: &Path, img: &Radiance) -> Result<()> {
    match img.first_non_finite() {
        Some((x, y, value)) => Err(IoError::NonFinite {
            path: path.to_path_buf(),
            x,
            y,
            value,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_are_refused_for_other_formats() {
        let half = WriteOptions { exr_half: true };
        assert!(half.check(Path::new("a.exr")).is_ok());
        assert!(half.check(Path::new("a.EXR")).is_ok());
        let e = half.check(Path::new("a.pfm")).unwrap_err().to_string();
        assert!(e.contains("a.pfm") && e.contains("OpenEXR"), "{e}");
        assert!(WriteOptions::default().check(Path::new("a.pfm")).is_ok());
    }
}
