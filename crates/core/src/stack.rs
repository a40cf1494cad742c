use crate::codes::{CodeImage, CodeView};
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

impl Frame {
    /// The frame, borrowed.
    pub fn view(&self) -> FrameView<'_> {
        FrameView {
            image: self.image.view(),
            time: self.time,
            name: &self.name,
        }
    }
}

impl ExposureStack {
    /// Validates the frames; every error names the offending frame.
    pub fn new(frames: Vec<Frame>) -> Result<Self> {
        StackView::new(frames.iter().map(Frame::view).collect())?;
        Ok(ExposureStack { frames })
    }

    /// The stack, borrowed (what the merge reads).
    pub fn view(&self) -> StackView<'_> {
        StackView {
            frames: self.frames.iter().map(Frame::view).collect(),
        }
    }

    /// The frames in the order given.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// The stack without frame `k` (for leave-one-out evaluation); an error when fewer than two
    /// frames would remain or `k` is out of range.
    pub fn without(&self, k: usize) -> Result<ExposureStack> {
        if k >= self.frames.len() {
            return Err(CoreError::Stack(format!(
                "frame {k} is out of range for a stack of {}",
                self.frames.len()
            )));
        }
        let rest = self
            .frames
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, f)| f.clone())
            .collect();
        ExposureStack::new(rest)
    }
    /// The same frames with other exposure times (one per frame, in frame order), validated as
    /// [`ExposureStack::new`] does; the codes are moved, not copied.
    pub fn with_times(self, times: &[f64]) -> Result<ExposureStack> {
        if times.len() != self.frames.len() {
            return Err(CoreError::Stack(format!(
                "{} exposure times for a stack of {} frames",
                times.len(),
                self.frames.len()
            )));
        }
        let frames = self
            .frames
            .into_iter()
            .zip(times)
            .map(|(f, &time)| Frame { time, ..f })
            .collect();
        ExposureStack::new(frames)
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

    /// Checks that brightness grows with exposure time: with the frames sorted by time, the mean
    /// code of a longer exposure must not fall below that of a shorter one by more than 2 % of the
    /// code range (noise and clipping never do that; swapped or mislabelled times do).
    pub fn check_exposure_order(&self) -> Result<()> {
        let mean = |f: &Frame| {
            let d = f.image.data();
            let step = (d.len() / 100_000).max(1);
            let (s, n) = (0..d.len())
                .step_by(step)
                .fold((0.0, 0usize), |(s, n), i| (s + d.get(i) as f64, n + 1));
            s / n.max(1) as f64
        };
        let mut order: Vec<(f64, f64, &str)> = self
            .frames
            .iter()
            .map(|f| (f.time, mean(f), f.name.as_str()))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let tol = 0.02 * (self.levels() - 1) as f64;
        for p in order.windows(2) {
            if p[1].1 < p[0].1 - tol {
                return Err(CoreError::Stack(format!(
                    "{} ({} s) is darker than {} ({} s) on average (mean code {:.1} < {:.1}): the exposure \
                     times look swapped or wrong",
                    p[1].2, p[1].0, p[0].2, p[0].0, p[1].1, p[0].1
                )));
            }
        }
        Ok(())
    }
}

/// One exposure whose codes are borrowed (see [`CodeView`]).
#[derive(Clone, Copy, Debug)]
pub struct FrameView<'a> {
    /// Camera codes.
    pub image: CodeView<'a>,
    /// Exposure time in seconds (as [`Frame::time`]).
    pub time: f64,
    /// Where the frame came from, used in error messages.
    pub name: &'a str,
}

/// An exposure stack whose codes are borrowed: the same checks as [`ExposureStack::new`], so a
/// caller's buffers merge without a copy. An [`ExposureStack`] lends one with
/// [`ExposureStack::view`] (or `StackView::from(&stack)`).
#[derive(Clone, Debug)]
pub struct StackView<'a> {
    frames: Vec<FrameView<'a>>,
}

impl<'a> StackView<'a> {
    /// Validates the frames; every error names the offending frame.
    pub fn new(frames: Vec<FrameView<'a>>) -> Result<Self> {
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
        Ok(StackView { frames })
    }
    /// The frames in the order given.
    pub fn frames(&self) -> &[FrameView<'a>] {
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

impl<'a> From<&'a ExposureStack> for StackView<'a> {
    fn from(stack: &'a ExposureStack) -> Self {
        stack.view()
    }
}

impl<'a> From<&StackView<'a>> for StackView<'a> {
    fn from(stack: &StackView<'a>) -> Self {
        stack.clone()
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

    #[test]
    fn swapped_times_are_caught() {
        let img = |v: u8| CodeImage::from_u8(4, 4, 1, vec![v; 16]).unwrap();
        let f = |v, t, n: &str| Frame {
            image: img(v),
            time: t,
            name: n.into(),
        };
        let ok =
            ExposureStack::new(vec![f(40, 1.0, "a"), f(90, 2.0, "b"), f(255, 4.0, "c")]).unwrap();
        assert!(ok.check_exposure_order().is_ok());
        let bad = ExposureStack::new(vec![f(40, 2.0, "a"), f(90, 1.0, "b")]).unwrap();
        let e = bad.check_exposure_order().unwrap_err().to_string();
        assert!(e.contains("a (2 s) is darker than b (1 s)"), "{e}");
    }

    #[test]
    fn a_borrowed_stack_is_checked_as_an_owned_one() {
        fn view<'a>(data: &'a [u8], w: usize, t: f64, name: &'a str) -> FrameView<'a> {
            FrameView {
                image: CodeView::new(w, 2, 1, 8, crate::CodeSlice::U8(data)).unwrap(),
                time: t,
                name,
            }
        }
        let (a, b) = (&[7u8; 4][..], &[9u8; 6][..]);
        let e = StackView::new(vec![view(a, 2, 1.0, "a"), view(b, 3, 2.0, "b")]).unwrap_err();
        assert!(e.to_string().contains("b: image is 3x2"), "{e}");
        let e = StackView::new(vec![view(a, 2, 1.0, "a"), view(a, 2, 1.0, "c")]).unwrap_err();
        assert!(e.to_string().contains("same as that of a"), "{e}");
        let ok = StackView::new(vec![view(a, 2, 1.0, "a"), view(a, 2, 0.5, "c")]).unwrap();
        let owned = ExposureStack::new(vec![frame(2, 1.0, "a"), frame(2, 0.5, "c")]).unwrap();
        let lent = owned.view();
        assert_eq!(ok.times(), lent.times());
        assert_eq!(ok.frames()[1].image, lent.frames()[1].image);
        assert_eq!((lent.width(), lent.height(), lent.bits()), (2, 2, 8));
    }
}
