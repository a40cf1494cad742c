//! DNG files written by hdrkit: a Bayer CFA as integer codes (the virtual camera's frames) or as
//! 32-bit floats (a merged CFA), with its levels, colour matrix, white balance and exposure.
//!
//! # Layout
//!
//! One IFD, uncompressed strips, the host byte order (little endian on every platform hdrkit
//! builds for): `NewSubfileType` 0, `PhotometricInterpretation` 32803 (CFA), one sample per
//! pixel of 16-bit unsigned integers or 32-bit IEEE floats (`SampleFormat` 3), `Make`, `Model`,
//! `UniqueCameraModel` ("Make Model"), `Software` "hdrkit", `Orientation` 1, the 2×2 CFA
//! (`CFARepeatPatternDim`, `CFAPattern` with 0 red, 1 green, 2 blue, `CFAPlaneColor` 0 1 2,
//! `CFALayout` 1), `BlackLevel` per site (`BlackLevelRepeatDim` 2×2, RATIONAL), `WhiteLevel`
//! (LONG), `ColorMatrix1` (SRATIONAL, denominator 10 000) with `CalibrationIlluminant1` 21 (D65)
//! and `AsShotNeutral` when the [`RawInfo`] has them, `DNGVersion` 1.4 and `DNGBackwardVersion`
//! 1.1 for integer data, 1.4 for floats (the first version with floating-point data).
//!
//! The exposure — `ExposureTime`, `FNumber` (RATIONAL) and `ISOSpeedRatings` (SHORT, at most
//! 65 535) — is written twice, in IFD 0 as TIFF/EP places it and in an EXIF IFD (tag 34665) as
//! Exif does. rawler reads either. LibRaw (rawpy 0.28, LibRaw 0.22) reads the exposure time and
//! f-number from IFD 0 but the ISO speed only from the EXIF IFD (checked by renaming tags in a
//! written file; `tests/dng_rawpy.rs` checks the files as written).
//!
//! # Floating-point data and the white level
//!
//! DNG stores `WhiteLevel` as an integer, and both readers scale every sample as
//! `(value − black)/(white − black)`, floats included (rawler's `RawImage::apply_scaling`; the
//! float DNGs rawler itself writes are normalised, white 1 and black 0). So float data must be in
//! the units of its levels, and the white level must be a whole number: write normalised values
//! with `white = 1` and `black = [0; 4]`, or keep code units with the sensor's levels. Values
//! above the white level (a merge's highlights) and below the black level (noise) are written as
//! they are.
//!
//! LibRaw only returns integers: it converts float data to `u16` when it opens the file. Found by
//! experiment (every sample of files with white levels 1 to 100 000, exact in `f32` arithmetic):
//! with `m = max(white, largest sample, 1)` and `k = 16383/m` if `m < 4096` or `m > 32767`, else
//! `k = 1`, each sample becomes `trunc(max(v, 0)·k)`; when scaled, LibRaw's white level becomes
//! 16383 and each black level `trunc(trunc(black)·k)` (it reads black levels as integers first, so
//! a fractional black level such as a normalised one is lost). Normalised data therefore comes
//! back from rawpy on a 14-bit scale of the largest sample, rounded down: within `m/16383` of
//! `v·16383/m`.
//!
//! ```
//! use hdrkit_raw::dng::{encode_dng, DngData, DngImage};
//! use hdrkit_raw::{Bayer, RawInfo};
//!
//! let codes = vec![600u16; 4 * 2];
//! let info = RawInfo { make: "hdrkit".into(), model: "virtual camera".into(), ..RawInfo::default() };
//! let dng = encode_dng(&DngImage {
//!     width: 4,
//!     height: 2,
//!     data: DngData::U16(&codes),
//!     cfa: Bayer::RGGB,
//!     black: [512.0; 4],
//!     white: 16383.0,
//!     info: &info,
//! })
//! .unwrap();
//! assert_eq!(&dng[..4], b"II*\0");
//! ```

use std::io::{Cursor, Seek, Write};
use std::path::Path;

use tiff::encoder::colortype::{ColorType, Gray16, Gray32Float};
use tiff::encoder::{DirectoryEncoder, Rational, SRational, TiffEncoder, TiffKind, TiffValue};
use tiff::tags::Tag;

use crate::error::{RawError, Result};
use crate::frame::{Bayer, RawInfo};

/// The samples of a DNG image, `width × height`, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DngData<'a> {
    /// Integer codes (a sensor's frame), written as 16-bit unsigned integers.
    U16(&'a [u16]),
    /// Floating-point values (a merged CFA), written as 32-bit IEEE floats; every value finite.
    F32(&'a [f32]),
}

impl DngData<'_> {
    fn len(&self) -> usize {
        match self {
            DngData::U16(d) => d.len(),
            DngData::F32(d) => d.len(),
        }
    }
}

/// A CFA image and what a DNG says about it.
#[derive(Clone, Copy, Debug)]
pub struct DngImage<'a> {
    /// Width, pixels: even, at least 2.
    pub width: usize,
    /// Height, pixels: even, at least 2.
    pub height: usize,
    /// The samples.
    pub data: DngData<'a>,
    /// The colour filter pattern from the top-left pixel.
    pub cfa: Bayer,
    /// The black level per site, in site order (see [`Bayer`]); each in `0..white`.
    pub black: [f32; 4],
    /// The white level: a whole number, at most 65 535 for integer data and 2^24 for floats (see
    /// the module docs).
    pub white: f32,
    /// Camera, exposure and colour metadata; absent fields are left out of the file.
    pub info: &'a RawInfo,
}

impl crate::frame::RawFrame {
    /// The frame as a DNG image of its codes (for [`write_dng`]).
    pub fn dng(&self) -> DngImage<'_> {
        DngImage {
            width: self.width,
            height: self.height,
            data: DngData::U16(&self.data),
            cfa: self.cfa,
            black: self.black,
            white: self.white,
            info: &self.info,
        }
    }
}

/// DNG tags that the `tiff` crate does not name.
mod tags {
    pub const CFA_REPEAT_PATTERN_DIM: u16 = 33421;
    pub const CFA_PATTERN: u16 = 33422;
    pub const EXPOSURE_TIME: u16 = 33434;
    pub const F_NUMBER: u16 = 33437;
    pub const ISO_SPEED_RATINGS: u16 = 34855;
    pub const DATE_TIME_ORIGINAL: u16 = 36867;
    pub const SUB_SEC_TIME_ORIGINAL: u16 = 37521;
    pub const DNG_VERSION: u16 = 50706;
    pub const DNG_BACKWARD_VERSION: u16 = 50707;
    pub const UNIQUE_CAMERA_MODEL: u16 = 50708;
    pub const CFA_PLANE_COLOR: u16 = 50710;
    pub const CFA_LAYOUT: u16 = 50711;
    pub const BLACK_LEVEL_REPEAT_DIM: u16 = 50713;
    pub const BLACK_LEVEL: u16 = 50714;
    pub const WHITE_LEVEL: u16 = 50717;
    pub const COLOR_MATRIX_1: u16 = 50721;
    pub const AS_SHOT_NEUTRAL: u16 = 50728;
    pub const CALIBRATION_ILLUMINANT_1: u16 = 50778;
    /// EXIF LightSource / DNG CalibrationIlluminant code of D65.
    pub const D65: u16 = 21;
    /// PhotometricInterpretation of a colour filter array.
    pub const PHOTOMETRIC_CFA: u16 = 32803;
}

/// The denominator of the colour matrix entries (Adobe's).
const MATRIX_DENOMINATOR: i32 = 10_000;

/// Encodes `image` as a DNG file in memory.
pub fn encode_dng(image: &DngImage<'_>) -> Result<Vec<u8>> {
    let meta = Metadata::new(image)?;
    let (w, h) = (image.width as u32, image.height as u32);
    let mut buf = Cursor::new(Vec::new());
    let written = match image.data {
        DngData::U16(d) => encode::<Gray16, _>(&mut buf, w, h, d, &meta),
        DngData::F32(d) => encode::<Gray32Float, _>(&mut buf, w, h, d, &meta),
    };
    written.map_err(|e| RawError::Parameter(format!("encoding the DNG: {e}")))?;
    Ok(buf.into_inner())
}

/// Writes `image` as a DNG file at `path`, atomically (no half-written file, ever) and never over
/// one of the files being read (see `hdrkit_io::write_atomic`).
pub fn write_dng(path: &Path, image: &DngImage<'_>) -> Result<()> {
    let bytes = encode_dng(image)?;
    hdrkit_io::write_atomic_bytes(path, &bytes)?;
    Ok(())
}

/// Every tag value, checked and converted before the encoder starts.
struct Metadata {
    make: String,
    model: String,
    camera: String,
    cfa: [u8; 4],
    float: bool,
    black: [Rational; 4],
    white: u32,
    matrix: Option<[SRational; 9]>,
    neutral: Option<[Rational; 3]>,
    exposure_time: Option<Rational>,
    f_number: Option<Rational>,
    iso: Option<u16>,
    /// EXIF `DateTimeOriginal` and `SubSecTimeOriginal`.
    captured: Option<(String, String)>,
}

impl Metadata {
    fn new(image: &DngImage<'_>) -> Result<Metadata> {
        let (w, h) = (image.width, image.height);
        if w < 2 || h < 2 || w % 2 != 0 || h % 2 != 0 {
            return Err(RawError::Parameter(format!(
                "a DNG of {w}×{h} pixels: width and height must be even and at least 2 (whole \
                 Bayer cells)"
            )));
        }
        if u32::try_from(w).is_err() || u32::try_from(h).is_err() {
            return Err(RawError::Parameter(format!(
                "a DNG of {w}×{h} pixels is larger than TIFF can describe"
            )));
        }
        let n = w.saturating_mul(h);
        if image.data.len() != n {
            return Err(RawError::Parameter(format!(
                "a {w}×{h} DNG needs {n} samples, the data holds {}",
                image.data.len()
            )));
        }
        let float = matches!(image.data, DngData::F32(_));
        if let DngData::F32(d) = image.data {
            if let Some(i) = d.iter().position(|v| !v.is_finite()) {
                return Err(RawError::Parameter(format!(
                    "DNG sample ({}, {}) is {}, not a finite number",
                    i % w,
                    i / w,
                    d[i]
                )));
            }
        }
        // Floats: up to 2^24, where f32 still holds every whole number.
        let max_white = if float { 16_777_216.0 } else { 65535.0 };
        let wl = image.white;
        if !(wl.is_finite() && wl >= 1.0 && wl <= max_white && wl.fract() == 0.0) {
            return Err(RawError::Parameter(format!(
                "the DNG white level {wl} must be a whole number in 1..={max_white} (DNG stores it \
                 as an integer; normalise float data to white 1)"
            )));
        }
        if let Some(b) = image
            .black
            .iter()
            .find(|&&b| !(b.is_finite() && b >= 0.0 && b < wl))
        {
            return Err(RawError::Parameter(format!(
                "the black level {b} is not between 0 and the white level {wl}"
            )));
        }
        let black = image
            .black
            .map(|b| rational(f64::from(b), 1e-7).expect("black is below the white level"));
        let info = image.info;
        let positive = |name: &str, v: Option<f64>| -> Result<Option<Rational>> {
            match v {
                None => Ok(None),
                Some(x) if x.is_finite() && x > 0.0 => {
                    rational(x, 1e-12).map(Some).ok_or_else(|| {
                        RawError::Parameter(format!("the {name} {x} is too large for a DNG"))
                    })
                }
                Some(x) => Err(RawError::Parameter(format!(
                    "the {name} {x} is not a positive number"
                ))),
            }
        };
        let exposure_time = positive("exposure time", info.exposure_time_s)?;
        let f_number = positive("f-number", info.f_number)?;
        let iso = match info.iso {
            None => None,
            // ISOSpeedRatings is a SHORT: Exif saturates it at 65 535.
            Some(x) if x.is_finite() && x > 0.0 => Some(x.round().clamp(1.0, 65535.0) as u16),
            Some(x) => {
                return Err(RawError::Parameter(format!(
                    "the ISO speed {x} is not a positive number"
                )))
            }
        };
        let matrix = match info.xyz_to_camera {
            None => None,
            Some(m) => {
                let limit = f64::from(i32::MAX / MATRIX_DENOMINATOR);
                if m.iter()
                    .flatten()
                    .any(|v| !(v.is_finite() && v.abs() < limit))
                {
                    return Err(RawError::Parameter(format!(
                        "the colour matrix {m:?} has an entry that is not a finite number below \
                         {limit} in magnitude"
                    )));
                }
                let flat: Vec<f64> = m.iter().flatten().copied().collect();
                Some(std::array::from_fn(|i| SRational {
                    n: (flat[i] * f64::from(MATRIX_DENOMINATOR)).round() as i32,
                    d: MATRIX_DENOMINATOR,
                }))
            }
        };
        let neutral = match info.as_shot_neutral {
            None => None,
            Some(v) => {
                let r: Option<Vec<Rational>> = v
                    .iter()
                    .map(|&x| {
                        (x.is_finite() && x > 0.0)
                            .then(|| rational(x, 1e-12))
                            .flatten()
                    })
                    .collect();
                match r.and_then(|r| <[Rational; 3]>::try_from(r).ok()) {
                    Some(r) => Some(r),
                    None => {
                        return Err(RawError::Parameter(format!(
                            "the as-shot neutral {v:?} must be three positive numbers"
                        )))
                    }
                }
            }
        };
        Ok(Metadata {
            make: ascii(&info.make),
            model: ascii(&info.model),
            camera: ascii(&info.camera()),
            cfa: image.cfa.sites().map(|c| c.index() as u8),
            float,
            black,
            white: wl as u32,
            matrix,
            neutral,
            exposure_time,
            f_number,
            iso,
            captured: info
                .capture_time_s
                .filter(|t| t.is_finite() && *t >= 0.0)
                .map(hdrkit_io::exif_time_text),
        })
    }

    fn has_exposure(&self) -> bool {
        self.exposure_time.is_some()
            || self.f_number.is_some()
            || self.iso.is_some()
            || self.captured.is_some()
    }

    fn write_exposure<W: Write + Seek, K: TiffKind>(
        &self,
        dir: &mut DirectoryEncoder<'_, W, K>,
    ) -> tiff::TiffResult<()> {
        if let Some(t) = &self.exposure_time {
            dir.write_tag(Tag::Unknown(tags::EXPOSURE_TIME), t)?;
        }
        if let Some(f) = &self.f_number {
            dir.write_tag(Tag::Unknown(tags::F_NUMBER), f)?;
        }
        if let Some(iso) = self.iso {
            dir.write_tag(Tag::Unknown(tags::ISO_SPEED_RATINGS), iso)?;
        }
        if let Some((when, sub)) = &self.captured {
            dir.write_tag(Tag::Unknown(tags::DATE_TIME_ORIGINAL), when.as_str())?;
            dir.write_tag(Tag::Unknown(tags::SUB_SEC_TIME_ORIGINAL), sub.as_str())?;
        }
        Ok(())
    }
}

fn encode<C, W>(
    out: W,
    width: u32,
    height: u32,
    data: &[C::Inner],
    meta: &Metadata,
) -> tiff::TiffResult<()>
where
    C: ColorType,
    [C::Inner]: TiffValue,
    W: Write + Seek,
{
    let mut tiff = TiffEncoder::new(out)?;
    // The EXIF IFD first: the image's directory points at it, and an encoder can only have one
    // directory open at a time.
    let exif = if meta.has_exposure() {
        let mut dir = tiff.extra_directory()?;
        meta.write_exposure(&mut dir)?;
        Some(dir.finish_with_offsets()?)
    } else {
        None
    };
    let mut image = tiff.new_image::<C>(width, height)?;
    let dir = image.encoder();
    dir.write_tag(Tag::NewSubfileType, 0u32)?;
    // Overwrites the encoder's own (grey) interpretation: the directory is a map by tag.
    dir.write_tag(Tag::PhotometricInterpretation, tags::PHOTOMETRIC_CFA)?;
    if !meta.make.is_empty() {
        dir.write_tag(Tag::Make, meta.make.as_str())?;
    }
    if !meta.model.is_empty() {
        dir.write_tag(Tag::Model, meta.model.as_str())?;
    }
    dir.write_tag(Tag::Orientation, 1u16)?;
    dir.write_tag(Tag::Software, "hdrkit")?;
    dir.write_tag(Tag::Unknown(tags::CFA_REPEAT_PATTERN_DIM), [2u16, 2])?;
    dir.write_tag(Tag::Unknown(tags::CFA_PATTERN), &meta.cfa[..])?;
    meta.write_exposure(dir)?;
    if let Some(exif) = &exif {
        dir.write_tag(Tag::ExifDirectory, exif.offset)?;
    }
    dir.write_tag(Tag::Unknown(tags::DNG_VERSION), &[1u8, 4, 0, 0][..])?;
    let backward: [u8; 4] = if meta.float {
        [1, 4, 0, 0]
    } else {
        [1, 1, 0, 0]
    };
    dir.write_tag(Tag::Unknown(tags::DNG_BACKWARD_VERSION), &backward[..])?;
    dir.write_tag(
        Tag::Unknown(tags::UNIQUE_CAMERA_MODEL),
        meta.camera.as_str(),
    )?;
    dir.write_tag(Tag::Unknown(tags::CFA_PLANE_COLOR), &[0u8, 1, 2][..])?;
    dir.write_tag(Tag::Unknown(tags::CFA_LAYOUT), 1u16)?;
    dir.write_tag(Tag::Unknown(tags::BLACK_LEVEL_REPEAT_DIM), [2u16, 2])?;
    dir.write_tag(Tag::Unknown(tags::BLACK_LEVEL), &meta.black[..])?;
    dir.write_tag(Tag::Unknown(tags::WHITE_LEVEL), meta.white)?;
    if let Some(m) = &meta.matrix {
        dir.write_tag(Tag::Unknown(tags::COLOR_MATRIX_1), &m[..])?;
        dir.write_tag(Tag::Unknown(tags::CALIBRATION_ILLUMINANT_1), tags::D65)?;
    }
    if let Some(n) = &meta.neutral {
        dir.write_tag(Tag::Unknown(tags::AS_SHOT_NEUTRAL), &n[..])?;
    }
    image.write_data(data)
}

/// `s` with every character outside printable ASCII replaced by `?` (TIFF ASCII fields).
fn ascii(s: &str) -> String {
    s.trim()
        .chars()
        .map(|c| {
            if c.is_ascii() && !c.is_ascii_control() {
                c
            } else {
                '?'
            }
        })
        .collect()
}

/// The continued-fraction convergent of `x ≥ 0` closest to it with numerator and denominator
/// in `u32`, stopping once within `rel · x` (exact fractions such as 1/250 come out exact).
fn rational(x: f64, rel: f64) -> Option<Rational> {
    if !(x.is_finite() && x >= 0.0) {
        return None;
    }
    let max = f64::from(u32::MAX);
    let (mut h1, mut h2, mut k1, mut k2) = (1.0f64, 0.0f64, 0.0f64, 1.0f64);
    let mut best = None;
    let mut r = x;
    for _ in 0..64 {
        let a = r.floor();
        let (h, k) = (a * h1 + h2, a * k1 + k2);
        if h > max || k > max {
            break;
        }
        best = Some(Rational {
            n: h as u32,
            d: k as u32,
        });
        if (x - h / k).abs() <= rel * x || r == a {
            break;
        }
        (h2, h1, k2, k1) = (h1, h, k1, k);
        r = 1.0 / (r - a);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CfaColour;
    use tiff::decoder::{ifd::Value, Decoder, DecodingResult};

    fn info() -> RawInfo {
        RawInfo {
            make: "hdrkit".into(),
            model: "virtual camera".into(),
            exposure_time_s: Some(1.0 / 250.0),
            f_number: Some(2.8),
            iso: Some(400.0),
            capture_time_s: None,
            xyz_to_camera: Some([
                [0.6722, -0.0635, -0.0963],
                [-0.4287, 1.2460, 0.2028],
                [-0.0908, 0.2162, 0.5668],
            ]),
            as_shot_neutral: Some([0.5, 1.0, 0.625]),
        }
    }

    /// The value field of IFD 0's entry for `tag` (offset of the 4 bytes), little endian.
    fn entry_value_offset(bytes: &[u8], tag: u16) -> Option<usize> {
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let ifd = u32::from_le_bytes(bytes[4..8].try_into().unwrap()) as usize;
        (0..usize::from(u16_at(ifd)))
            .map(|i| ifd + 2 + 12 * i)
            .find(|&e| u16_at(e) == tag)
            .map(|e| e + 8)
    }

    /// The TIFF field type of IFD 0's entry for `tag`.
    fn field_type(bytes: &[u8], tag: u16) -> u16 {
        let at = entry_value_offset(bytes, tag).unwrap_or_else(|| panic!("no tag {tag}"));
        u16::from_le_bytes([bytes[at - 6], bytes[at - 5]])
    }

    /// A decoder of `bytes`: the `tiff` crate refuses CFA data, so the interpretation (checked
    /// here) is patched to BlackIsZero in a copy first.
    fn decoder(bytes: &[u8]) -> Decoder<Cursor<Vec<u8>>> {
        assert_eq!(&bytes[..4], b"II*\0");
        let mut copy = bytes.to_vec();
        let at = entry_value_offset(&copy, 262).expect("PhotometricInterpretation");
        assert_eq!(u16::from_le_bytes([copy[at], copy[at + 1]]), 32803);
        copy[at..at + 2].copy_from_slice(&1u16.to_le_bytes());
        Decoder::new(Cursor::new(copy)).unwrap()
    }

    /// The values of a RATIONAL tag.
    fn ratios(v: Value) -> Vec<f64> {
        let one = |v: Value| match v {
            Value::Rational(n, d) => f64::from(n) / f64::from(d),
            other => panic!("not RATIONAL: {other:?}"),
        };
        match v {
            Value::List(v) => v.into_iter().map(one).collect(),
            v => vec![one(v)],
        }
    }

    fn tag(d: &mut Decoder<Cursor<Vec<u8>>>, t: u16) -> Value {
        d.get_tag(Tag::Unknown(t))
            .unwrap_or_else(|e| panic!("tag {t}: {e}"))
    }

    fn image<'a>(data: DngData<'a>, info: &'a RawInfo) -> DngImage<'a> {
        DngImage {
            width: 6,
            height: 4,
            data,
            cfa: Bayer::GRBG,
            black: [512.0, 513.0, 514.5, 515.0],
            white: 16383.0,
            info,
        }
    }

    #[test]
    fn integer_dng_tags_and_data_read_back() {
        let info = info();
        let codes: Vec<u16> = (0..24).map(|i| 500 + 97 * i).collect();
        let bytes = encode_dng(&image(DngData::U16(&codes), &info)).unwrap();
        // BYTE 1, ASCII 2, SHORT 3, LONG 4, RATIONAL 5, SRATIONAL 10 (the DNG spec's types).
        let types = [
            (254, 4),
            (271, 2),
            (33421, 3),
            (33422, 1),
            (33434, 5),
            (33437, 5),
            (34855, 3),
            (50706, 1),
            (50707, 1),
            (50708, 2),
            (50710, 1),
            (50711, 3),
            (50713, 3),
            (50714, 5),
            (50717, 4),
            (50721, 10),
            (50728, 5),
            (50778, 3),
        ];
        for (t, ty) in types {
            assert_eq!(field_type(&bytes, t), ty, "type of tag {t}");
        }
        let mut d = decoder(&bytes);
        assert_eq!(d.dimensions().unwrap(), (6, 4));
        match d.read_image().unwrap() {
            DecodingResult::U16(v) => assert_eq!(v, codes),
            other => panic!("not u16: {other:?}"),
        }
        assert_eq!(d.get_tag_u32(Tag::NewSubfileType).unwrap(), 0);
        assert_eq!(d.get_tag_u32(Tag::SamplesPerPixel).unwrap(), 1);
        assert_eq!(d.get_tag_u16_vec(Tag::BitsPerSample).unwrap(), [16]);
        assert_eq!(d.get_tag_u32(Tag::Compression).unwrap(), 1);
        assert_eq!(d.get_tag_ascii_string(Tag::Make).unwrap(), "hdrkit");
        assert_eq!(
            d.get_tag_ascii_string(Tag::Model).unwrap(),
            "virtual camera"
        );
        assert_eq!(d.get_tag_ascii_string(Tag::Software).unwrap(), "hdrkit");
        assert_eq!(d.get_tag_u32(Tag::Orientation).unwrap(), 1);
        assert_eq!(
            tag(&mut d, 50708).into_string().unwrap(),
            "hdrkit virtual camera"
        );
        assert_eq!(tag(&mut d, 33421).into_u16_vec().unwrap(), [2, 2]);
        // G R / B G.
        assert_eq!(tag(&mut d, 33422).into_u32_vec().unwrap(), [1, 0, 2, 1]);
        assert_eq!(tag(&mut d, 50706).into_u32_vec().unwrap(), [1, 4, 0, 0]);
        assert_eq!(tag(&mut d, 50707).into_u32_vec().unwrap(), [1, 1, 0, 0]);
        assert_eq!(tag(&mut d, 50710).into_u32_vec().unwrap(), [0, 1, 2]);
        assert_eq!(tag(&mut d, 50711).into_u16().unwrap(), 1);
        assert_eq!(tag(&mut d, 50713).into_u16_vec().unwrap(), [2, 2]);
        assert_eq!(ratios(tag(&mut d, 50714)), [512.0, 513.0, 514.5, 515.0]);
        assert_eq!(tag(&mut d, 50717).into_u32().unwrap(), 16383);
        match tag(&mut d, 50721) {
            Value::List(v) => {
                let m = info.xyz_to_camera.unwrap();
                assert_eq!(v.len(), 9);
                for (x, want) in v.into_iter().zip(m.iter().flatten()) {
                    let Value::SRational(n, den) = x else {
                        panic!("ColorMatrix1 not SRATIONAL: {x:?}")
                    };
                    assert_eq!(den, 10_000);
                    assert_eq!(n, (want * 10_000.0).round() as i32);
                }
            }
            other => panic!("ColorMatrix1: {other:?}"),
        }
        assert_eq!(tag(&mut d, 50778).into_u16().unwrap(), 21);
        assert_eq!(ratios(tag(&mut d, 50728)), [0.5, 1.0, 0.625]);
        let exif = [
            (33434, Value::Rational(1, 250)),
            (33437, Value::Rational(14, 5)),
            (34855, Value::Short(400)),
        ];
        for (t, want) in &exif {
            assert_eq!(&tag(&mut d, *t), want, "IFD 0 tag {t}");
        }
        let ptr = tag(&mut d, 34665).into_ifd_pointer().unwrap();
        let dir = d.read_directory(ptr).unwrap();
        let mut sub = d.read_directory_tags(&dir);
        for (t, want) in &exif {
            assert_eq!(
                &sub.get_tag(Tag::Unknown(*t)).unwrap(),
                want,
                "EXIF tag {t}"
            );
        }
    }

    #[test]
    fn float_dng_reads_back_with_dng_1_4() {
        let info = RawInfo::default();
        let v: Vec<f32> = (0..24).map(|i| i as f32 * 0.173 - 0.5).collect();
        let mut img = image(DngData::F32(&v), &info);
        img.black = [0.0; 4];
        img.white = 1.0;
        img.cfa = Bayer::BGGR;
        let bytes = encode_dng(&img).unwrap();
        let mut d = decoder(&bytes);
        match d.read_image().unwrap() {
            DecodingResult::F32(out) => assert_eq!(out, v),
            other => panic!("not f32: {other:?}"),
        }
        assert_eq!(d.get_tag_u16_vec(Tag::BitsPerSample).unwrap(), [32]);
        assert_eq!(d.get_tag_u16_vec(Tag::SampleFormat).unwrap(), [3]);
        assert_eq!(tag(&mut d, 50707).into_u32_vec().unwrap(), [1, 4, 0, 0]);
        assert_eq!(tag(&mut d, 33422).into_u32_vec().unwrap(), [2, 1, 1, 0]);
        assert_eq!(tag(&mut d, 50717).into_u32().unwrap(), 1);
        assert_eq!(ratios(tag(&mut d, 50714)), [0.0; 4]);
        assert_eq!(tag(&mut d, 50708).into_string().unwrap(), "unknown camera");
        // Nothing known, nothing written.
        for t in [271, 272, 33434, 33437, 34855, 34665, 50721, 50778, 50728] {
            assert!(d.find_tag(Tag::Unknown(t)).unwrap().is_none(), "tag {t}");
        }
    }

    #[test]
    fn cfa_pattern_follows_the_sites() {
        let info = RawInfo::default();
        let codes = vec![0u16; 4];
        for b in [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG] {
            let mut img = image(DngData::U16(&codes), &info);
            (img.width, img.height, img.cfa, img.black) = (2, 2, b, [0.0; 4]);
            let mut d = decoder(&encode_dng(&img).unwrap());
            let got = tag(&mut d, 33422).into_u32_vec().unwrap();
            let sites: Vec<CfaColour> = got
                .iter()
                .map(|&i| CfaColour::from_index(i as usize).unwrap())
                .collect();
            assert_eq!(Bayer::new(sites.try_into().unwrap()).unwrap(), b);
        }
    }

    #[test]
    fn bad_images_are_refused_with_the_reason() {
        let info = info();
        let codes = vec![0u16; 24];
        let err = |img: DngImage<'_>| encode_dng(&img).unwrap_err().to_string();
        let mut img = image(DngData::U16(&codes), &info);
        img.width = 5;
        assert!(err(img).contains("even"));
        let img = image(DngData::U16(&codes[..20]), &info);
        assert!(err(img).contains("24 samples"));
        let mut img = image(DngData::U16(&codes), &info);
        img.white = 70000.0;
        assert!(err(img).contains("white level"));
        let mut img = image(DngData::U16(&codes), &info);
        img.black[3] = 20000.0;
        assert!(err(img).contains("black level"));
        let mut v = vec![0.5f32; 24];
        let mut img = image(DngData::F32(&v), &info);
        img.white = 1.5;
        assert!(err(img).contains("white level"));
        v[7] = f32::NAN;
        let mut img = image(DngData::F32(&v), &info);
        img.black = [0.0; 4];
        img.white = 1.0;
        assert!(err(img).contains("(1, 1)"));
        let mut bad = info.clone();
        bad.exposure_time_s = Some(-1.0);
        let img = image(DngData::U16(&codes), &bad);
        assert!(err(img).contains("exposure time"));
    }

    #[test]
    fn rationals_are_exact_where_they_can_be() {
        let r = |x: f64| {
            let q = rational(x, 1e-12).unwrap();
            (q.n, q.d)
        };
        assert_eq!(r(1.0 / 250.0), (1, 250));
        assert_eq!(r(2.8), (14, 5));
        assert_eq!(r(0.0), (0, 1));
        assert_eq!(r(30.0), (30, 1));
        let x = 0.012_345_678_9;
        let (n, d) = r(x);
        assert!((f64::from(n) / f64::from(d) - x).abs() < 1e-12 * x);
        assert!(rational(1e12, 1e-12).is_none());
    }

    #[test]
    fn write_dng_writes_the_encoded_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.dng");
        let info = info();
        let codes = vec![700u16; 24];
        let img = image(DngData::U16(&codes), &info);
        write_dng(&path, &img).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), encode_dng(&img).unwrap());
    }
}
