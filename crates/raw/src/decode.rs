//! Reading camera RAW files through `rawler` (the dnglab decoder; cargo feature `rawler`).
//!
//! Why rawler: of the maintained pure-Rust decoders it covers the most formats (Canon CR2 and
//! CR3, Nikon NEF, Sony ARW, Fujifilm RAF, Olympus ORF, Panasonic RW2, Pentax PEF, DNG with
//! lossless JPEG, deflate and JPEG XL, ...), is released regularly (0.8, 2025) and exposes the
//! black and white levels, colour matrices and EXIF hdrkit needs. `rawloader`, its ancestor, has
//! not been released since 2022 and has no CR3; `quickraw` covers a handful of formats. All
//! three are LGPL-2.1, hence the feature.
//!
//! What comes back is the *visible* area (the DNG `ActiveArea`, or the camera's masked borders
//! removed), the pattern and black levels shifted to its origin: the same pixels as LibRaw's
//! `raw_image_visible`.

use std::path::Path;

use crate::error::{RawError, Result};
use crate::frame::{RawFrame, RawInfo};

/// File extensions (lower case) of camera RAW formats. Headerless `.raw` mosaics are not among
/// them (hdrkit reads those with an explicit size, see `hdrkit_io::read_mosaic`).
pub const RAW_EXTENSIONS: &[&str] = &[
    "3fr", "ari", "arw", "cr2", "cr3", "crw", "dcr", "dng", "erf", "iiq", "kdc", "mef", "mos",
    "mrw", "nef", "nrw", "orf", "pef", "raf", "rw2", "rwl", "sr2", "srf", "srw",
];

/// Whether `path` names a camera RAW file (by its extension).
pub fn is_camera_raw(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| RAW_EXTENSIONS.contains(&e.as_str()))
}

/// Whether this build can decode camera RAW files (the `rawler` feature).
pub const CAN_DECODE: bool = cfg!(feature = "rawler");

/// Reads the first (main) image of a camera RAW file: the visible CFA codes with their pattern,
/// levels and metadata. The file is read whole within the memory limit; a decoder panic on a
/// hostile file becomes an error naming the file.
///
/// Errors: the file cannot be read; not a RAW format the decoder knows; a sensor that is not a
/// 2×2 Bayer (X-Trans, Foveon, monochrome, linear DNG) or floating-point data (a merged HDR DNG:
/// a radiance map, not a frame).
pub fn read_raw_file(path: &Path) -> Result<RawFrame> {
    #[cfg(feature = "rawler")]
    {
        let bytes =
            hdrkit_io::inputs::read(path).map_err(|e| RawError::file(path, e.to_string()))?;
        let frame = hdrkit_io::catch_decoder_panic(|| with_rawler::decode(&bytes, false))
            .map_err(|msg| {
                RawError::file(path, format!("the RAW decoder failed on this file ({msg})"))
            })?
            .map_err(|msg| RawError::file(path, msg))?;
        frame
            .validate()
            .map_err(|e| RawError::file(path, e.to_string()))?;
        Ok(frame)
    }
    #[cfg(not(feature = "rawler"))]
    {
        Err(RawError::file(
            path,
            "this build of hdrkit cannot decode camera RAW files: build it with the `raw` \
             feature (the default of the hdrkit command; hdrkit-raw's `rawler` feature)",
        ))
    }
}

/// What a RAW file says about a shot without its pixels: the metadata, and the sensor layout
/// where the file's image data can be read (`None` otherwise: a cut-off file still says when it
/// was taken).
#[derive(Clone, Debug, PartialEq)]
pub struct RawShotInfo {
    /// Camera, exposure and colour metadata.
    pub info: RawInfo,
    /// The visible area's size, pattern and levels.
    pub layout: Option<RawLayout>,
}

/// The visible area of a RAW frame: what [`RawFrame`] holds besides the codes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawLayout {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// The colour filter pattern.
    pub cfa: crate::frame::Bayer,
    /// Black level per site.
    pub black: [f32; 4],
    /// White level.
    pub white: f32,
}

impl RawLayout {
    fn of(f: &RawFrame) -> RawLayout {
        RawLayout {
            width: f.width,
            height: f.height,
            cfa: f.cfa,
            black: f.black,
            white: f.white,
        }
    }
}

/// Reads a RAW file's [`RawShotInfo`] (for grouping shots before the work).
pub fn read_raw_info(path: &Path) -> Result<RawShotInfo> {
    #[cfg(feature = "rawler")]
    {
        let bytes =
            hdrkit_io::inputs::read(path).map_err(|e| RawError::file(path, e.to_string()))?;
        hdrkit_io::catch_decoder_panic(|| with_rawler::shot_info(&bytes))
            .map_err(|msg| {
                RawError::file(path, format!("the RAW decoder failed on this file ({msg})"))
            })?
            .map_err(|msg| RawError::file(path, msg))
    }
    #[cfg(not(feature = "rawler"))]
    {
        read_raw_file(path).map(|f| RawShotInfo {
            layout: Some(RawLayout::of(&f)),
            info: f.info,
        })
    }
}

#[cfg(feature = "rawler")]
mod with_rawler {
    use rawler::decoders::RawDecodeParams;
    use rawler::formats::tiff::Rational;
    use rawler::imgop::xyz::Illuminant;
    use rawler::rawimage::{RawImageData, RawPhotometricInterpretation};
    use rawler::rawsource::RawSource;

    use crate::frame::{Bayer, CfaColour, RawFrame, RawInfo};

    fn ratio(r: &Rational) -> Option<f64> {
        (r.d != 0 && r.n != 0).then(|| f64::from(r.n) / f64::from(r.d))
    }

    /// The shot's metadata, with the size where the layout can be read.
    pub(super) fn shot_info(bytes: &[u8]) -> std::result::Result<super::RawShotInfo, String> {
        match decode(bytes, true) {
            Ok(f) => Ok(super::RawShotInfo {
                layout: Some(super::RawLayout::of(&f)),
                info: f.info,
            }),
            Err(_) => {
                let src = RawSource::new_from_slice(bytes);
                let decoder = rawler::get_decoder(&src)
                    .map_err(|e| format!("not a camera RAW file this build can decode ({e})"))?;
                let meta = decoder
                    .raw_metadata(&src, &RawDecodeParams::default())
                    .map_err(|e| format!("cannot read the RAW metadata ({e})"))?;
                Ok(super::RawShotInfo {
                    info: info_of(&meta, None, None),
                    layout: None,
                })
            }
        }
    }

    /// The metadata hdrkit keeps, from rawler's (the make and model as the image states them,
    /// the colour matrix from the decoded image where there is one).
    fn info_of(
        meta: &rawler::decoders::RawMetadata,
        image: Option<&rawler::RawImage>,
        neutral: Option<[f64; 3]>,
    ) -> RawInfo {
        let exif = &meta.exif;
        let iso = exif
            .iso_speed_ratings
            .map(f64::from)
            .or(exif.iso_speed.map(f64::from))
            .filter(|&v| v > 0.0);
        RawInfo {
            make: image.map_or_else(|| meta.make.clone(), |i| i.make.clone()),
            model: image.map_or_else(|| meta.model.clone(), |i| i.model.clone()),
            exposure_time_s: exif.exposure_time.as_ref().and_then(ratio),
            f_number: exif.fnumber.as_ref().and_then(ratio),
            iso,
            capture_time_s: exif.date_time_original.as_deref().and_then(|t| {
                hdrkit_io::exif_time_seconds(t, exif.sub_sec_time_original.as_deref())
            }),
            xyz_to_camera: image.and_then(colour_matrix),
            as_shot_neutral: neutral,
        }
    }

    /// Decodes `bytes` (only the metadata and geometry when `dummy`: the frame's data is then
    /// empty); errors are messages (the caller names the file).
    pub(super) fn decode(bytes: &[u8], dummy: bool) -> std::result::Result<RawFrame, String> {
        let src = RawSource::new_from_slice(bytes);
        let decoder = rawler::get_decoder(&src)
            .map_err(|e| format!("not a camera RAW file this build can decode ({e})"))?;
        let params = RawDecodeParams::default();
        let image = decoder
            .raw_image(&src, &params, dummy)
            .map_err(|e| format!("cannot decode the RAW image ({e})"))?;
        let meta = decoder
            .raw_metadata(&src, &params)
            .map_err(|e| format!("cannot read the RAW metadata ({e})"))?;
        let cfa = match &image.photometric {
            RawPhotometricInterpretation::Cfa(config) => config.cfa.clone(),
            RawPhotometricInterpretation::BlackIsZero => {
                return Err(
                    "a monochrome sensor (no colour filter array): hdrkit's RAW merge \
                            reads Bayer sensors only"
                        .into(),
                )
            }
            RawPhotometricInterpretation::LinearRaw => {
                return Err(
                    "a linear (already demosaiced) DNG: hdrkit's RAW merge reads Bayer \
                            CFA data only"
                        .into(),
                )
            }
        };
        if image.cpp != 1 {
            return Err(format!(
                "{} samples per pixel: hdrkit's RAW merge reads one-sample CFA data only",
                image.cpp
            ));
        }
        if cfa.width != 2 || cfa.height != 2 {
            return Err(format!(
                "a {}×{} colour filter pattern ({}): hdrkit reads 2×2 Bayer sensors only (not \
                 X-Trans)",
                cfa.width, cfa.height, cfa.name
            ));
        }
        let empty = Vec::new();
        let data = match &image.data {
            _ if dummy => &empty,
            RawImageData::Integer(v) => v,
            RawImageData::Float(_) => {
                return Err(
                    "floating-point CFA data (a merged HDR DNG?): a radiance map, not a \
                            camera frame to merge"
                        .into(),
                )
            }
        };
        let (full_w, full_h) = (image.width, image.height);
        if !dummy && data.len() < full_w * full_h {
            return Err(format!(
                "the decoder returned {} values for a {full_w}×{full_h} image",
                data.len()
            ));
        }
        // The visible area: the active area, trimmed to whole Bayer cells.
        let (x0, y0, w, h) = match image.active_area {
            Some(r) => (r.p.x, r.p.y, r.d.w, r.d.h),
            None => (0, 0, full_w, full_h),
        };
        if x0 + w > full_w || y0 + h > full_h {
            return Err(format!(
                "the active area {w}×{h} at ({x0}, {y0}) is outside the {full_w}×{full_h} image"
            ));
        }
        let (w, h) = (w & !1, h & !1);
        let mut sites = [CfaColour::Green; 4];
        for (i, s) in sites.iter_mut().enumerate() {
            let (x, y) = (x0 + (i & 1), y0 + (i >> 1));
            *s = CfaColour::from_index(cfa.color_at(y, x)).ok_or_else(|| {
                format!(
                    "the colour filter pattern {} has a colour other than red, green and blue",
                    cfa.name
                )
            })?;
        }
        let bayer = Bayer::new(sites).map_err(|e| e.to_string())?;
        let black = black_levels(&image.blacklevel, x0, y0)?;
        let white = image
            .whitelevel
            .0
            .iter()
            .copied()
            .min()
            .ok_or("the file gives no white level")? as f32;
        let mut visible = Vec::with_capacity(if dummy { 0 } else { w * h });
        if !dummy {
            for y in y0..y0 + h {
                visible.extend_from_slice(&data[y * full_w + x0..y * full_w + x0 + w]);
            }
        }
        let neutral = {
            let wb = image.wb_coeffs;
            (wb[..3].iter().all(|&c| c.is_finite() && c > 0.0)).then(|| {
                [
                    1.0 / f64::from(wb[0]),
                    1.0 / f64::from(wb[1]),
                    1.0 / f64::from(wb[2]),
                ]
            })
        };
        let info = info_of(&meta, Some(&image), neutral);
        Ok(RawFrame {
            width: w,
            height: h,
            data: visible,
            cfa: bayer,
            black,
            white,
            info,
        })
    }

    /// Per site of the visible area (origin `x0, y0` of the full image), the mean of the black
    /// levels of the repeat pattern's pixels with that site's parity.
    fn black_levels(
        b: &rawler::rawimage::BlackLevel,
        x0: usize,
        y0: usize,
    ) -> std::result::Result<[f32; 4], String> {
        let levels = b.as_vec();
        if b.cpp != 1 || b.width == 0 || b.height == 0 || levels.len() != b.width * b.height {
            return Ok([levels.first().copied().unwrap_or(0.0); 4]);
        }
        let mut sum = [0f64; 4];
        let mut n = [0usize; 4];
        // Over a 2×2-periodic span of the pattern (twice its size in each direction).
        for y in 0..2 * b.height {
            for x in 0..2 * b.width {
                let v = levels[((y0 + y) % b.height) * b.width + (x0 + x) % b.width];
                let s = Bayer::site(x, y);
                sum[s] += f64::from(v);
                n[s] += 1;
            }
        }
        let mut out = [0f32; 4];
        for s in 0..4 {
            out[s] = (sum[s] / n[s].max(1) as f64) as f32;
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err("the black levels are not finite".into());
        }
        Ok(out)
    }

    /// The XYZ → camera matrix for D65 (else the nearest daylight illuminant, else any).
    fn colour_matrix(image: &rawler::RawImage) -> Option<[[f64; 3]; 3]> {
        let (_, m) = image
            .color_matrix_find_first([
                Illuminant::D65,
                Illuminant::D55,
                Illuminant::D75,
                Illuminant::Daylight,
                Illuminant::FineWeather,
                Illuminant::D50,
            ])
            .or_else(|| {
                let mut all: Vec<_> = image.color_matrix.iter().collect();
                all.sort_by_key(|(i, _)| **i as u16);
                all.first().map(|(i, m)| (**i, (*m).clone()))
            })?;
        if m.len() < 9 || m.iter().any(|v| !v.is_finite()) || m.iter().all(|&v| v == 0.0) {
            return None;
        }
        let mut out = [[0.0; 3]; 3];
        for (r, row) in out.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = f64::from(m[r * 3 + c]);
            }
        }
        Some(out)
    }
}
