use crate::codes::CodeImage;
use crate::error::{CoreError, Result};

/// One exposure of a stack: the codes, the exposure time in seconds, and a name for messages
/// (normally the file path).
#[derive(Clone, Debug)]
pub struct Frame {
    /// Camera codes.
    pub image: CodeImage,
    /// Exposure time in seconds (or any relative exposure: time × gain / N², ND factor …).
    pub time: f64,
    /// Where the frame came from, used in error messages.
    pub name: String,
}

/// Exposures of one static scene: same size, channels and bit depth, distinct positive times.
#[derive(Clone, Debug)]
pub struct ExposureStack {
    frames: Vec<Frame>,
}

impl ExposureStack {
    /// Validates the frames; every error names the offending frame.
    pub fn new(frames: Vec<Frame>) -> Result<Self> {
        if frames.len() < 2 {
            let which = frames
                .first()
                .map(|f| format!(" ({})", f.name))
                .unwrap_or_default();
            return Err(CoreError::Stack(format!(
                "an exposure stack needs at least 2 images, got {}{which}",
                frames.len()
            )));
        }
        let first = &frames[0];
        for f in &frames {
            let (a, b) = (&first.image, &f.image);
            if (a.width(), a.height()) != (b.width(), b.height()) {
                return Err(CoreError::Stack(format!(
                    "{}: image is {}x{}, but {} is {}x{}",
                    f.name,
                    b.width(),
                    b.height(),
                    first.name,
                    a.width(),
                    a.height()
                )));
            }
            if a.channels() != b.channels() {
                return Err(CoreError::Stack(format!(
                    "{}: image has {} channels, but {} has {}",
                    f.name,
                    b.channels(),
                    first.name,
                    a.channels()
                )));
            }
            if a.bits() != b.bits() {
                return Err(CoreError::Stack(format!(
                    "{}: image is {}-bit, but {} is {}-bit",
                    f.name,
                    b.bits(),
                    first.name,
                    a.bits()
                )));
            }
            if !(f.time.is_finite() && f.time > 0.0) {
                return Err(CoreError::Stack(format!(
                    "{}: exposure time {} s is not a positive finite number",
                    f.name, f.time
                )));
            }
        }
        for (i, f) in frames.iter().enumerate() {
            if let Some(g) = frames[..i]
                .iter()
                .find(|g| (g.time - f.time).abs() <= 1e-9 * f.time)
            {
                return Err(CoreError::Stack(format!(
                    "{}: exposure time {} s is the same as that of {}; each image needs its own exposure",
                    f.name, f.time, g.name
                )));
            }
        }
        Ok(ExposureStack { frames })
    }

    /// The frames in the order given.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }
    /// Always false: a valid stack has at least two frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
    /// Width of every frame.
    pub fn width(&self) -> usize {
        self.frames[0].image.width()
    }
    /// Height of every frame.
    pub fn height(&self) -> usize {
        self.frames[0].image.height()
    }
    /// Channels of every frame.
    pub fn channels(&self) -> usize {
        self.frames[0].image.channels()
    }
    /// Bit depth of every frame.
    pub fn bits(&self) -> u8 {
        self.frames[0].image.bits()
    }
    /// Code levels, `2^bits`.
    pub fn levels(&self) -> usize {
        1usize << self.bits()
    }
    /// Exposure times in frame order.
    pub fn times(&self) -> Vec<f64> {
        self.frames.iter().map(|f| f.time).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: usize, t: f64, name: &str) -> Frame {
        Frame {
            image: CodeImage::from_u8(w, 2, 1, vec![7; w * 2]).unwrap(),
            time: t,
            name: name.into(),
        }
    }

    #[test]
    fn errors_name_the_frame() {
        let e =
            ExposureStack::new(vec![frame(2, 1.0, "a.png"), frame(3, 2.0, "b.png")]).unwrap_err();
        assert!(e.to_string().contains("b.png"), "{e}");
        let e =
            ExposureStack::new(vec![frame(2, 1.0, "a.png"), frame(2, 0.0, "b.png")]).unwrap_err();
        assert!(
            e.to_string().contains("b.png") && e.to_string().contains("positive"),
            "{e}"
        );
        let e =
            ExposureStack::new(vec![frame(2, 1.0, "a.png"), frame(2, 1.0, "b.png")]).unwrap_err();
        assert!(e.to_string().contains("same"), "{e}");
        let e = ExposureStack::new(vec![frame(2, 1.0, "a.png")]).unwrap_err();
        assert!(e.to_string().contains("a.png"), "{e}");
        assert!(ExposureStack::new(vec![frame(2, 1.0, "a"), frame(2, 0.5, "b")]).is_ok());
    }
}
