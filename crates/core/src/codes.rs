use crate::error::{CoreError, Result};

/// Integer code values as the camera stored them.
#[derive(Clone, Debug, PartialEq)]
pub enum CodeData {
    /// Up to 8 bits per value.
    U8(Vec<u8>),
    /// 9 to 16 bits per value (or 8-bit data widened on purpose).
    U16(Vec<u16>),
}

impl CodeData {
    /// The values, borrowed.
    #[inline]
    pub fn as_slice(&self) -> CodeSlice<'_> {
        match self {
            CodeData::U8(v) => CodeSlice::U8(v),
            CodeData::U16(v) => CodeSlice::U16(v),
        }
    }
    /// Number of values.
    pub fn len(&self) -> usize {
        self.as_slice().len()
    }
    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Value `i` widened to u16.
    #[inline]
    pub fn get(&self, i: usize) -> u16 {
        self.as_slice().get(i)
    }
    /// Largest value present (0 for empty data).
    pub fn max(&self) -> u16 {
        self.as_slice().max()
    }
}

/// Integer code values borrowed from elsewhere: a [`CodeImage`]'s, or a caller's buffer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CodeSlice<'a> {
    /// Up to 8 bits per value.
    U8(&'a [u8]),
    /// 9 to 16 bits per value (or 8-bit data widened on purpose).
    U16(&'a [u16]),
}

impl CodeSlice<'_> {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            CodeSlice::U8(v) => v.len(),
            CodeSlice::U16(v) => v.len(),
        }
    }
    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Value `i` widened to u16.
    #[inline]
    pub fn get(&self, i: usize) -> u16 {
        match self {
            CodeSlice::U8(v) => v[i] as u16,
            CodeSlice::U16(v) => v[i],
        }
    }
    /// Largest value present (0 for empty data).
    pub fn max(&self) -> u16 {
        match self {
            CodeSlice::U8(v) => v.iter().copied().max().unwrap_or(0) as u16,
            CodeSlice::U16(v) => v.iter().copied().max().unwrap_or(0),
        }
    }
}

/// A camera image whose codes are borrowed: what the merge reads, so that codes held elsewhere
/// (a numpy array, a frame grabber's buffer) merge without being copied. The same checks as
/// [`CodeImage::new`]; a [`CodeImage`] lends one with [`CodeImage::view`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CodeView<'a> {
    width: usize,
    height: usize,
    channels: usize,
    bits: u8,
    data: CodeSlice<'a>,
}

impl<'a> CodeView<'a> {
    /// Borrows code values; fails when sizes disagree, `bits` is outside 1..=16, or a code
    /// exceeds `2^bits − 1`.
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        bits: u8,
        data: CodeSlice<'a>,
    ) -> Result<Self> {
        let expected = width * height * channels;
        if data.len() != expected || channels == 0 {
            return Err(CoreError::BufferSize {
                width,
                height,
                channels,
                expected,
                got: data.len(),
            });
        }
        let storage_bits = match data {
            CodeSlice::U8(_) => 8,
            CodeSlice::U16(_) => 16,
        };
        if !(1..=storage_bits).contains(&bits) {
            return Err(CoreError::BitDepth(format!(
                "bit depth {bits} does not fit this code storage"
            )));
        }
        // Codes as wide as their storage cannot exceed it: only narrower depths need the scan.
        if bits < storage_bits {
            let max = data.max();
            if u32::from(max) >= 1u32 << bits {
                return Err(CoreError::BitDepth(format!(
                    "code {max} is above the declared {bits}-bit range (max {})",
                    (1u32 << bits) - 1
                )));
            }
        }
        Ok(CodeView {
            width,
            height,
            channels,
            bits,
            data,
        })
    }
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Channels per pixel.
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Declared bit depth of the codes.
    pub fn bits(&self) -> u8 {
        self.bits
    }
    /// Number of code levels, `2^bits`.
    pub fn levels(&self) -> usize {
        1usize << self.bits
    }
    /// The code values.
    #[inline]
    pub fn data(&self) -> CodeSlice<'a> {
        self.data
    }
    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }
    /// Code of channel `c` at pixel index `p` (row-major).
    #[inline]
    pub fn code(&self, p: usize, c: usize) -> u16 {
        self.data.get(p * self.channels + c)
    }
}

/// A camera image: integer codes `0..2^bits` per channel, interleaved H × W × C.
///
/// `bits` is the declared depth of the codes (8 for an 8-bit JPEG/PNG, 16 for a 16-bit PNG/TIFF,
/// 10/12/14 for raw sensor data stored in 16-bit containers). Calibration tables and weights are
/// laid out over `2^bits` levels.
#[derive(Clone, Debug, PartialEq)]
pub struct CodeImage {
    width: usize,
    height: usize,
    channels: usize,
    bits: u8,
    data: CodeData,
}

impl CodeImage {
    /// Wraps code values; fails when sizes disagree, `bits` is outside 1..=16, or a code exceeds `2^bits − 1`.
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        bits: u8,
        data: CodeData,
    ) -> Result<Self> {
        CodeView::new(width, height, channels, bits, data.as_slice())?;
        Ok(CodeImage {
            width,
            height,
            channels,
            bits,
            data,
        })
    }

    /// The image, borrowed (what the merge reads).
    #[inline]
    pub fn view(&self) -> CodeView<'_> {
        CodeView {
            width: self.width,
            height: self.height,
            channels: self.channels,
            bits: self.bits,
            data: self.data.as_slice(),
        }
    }

    /// Values rounded to the nearest `bits`-bit code and clamped to `0..=2^bits − 1` (e.g.
    /// interpolated code planes written back as an image); 8 bits or fewer are stored as bytes.
    pub fn quantize(img: &crate::Image<f32>, bits: u8) -> Result<Self> {
        if !(1..=16).contains(&bits) {
            return Err(CoreError::BitDepth(format!(
                "bit depth {bits} is outside 1..=16"
            )));
        }
        let top = ((1u32 << bits) - 1) as f32;
        let code = |x: f32| x.round().clamp(0.0, top);
        let data = if bits <= 8 {
            CodeData::U8(img.data().iter().map(|&x| code(x) as u8).collect())
        } else {
            CodeData::U16(img.data().iter().map(|&x| code(x) as u16).collect())
        };
        Self::new(img.width(), img.height(), img.channels(), bits, data)
    }

    /// The codes as `f32` values (code 17 is 17.0).
    pub fn values(&self) -> crate::Image<f32> {
        self.scaled(1.0)
    }

    /// The codes divided by the largest code of their depth, `2^bits − 1`: 0..=1.
    pub fn normalized(&self) -> crate::Image<f32> {
        self.scaled(1.0 / ((1u32 << self.bits) - 1) as f32)
    }

    fn scaled(&self, scale: f32) -> crate::Image<f32> {
        use rayon::prelude::*;
        let v = (0..self.data.len())
            .into_par_iter()
            .map(|i| self.data.get(i) as f32 * scale)
            .collect();
        crate::Image::from_vec(self.width, self.height, self.channels, v)
            .expect("the codes' own size")
    }

    /// An 8-bit image from interleaved bytes.
    pub fn from_u8(width: usize, height: usize, channels: usize, data: Vec<u8>) -> Result<Self> {
        Self::new(width, height, channels, 8, CodeData::U8(data))
    }

    /// The same codes declared at another bit depth, e.g. 12-bit raw codes stored in a 16-bit PNG.
    /// Fails when a code does not fit the new depth.
    pub fn with_bits(self, bits: u8) -> Result<Self> {
        CodeImage::new(self.width, self.height, self.channels, bits, self.data)
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Channels per pixel.
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Declared bit depth of the codes.
    pub fn bits(&self) -> u8 {
        self.bits
    }
    /// Number of code levels, `2^bits`.
    pub fn levels(&self) -> usize {
        1usize << self.bits
    }
    /// The code values.
    pub fn data(&self) -> &CodeData {
        &self.data
    }
    /// The code values, without a copy (e.g. to hand them to another array type).
    pub fn into_data(self) -> CodeData {
        self.data
    }
    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }
    /// Code of channel `c` at pixel index `p` (row-major).
    #[inline]
    pub fn code(&self, p: usize, c: usize) -> u16 {
        self.data.get(p * self.channels + c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Image;

    #[test]
    fn views_check_what_images_check() {
        let v = CodeView::new(2, 1, 1, 4, CodeSlice::U8(&[3, 15])).unwrap();
        assert_eq!((v.code(1, 0), v.levels(), v.pixel_count()), (15, 16, 2));
        let e = CodeView::new(2, 1, 1, 4, CodeSlice::U8(&[3, 16])).unwrap_err();
        assert!(
            e.to_string()
                .contains("code 16 is above the declared 4-bit"),
            "{e}"
        );
        assert!(CodeView::new(2, 1, 1, 9, CodeSlice::U8(&[3, 16])).is_err());
        assert!(CodeView::new(3, 1, 1, 8, CodeSlice::U8(&[3, 16])).is_err());
        assert!(CodeView::new(1, 1, 1, 16, CodeSlice::U16(&[65535])).is_ok());
        assert!(CodeImage::new(1, 1, 1, 12, CodeData::U16(vec![4096])).is_err());
        let img = CodeImage::new(2, 1, 1, 12, CodeData::U16(vec![1, 4095])).unwrap();
        assert_eq!(img.view().data(), CodeSlice::U16(&[1, 4095]));
    }

    #[test]
    fn quantize_rounds_and_clamps_to_the_depth() {
        let img = Image::from_vec(4, 1, 1, vec![-3.0f32, 1.49, 1.5, 300.0]).unwrap();
        let q8 = CodeImage::quantize(&img, 8).unwrap();
        assert_eq!(
            (0..4).map(|p| q8.code(p, 0)).collect::<Vec<_>>(),
            [0, 1, 2, 255]
        );
        assert!(matches!(q8.data(), CodeData::U8(_)));
        let q10 = CodeImage::quantize(&img, 10).unwrap();
        assert_eq!(q10.code(3, 0), 300);
        assert!(CodeImage::quantize(&img, 0).is_err());
        assert_eq!(q10.values().data(), &[0.0, 1.0, 2.0, 300.0]);
        assert_eq!(q8.normalized().data()[3], 1.0);
    }
}
