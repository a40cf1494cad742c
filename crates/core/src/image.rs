use crate::error::{CoreError, Result};

/// An interleaved H × W × C image (row-major, channels innermost, numpy's layout).
#[derive(Clone, Debug, PartialEq)]
pub struct Image<T> {
    width: usize,
    height: usize,
    channels: usize,
    data: Vec<T>,
}

/// Scene radiance (relative or absolute), f32 per channel, 1 or 3 channels.
pub type Radiance = Image<f32>;

impl<T: Copy + Default> Image<T> {
    /// A zero-filled (default-filled) image.
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        Image {
            width,
            height,
            channels,
            data: vec![T::default(); width * height * channels],
        }
    }
}

impl<T> Image<T> {
    /// Wraps an interleaved buffer; fails when its length is not `width * height * channels`.
    pub fn from_vec(width: usize, height: usize, channels: usize, data: Vec<T>) -> Result<Self> {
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
        Ok(Image {
            width,
            height,
            channels,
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
    /// Number of pixels (width × height).
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }
    /// The interleaved values.
    pub fn data(&self) -> &[T] {
        &self.data
    }
    /// The interleaved values, mutable.
    pub fn data_mut(&mut self) -> &mut [T] {
        &mut self.data
    }
    /// Gives up the buffer.
    pub fn into_vec(self) -> Vec<T> {
        self.data
    }
    /// One row of `width * channels` values.
    pub fn row(&self, y: usize) -> &[T] {
        let n = self.width * self.channels;
        &self.data[y * n..(y + 1) * n]
    }
    /// The values of pixel (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> &[T] {
        let i = (y * self.width + x) * self.channels;
        &self.data[i..i + self.channels]
    }
    /// Same width and height as `other`.
    pub fn same_size<U>(&self, other: &Image<U>) -> bool {
        self.width == other.width && self.height == other.height
    }
    /// A new image of the same size by applying `f` to every value.
    pub fn map<U>(&self, f: impl Fn(&T) -> U) -> Image<U> {
        Image {
            width: self.width,
            height: self.height,
            channels: self.channels,
            data: self.data.iter().map(f).collect(),
        }
    }
}

impl Radiance {
    /// Rec. 709 luminance (0.2126 R + 0.7152 G + 0.0722 B) per pixel; grey images are returned as is.
    pub fn luminance(&self) -> Vec<f32> {
        match self.channels {
            3 => self
                .data
                .chunks_exact(3)
                .map(|p| {
                    crate::REC709[0] * p[0] + crate::REC709[1] * p[1] + crate::REC709[2] * p[2]
                })
                .collect(),
            1 => self.data.clone(),
            c => self
                .data
                .chunks_exact(c)
                .map(|p| p.iter().sum::<f32>() / c as f32)
                .collect(),
        }
    }

    /// How many values are NaN or infinite.
    pub fn count_non_finite(&self) -> usize {
        self.data.iter().filter(|v| !v.is_finite()).count()
    }

    /// Sets every NaN or infinite value to 0 (for inputs whose producer marks holes that way).
    pub fn zero_non_finite(&mut self) {
        self.data
            .iter_mut()
            .filter(|v| !v.is_finite())
            .for_each(|v| *v = 0.0);
    }

    /// Position and value of the first NaN or infinite value, if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize, f32)> {
        let i = self.data.iter().position(|v| !v.is_finite())?;
        let p = i / self.channels;
        Some((p % self.width, p / self.width, self.data[i]))
    }
}
