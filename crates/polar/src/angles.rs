//! The four polarizer-angle planes of one shot.

use crate::error::{PolarError, Result};
use hdrkit_core::{CodeImage, Radiance};

/// Polarizer angles of the planes, in degrees, in plane order (the seed's L₁..L₄).
pub const ANGLES_DEG: [f64; 4] = [0.0, 45.0, 90.0, 135.0];

/// What one plane of [`AnglePlanes`] must tell about itself: the four planes of a shot agree on
/// it. Implemented for [`CodeImage`] (size, channels and bit depth) and [`Radiance`] (size and
/// channels).
pub trait AnglePlane {
    /// Width in pixels.
    fn width(&self) -> usize;
    /// Height in pixels.
    fn height(&self) -> usize;
    /// Channels per pixel.
    fn channels(&self) -> usize;
    /// Bit depth of the codes; `None` for linear values.
    fn bits(&self) -> Option<u8>;
}

impl AnglePlane for CodeImage {
    fn width(&self) -> usize {
        CodeImage::width(self)
    }
    fn height(&self) -> usize {
        CodeImage::height(self)
    }
    fn channels(&self) -> usize {
        CodeImage::channels(self)
    }
    fn bits(&self) -> Option<u8> {
        Some(CodeImage::bits(self))
    }
}

impl AnglePlane for Radiance {
    fn width(&self) -> usize {
        Radiance::width(self)
    }
    fn height(&self) -> usize {
        Radiance::height(self)
    }
    fn channels(&self) -> usize {
        Radiance::channels(self)
    }
    fn bits(&self) -> Option<u8> {
        None
    }
}

/// Four planes of one shot seen through the 0°, 45°, 90° and 135° polarizers, in that order,
/// that agree in size, channels and (codes) bit depth: [`AngleCodes`] or [`AngleRadiance`].
#[derive(Clone, Debug, PartialEq)]
pub struct AnglePlanes<P> {
    planes: [P; 4],
}

/// The camera codes seen through the 0°, 45°, 90° and 135° polarizers (same size, channels and
/// bit depth), e.g. one super-pixel sample per calculation unit, or demosaiced full-resolution
/// planes.
pub type AngleCodes = AnglePlanes<CodeImage>;

/// Linear values (irradiance, or codes through an inverse response) seen through the four
/// polarizers, in the order 0°, 45°, 90°, 135°.
pub type AngleRadiance = AnglePlanes<Radiance>;

/// `WxHxC`, and ` at B bits` for codes, as the mismatch message names a plane.
fn describe<P: AnglePlane>(p: &P) -> String {
    let size = format!("{}x{}x{}", p.width(), p.height(), p.channels());
    match p.bits() {
        Some(bits) => format!("{size} at {bits} bits"),
        None => size,
    }
}

impl<P: AnglePlane> AnglePlanes<P> {
    /// Wraps four planes in the order 0°, 45°, 90°, 135°; fails when they differ in size,
    /// channels or (codes) bit depth (the message names the first plane that differs).
    pub fn new(planes: [P; 4]) -> Result<Self> {
        let a = &planes[0];
        let shape = |p: &P| (p.width(), p.height(), p.channels(), p.bits());
        for (i, p) in planes.iter().enumerate().skip(1) {
            if shape(p) != shape(a) {
                return Err(PolarError::Mismatch(format!(
                    "the {}° plane is {}, the 0° plane {}",
                    ANGLES_DEG[i],
                    describe(p),
                    describe(a)
                )));
            }
        }
        Ok(AnglePlanes { planes })
    }
    /// Width of each plane.
    pub fn width(&self) -> usize {
        self.planes[0].width()
    }
    /// Height of each plane.
    pub fn height(&self) -> usize {
        self.planes[0].height()
    }
    /// Channels of each plane (1 mono, 3 colour).
    pub fn channels(&self) -> usize {
        self.planes[0].channels()
    }
}

impl<P> AnglePlanes<P> {
    /// The planes, 0°, 45°, 90°, 135°.
    pub fn planes(&self) -> &[P; 4] {
        &self.planes
    }
    /// Gives up the planes.
    pub fn into_planes(self) -> [P; 4] {
        self.planes
    }
}

impl AngleCodes {
    /// Bit depth of the codes.
    pub fn bits(&self) -> u8 {
        self.planes[0].bits()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrkit_core::CodeData;

    #[test]
    fn planes_must_agree() {
        let p = |w| CodeImage::from_u8(w, 2, 1, vec![0; w * 2]).unwrap();
        assert!(AngleCodes::new([p(3), p(3), p(3), p(3)]).is_ok());
        let e = AngleCodes::new([p(3), p(3), p(4), p(3)]).unwrap_err();
        assert!(e.to_string().contains("90°"), "{e}");
    }

    #[test]
    fn mismatch_messages_name_both_planes() {
        let c = |w, bits| CodeImage::new(w, 2, 1, bits, CodeData::U16(vec![0; w * 2])).unwrap();
        let e = AngleCodes::new([c(3, 12), c(3, 12), c(3, 12), c(3, 10)]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("the 135° plane is 3x2x1 at 10 bits, the 0° plane 3x2x1 at 12 bits"),
            "{e}"
        );
        let r = |h| Radiance::new(2, h, 1);
        let e = AngleRadiance::new([r(2), r(3), r(2), r(2)]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("the 45° plane is 2x3x1, the 0° plane 2x2x1"),
            "{e}"
        );
    }
}
