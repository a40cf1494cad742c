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
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            CodeData::U8(v) => v.len(),
            CodeData::U16(v) => v.len(),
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
            CodeData::U8(v) => v[i] as u16,
            CodeData::U16(v) => v[i],
        }
    }
    /// Largest value present (0 for empty data).
    pub fn max(&self) -> u16 {
        match self {
            CodeData::U8(v) => v.iter().copied().max().unwrap_or(0) as u16,
            CodeData::U16(v) => v.iter().copied().max().unwrap_or(0),
        }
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
        if !(1..=16).contains(&bits) || (matches!(data, CodeData::U8(_)) && bits > 8) {
            return Err(CoreError::BitDepth(format!(
                "bit depth {bits} does not fit this code storage"
            )));
        }
        let max = data.max();
        if u32::from(max) >= 1u32 << bits {
            return Err(CoreError::BitDepth(format!(
                "code {max} is above the declared {bits}-bit range (max {})",
                (1u32 << bits) - 1
            )));
        }
        Ok(CodeImage {
            width,
            height,
            channels,
            bits,
            data,
        })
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
