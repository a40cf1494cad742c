//! A camera RAW frame: the sensor's colour filter array (CFA) codes and what is needed to read
//! them as light — the Bayer pattern, black and white levels, the exposure and the colour
//! matrices.

use serde::Serialize;

use crate::error::{RawError, Result};

/// The colour of one CFA site.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CfaColour {
    /// Red filter.
    Red,
    /// Green filter.
    Green,
    /// Blue filter.
    Blue,
}

impl CfaColour {
    /// 0, 1, 2 for red, green, blue (the DNG `CFAPattern` codes).
    pub fn index(self) -> usize {
        match self {
            CfaColour::Red => 0,
            CfaColour::Green => 1,
            CfaColour::Blue => 2,
        }
    }

    /// The colour of DNG `CFAPattern` code 0, 1 or 2.
    pub fn from_index(i: usize) -> Option<CfaColour> {
        match i {
            0 => Some(CfaColour::Red),
            1 => Some(CfaColour::Green),
            2 => Some(CfaColour::Blue),
            _ => None,
        }
    }

    fn letter(self) -> char {
        match self {
            CfaColour::Red => 'R',
            CfaColour::Green => 'G',
            CfaColour::Blue => 'B',
        }
    }
}

/// A 2×2 Bayer pattern: the colours of the sites (0,0), (1,0), (0,1), (1,1) — `x` across, `y`
/// down; site index `2·(y mod 2) + (x mod 2)`. Exactly one red, two greens and one blue, the
/// greens on a diagonal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bayer([CfaColour; 4]);

impl Bayer {
    /// R G / G B.
    pub const RGGB: Bayer = Bayer([
        CfaColour::Red,
        CfaColour::Green,
        CfaColour::Green,
        CfaColour::Blue,
    ]);
    /// B G / G R.
    pub const BGGR: Bayer = Bayer([
        CfaColour::Blue,
        CfaColour::Green,
        CfaColour::Green,
        CfaColour::Red,
    ]);
    /// G R / B G.
    pub const GRBG: Bayer = Bayer([
        CfaColour::Green,
        CfaColour::Red,
        CfaColour::Blue,
        CfaColour::Green,
    ]);
    /// G B / R G.
    pub const GBRG: Bayer = Bayer([
        CfaColour::Green,
        CfaColour::Blue,
        CfaColour::Red,
        CfaColour::Green,
    ]);

    /// The pattern with these four site colours, if it is a Bayer pattern.
    pub fn new(sites: [CfaColour; 4]) -> Result<Bayer> {
        let b = Bayer(sites);
        if [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG].contains(&b) {
            Ok(b)
        } else {
            Err(RawError::Unsupported(format!(
                "the colour filter pattern {} is not a 2×2 Bayer pattern (one red, two greens on \
                 a diagonal, one blue); hdrkit reads Bayer sensors only",
                b.name()
            )))
        }
    }

    /// Parses "RGGB", "BGGR", "GRBG" or "GBRG" (any case).
    pub fn parse(s: &str) -> Result<Bayer> {
        let upper = s.to_ascii_uppercase();
        [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG]
            .into_iter()
            .find(|b| b.name() == upper)
            .ok_or_else(|| {
                RawError::Parameter(format!(
                    "unknown Bayer pattern {s:?} (expected RGGB, BGGR, GRBG or GBRG)"
                ))
            })
    }

    /// "RGGB" and so on: the sites in reading order.
    pub fn name(&self) -> String {
        self.0.iter().map(|c| c.letter()).collect()
    }

    /// The four site colours, in site order.
    pub fn sites(&self) -> [CfaColour; 4] {
        self.0
    }

    /// Site index (0..4) of pixel (x, y).
    #[inline]
    pub fn site(x: usize, y: usize) -> usize {
        ((y & 1) << 1) | (x & 1)
    }

    /// The colour at pixel (x, y).
    #[inline]
    pub fn colour(&self, x: usize, y: usize) -> CfaColour {
        self.0[Bayer::site(x, y)]
    }

    /// The pattern seen from a crop whose origin is pixel (dx, dy) of this one.
    pub fn shifted(&self, dx: usize, dy: usize) -> Bayer {
        let mut s = self.0;
        for (i, c) in s.iter_mut().enumerate() {
            *c = self.0[Bayer::site((i & 1) + dx, (i >> 1) + dy)];
        }
        Bayer(s)
    }
}

impl Serialize for Bayer {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

/// What the file says about the shot and the camera (each field absent when the file does not
/// say).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RawInfo {
    /// Camera maker, as written in the file.
    pub make: String,
    /// Camera model, as written in the file.
    pub model: String,
    /// Exposure time, seconds.
    pub exposure_time_s: Option<f64>,
    /// Aperture f-number.
    pub f_number: Option<f64>,
    /// ISO speed.
    pub iso: Option<f64>,
    /// When the shot was taken: seconds since 1970 of the camera's clock (EXIF
    /// `DateTimeOriginal` and `SubSecTimeOriginal`; no time zone).
    pub capture_time_s: Option<f64>,
    /// The DNG `ColorMatrix` for a D65 illuminant (or the only one given): XYZ to camera
    /// (reference camera space), rows red, green, blue.
    pub xyz_to_camera: Option<[[f64; 3]; 3]>,
    /// The camera's values of the scene's white (DNG `AsShotNeutral`): the white balance is
    /// their reciprocal.
    pub as_shot_neutral: Option<[f64; 3]>,
}

impl RawInfo {
    /// "Make Model", or "unknown camera".
    pub fn camera(&self) -> String {
        let name = format!("{} {}", self.make.trim(), self.model.trim());
        let name = name.trim();
        if name.is_empty() {
            "unknown camera".into()
        } else {
            name.to_string()
        }
    }
}

/// One decoded RAW frame: the visible CFA codes, one per pixel, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct RawFrame {
    /// Width of the visible area, pixels.
    pub width: usize,
    /// Height of the visible area, pixels.
    pub height: usize,
    /// The codes, `width × height`, row-major.
    pub data: Vec<u16>,
    /// The colour filter pattern, from the visible area's top-left pixel.
    pub cfa: Bayer,
    /// The black level (the code of no light) per site, in site order.
    pub black: [f32; 4],
    /// The white level: the largest code the sensor records (per the file).
    pub white: f32,
    /// Exposure, camera and colour metadata.
    pub info: RawInfo,
}

impl RawFrame {
    /// Checks the sizes and levels: `data` holds `width × height` codes (both even and at least
    /// 2), every black level is below the white level.
    pub fn validate(&self) -> Result<()> {
        if self.width < 2 || self.height < 2 || self.width % 2 != 0 || self.height % 2 != 0 {
            return Err(RawError::Parameter(format!(
                "a RAW frame of {}×{} pixels: width and height must be even and at least 2 (whole \
                 Bayer cells)",
                self.width, self.height
            )));
        }
        if self.data.len() != self.width * self.height {
            return Err(RawError::Parameter(format!(
                "a {}×{} RAW frame holds {} codes, not {}",
                self.width,
                self.height,
                self.data.len(),
                self.width * self.height
            )));
        }
        if !(self.white.is_finite() && self.white > 0.0) {
            return Err(RawError::Parameter(format!(
                "the white level {} is not a positive number",
                self.white
            )));
        }
        if let Some(b) = self
            .black
            .iter()
            .find(|&&b| !(b.is_finite() && b >= 0.0 && b < self.white))
        {
            return Err(RawError::Parameter(format!(
                "the black level {b} is not between 0 and the white level {}",
                self.white
            )));
        }
        Ok(())
    }

    /// The code at pixel (x, y).
    #[inline]
    pub fn code(&self, x: usize, y: usize) -> u16 {
        self.data[y * self.width + x]
    }

    /// The black level at pixel (x, y).
    #[inline]
    pub fn black_at(&self, x: usize, y: usize) -> f32 {
        self.black[Bayer::site(x, y)]
    }
}

/// Two 2×2 patterns of black levels agree when every site does.
pub(crate) fn same_levels(a: &[f32; 4], b: &[f32; 4]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_parse_name_and_shift() {
        for b in [Bayer::RGGB, Bayer::BGGR, Bayer::GRBG, Bayer::GBRG] {
            assert_eq!(Bayer::parse(&b.name().to_lowercase()).unwrap(), b);
            assert_eq!(Bayer::new(b.sites()).unwrap(), b);
            assert_eq!(b.shifted(2, 4), b);
        }
        assert_eq!(Bayer::RGGB.shifted(1, 0), Bayer::GRBG);
        assert_eq!(Bayer::RGGB.shifted(0, 1), Bayer::GBRG);
        assert_eq!(Bayer::RGGB.shifted(1, 1), Bayer::BGGR);
        assert_eq!(Bayer::RGGB.colour(1, 1), CfaColour::Blue);
        assert!(Bayer::new([CfaColour::Red; 4]).is_err());
        assert!(Bayer::parse("RGBG").is_err());
    }

    #[test]
    fn validation_names_the_problem() {
        let mut f = RawFrame {
            width: 4,
            height: 2,
            data: vec![0; 8],
            cfa: Bayer::RGGB,
            black: [64.0; 4],
            white: 1023.0,
            info: RawInfo::default(),
        };
        f.validate().unwrap();
        f.width = 3;
        assert!(f.validate().unwrap_err().to_string().contains("even"));
        f.width = 4;
        f.black[2] = 2000.0;
        assert!(f
            .validate()
            .unwrap_err()
            .to_string()
            .contains("black level"));
    }
}
