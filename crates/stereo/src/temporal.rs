//! The temporal stereoscopic HDR mode (seed 002 §2.1, §3.5): each camera cycles through N ≥ 2
//! exposure times, and every input frame f gives one HDR frame from itself and the N − 1 next
//! frames, so the frame rate is kept.
//!
//! For frame f the window is frames `start..start + N` with `start = min(f, len − N)`: near the
//! end, where fewer than N − 1 frames follow, the last N frames serve instead. The HDR frame is
//! registered to frame f: every other frame of the window is aligned to it by
//! [`crate::motion`], then the window is merged with the hat weight (§3.6, Eq. 3.8). N input
//! frames therefore give N HDR frames, in order.
//!
//! [`temporal_hdr`] processes a sequence in memory; [`TemporalStream`] takes frames one at a
//! time and keeps only the last N, so a long video never sits in memory. Both give the same
//! frames. The cameras of a stereo rig are processed independently, one stream each.

use crate::error::{Result, StereoError};
use crate::lut::CodeLut;
use crate::merge::HatMerge;
use crate::motion::{Aligned, Aligner, MotionParams, MotionReport, Views};
use crate::regions::Regions;
use hdrkit_core::{CodeImage, Image, Radiance, Response, Weight};
use std::collections::VecDeque;
use std::sync::{Arc, OnceLock};

/// Parameters of the temporal mode.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TemporalParams {
    /// Motion estimation between the frames of a window.
    pub motion: MotionParams,
    /// Merge weight; the seed's hat (Eq. 3.9) by default.
    pub weight: Weight,
}

/// What went into one HDR frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TemporalReport {
    /// First input frame of the window.
    pub window_start: usize,
    /// Frames in the window (the cycle length N).
    pub window_len: usize,
    /// One report per aligned frame of the window, in window order (the reference left out).
    pub motion: Vec<MotionReport>,
    /// Pixels in the moving mask.
    pub moving_pixels: usize,
}

/// One HDR frame of the temporal mode.
#[derive(Clone, Debug, PartialEq)]
pub struct TemporalFrame {
    /// The input frame it is registered to (the reference; HDR frames come in this order).
    pub index: usize,
    /// Merged radiance, aligned with the reference frame.
    pub radiance: Radiance,
    /// 1 where any frame of the window was fetched with nonzero motion, 0 elsewhere; row-major.
    pub moving: Vec<u8>,
    /// Window and region counts.
    pub report: TemporalReport,
}

/// HDR frames of a sequence of one camera: `frames[i]` was taken at `times[i]` seconds, and the
/// times repeat with a cycle of `cycle` exposures (frame i has the time of frame i mod cycle).
/// One HDR frame per input frame, in order.
pub fn temporal_hdr(
    frames: &[CodeImage],
    times: &[f64],
    cycle: usize,
    response: &Response,
    params: &TemporalParams,
) -> Result<Vec<TemporalFrame>> {
    if frames.len() != times.len() {
        return Err(StereoError::Mismatch(format!(
            "{} frames with {} exposure times",
            frames.len(),
            times.len()
        )));
    }
    check_cycle(times, cycle)?;
    check_count(frames.len(), cycle)?;
    for (i, t) in times.iter().enumerate().skip(cycle) {
        let expected = times[i % cycle];
        if !same_time(*t, expected) {
            return Err(StereoError::Mismatch(format!(
                "frame {i} has exposure time {t} s, but the cycle of {cycle} exposures gives it \
                 {expected} s (the time of frame {})",
                i % cycle
            )));
        }
    }
    let mut engine = Engine::new(&times[..cycle], response, params)?;
    engine.setup(&frames[0])?;
    for (i, f) in frames.iter().enumerate().skip(1) {
        engine.check(f, i)?;
    }
    let (len, n) = (frames.len(), cycle);
    let mut slots: Vec<Slot> = (0..len).map(|_| Slot::new(n)).collect();
    let mut out = Vec::with_capacity(len);
    for f in 0..len {
        let start = f.min(len - n);
        // The window moves by at most one frame: the views of the frame it left are not needed.
        if start > 0 {
            slots[start - 1].clear();
        }
        let window: Vec<(&CodeImage, &Slot)> = (start..start + n)
            .map(|k| (&frames[k], &slots[k]))
            .collect();
        out.push(engine.hdr(&window, start, f)?);
    }
    Ok(out)
}

/// The temporal mode on a stream: push the frames of one camera in capture order, pop HDR frames
/// as they are ready (frame f once frame f + N − 1 is in), and [`TemporalStream::finish`] for the
/// last N − 1. Only the last N frames (and their 8-bit matching images, computed once per frame)
/// are kept.
#[derive(Debug)]
pub struct TemporalStream {
    engine: Engine,
    buffer: VecDeque<(CodeImage, Slot)>,
    pushed: usize,
    ready: VecDeque<TemporalFrame>,
}

impl TemporalStream {
    /// A stream whose frames cycle through the exposure times `cycle` (seconds, at least two),
    /// starting with `cycle[0]`.
    pub fn new(cycle: &[f64], response: &Response, params: &TemporalParams) -> Result<Self> {
        check_cycle(cycle, cycle.len())?;
        Ok(TemporalStream {
            engine: Engine::new(cycle, response, params)?,
            buffer: VecDeque::with_capacity(cycle.len()),
            pushed: 0,
            ready: VecDeque::new(),
        })
    }

    /// The exposure cycle.
    pub fn cycle(&self) -> &[f64] {
        &self.engine.cycle
    }

    /// Frames accepted so far.
    pub fn pushed(&self) -> usize {
        self.pushed
    }

    /// Adds the next frame, taken at `time` seconds, and computes the HDR frame that it
    /// completes. A frame with the wrong time for its place in the cycle, or another size,
    /// depth or channel count than the first, is refused and the stream stays as it was.
    pub fn push(&mut self, frame: CodeImage, time: f64) -> Result<()> {
        let n = self.engine.cycle.len();
        let i = self.pushed;
        let expected = self.engine.cycle[i % n];
        if !(time.is_finite() && time > 0.0) {
            return Err(StereoError::Parameter(format!(
                "frame {i}: exposure time {time} s is not a positive finite number"
            )));
        }
        if !same_time(time, expected) {
            return Err(StereoError::Mismatch(format!(
                "frame {i} has exposure time {time} s, but the cycle gives it {expected} s \
                 (position {} of {n})",
                i % n
            )));
        }
        if i == 0 {
            self.engine.setup(&frame)?;
        } else {
            self.engine.check(&frame, i)?;
        }
        self.buffer.push_back((frame, Slot::new(n)));
        if self.buffer.len() >= n {
            let start = i + 1 - n;
            match self.hdr_from_buffer(start, start) {
                Ok(h) => self.ready.push_back(h),
                Err(e) => {
                    // Refused: the stream stays as it was, nothing dropped.
                    self.buffer.pop_back();
                    return Err(e);
                }
            }
        }
        if self.buffer.len() > n {
            self.buffer.pop_front();
        }
        self.pushed += 1;
        Ok(())
    }

    /// The next finished HDR frame, in input order.
    pub fn pop(&mut self) -> Option<TemporalFrame> {
        self.ready.pop_front()
    }

    /// Ends the stream: the HDR frames not popped yet, including the last N − 1 (whose windows
    /// are the last N frames). Fails when fewer than N frames were pushed.
    pub fn finish(mut self) -> Result<Vec<TemporalFrame>> {
        let n = self.engine.cycle.len();
        check_count(self.pushed, n)?;
        let start = self.pushed - n;
        for f in start + 1..self.pushed {
            let h = self.hdr_from_buffer(start, f)?;
            self.ready.push_back(h);
        }
        Ok(self.ready.into_iter().collect())
    }

    /// The HDR frame of `f` from the last N buffered frames (input frames `start..start + N`).
    fn hdr_from_buffer(&self, start: usize, f: usize) -> Result<TemporalFrame> {
        let n = self.engine.cycle.len();
        let skip = self.buffer.len().saturating_sub(n);
        let window: Vec<(&CodeImage, &Slot)> =
            self.buffer.iter().skip(skip).map(|(c, s)| (c, s)).collect();
        self.engine.hdr(&window, start, f)
    }
}

/// Relative tolerance on exposure times read back from text.
fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs())
}

fn check_cycle(times: &[f64], cycle: usize) -> Result<()> {
    if cycle < 2 {
        return Err(StereoError::Parameter(format!(
            "an exposure cycle needs at least 2 exposures, got {cycle}"
        )));
    }
    if let Some((i, t)) = times
        .iter()
        .enumerate()
        .find(|(_, t)| !(t.is_finite() && **t > 0.0))
    {
        return Err(StereoError::Parameter(format!(
            "frame {i}: exposure time {t} s is not a positive finite number"
        )));
    }
    Ok(())
}

fn check_count(frames: usize, cycle: usize) -> Result<()> {
    if frames < cycle {
        let plural = if frames == 1 { "" } else { "s" };
        return Err(StereoError::Parameter(format!(
            "{frames} frame{plural} for a cycle of {cycle} exposures: an HDR frame needs {cycle} \
             frames"
        )));
    }
    Ok(())
}

/// Per-frame cache: the frame's 8-bit matching images re-exposed to each time of the cycle,
/// computed when first needed.
#[derive(Debug)]
struct Slot {
    views: Vec<OnceLock<Image<u8>>>,
}

impl Slot {
    fn new(n: usize) -> Slot {
        Slot {
            views: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    fn clear(&mut self) {
        for v in &mut self.views {
            v.take();
        }
    }
}

/// Prepared tables for one frame size, depth and channel count.
#[derive(Debug)]
struct Setup {
    width: usize,
    height: usize,
    bits: u8,
    channels: usize,
    /// `[i * n + j]`: 8-bit matching table from cycle time i to cycle time j (identity on i = i).
    views: Vec<CodeLut>,
    /// `[i * n + j]`: aligns frames at time j to references at time i (`None` on i = j).
    aligners: Vec<Option<Aligner>>,
    /// `[p]`: the merge of a window starting at cycle position p (times in window order).
    merges: Vec<HatMerge>,
}

#[derive(Debug)]
struct Engine {
    cycle: Vec<f64>,
    response: Response,
    params: TemporalParams,
    setup: Option<Setup>,
}

impl Engine {
    fn new(cycle: &[f64], response: &Response, params: &TemporalParams) -> Result<Engine> {
        params.motion.validate()?;
        Ok(Engine {
            cycle: cycle.to_vec(),
            response: response.clone(),
            params: params.clone(),
            setup: None,
        })
    }

    /// Builds the tables for the first frame's format.
    fn setup(&mut self, first: &CodeImage) -> Result<()> {
        let (w, h, bits, ch) = (
            first.width(),
            first.height(),
            first.bits(),
            first.channels(),
        );
        let n = self.cycle.len();
        let regions = Arc::new(Regions::grid(w, h, self.params.motion.block)?);
        let mut views = Vec::with_capacity(n * n);
        let mut aligners = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let (ti, tj) = (self.cycle[i], self.cycle[j]);
                if i == j {
                    views.push(CodeLut::identity(bits, ch)?.to_u8());
                    aligners.push(None);
                } else {
                    views.push(CodeLut::reexpose(&self.response, bits, ch, ti, tj)?.to_u8());
                    aligners.push(Some(Aligner::with_regions(
                        regions.clone(),
                        &self.response,
                        bits,
                        ch,
                        ti,
                        tj,
                        &self.params.motion,
                    )?));
                }
            }
        }
        let merges = (0..n)
            .map(|p| {
                let times: Vec<f64> = (0..n).map(|j| self.cycle[(p + j) % n]).collect();
                HatMerge::new(&self.response, bits, ch, &times, self.params.weight)
            })
            .collect::<Result<Vec<_>>>()?;
        self.setup = Some(Setup {
            width: w,
            height: h,
            bits,
            channels: ch,
            views,
            aligners,
            merges,
        });
        Ok(())
    }

    fn prepared(&self) -> Result<&Setup> {
        self.setup
            .as_ref()
            .ok_or_else(|| StereoError::Parameter("no frame has been given yet".into()))
    }

    /// Checks that frame `i` has the first frame's format.
    fn check(&self, frame: &CodeImage, i: usize) -> Result<()> {
        let s = self.prepared()?;
        if frame.width() != s.width
            || frame.height() != s.height
            || frame.bits() != s.bits
            || frame.channels() != s.channels
        {
            return Err(StereoError::Mismatch(format!(
                "frame {i} is {}x{} with {}-bit codes and {} channels; frame 0 is {}x{} with \
                 {}-bit codes and {} channels",
                frame.width(),
                frame.height(),
                frame.bits(),
                frame.channels(),
                s.width,
                s.height,
                s.bits,
                s.channels
            )));
        }
        Ok(())
    }

    /// The 8-bit image of a frame at cycle position `from`, re-exposed to cycle time `to`.
    fn view<'a>(
        &self,
        s: &Setup,
        frame: &CodeImage,
        slot: &'a Slot,
        from: usize,
        to: usize,
    ) -> Result<&'a Image<u8>> {
        let cell = &slot.views[to];
        if cell.get().is_none() {
            let img = s.views[from * self.cycle.len() + to].apply_u8(frame)?;
            // Only this thread fills the cache; a value already there is the same image.
            let _ = cell.set(img);
        }
        cell.get()
            .ok_or_else(|| StereoError::Parameter("matching image cache is empty".into()))
    }

    /// The HDR frame registered to input frame `f`, from the window of N frames starting at
    /// input frame `start`.
    fn hdr(&self, window: &[(&CodeImage, &Slot)], start: usize, f: usize) -> Result<TemporalFrame> {
        let s = self.prepared()?;
        let n = self.cycle.len();
        if window.len() != n || f < start || f >= start + n {
            return Err(StereoError::Parameter(format!(
                "frame {f} is not in a window of {} frames starting at {start}",
                window.len()
            )));
        }
        let pos = f - start;
        let pf = f % n;
        let (fc, fs) = window[pos];
        let mut aligned: Vec<Option<Aligned>> = Vec::with_capacity(n);
        for (j, &(gc, gs)) in window.iter().enumerate() {
            if j == pos {
                aligned.push(None);
                continue;
            }
            let pg = (start + j) % n;
            let aligner = s.aligners[pf * n + pg].as_ref().ok_or_else(|| {
                StereoError::Parameter(format!("no aligner for cycle positions {pf}, {pg}"))
            })?;
            let (tf, tg) = (self.cycle[pf], self.cycle[pg]);
            let g_to = if tg < tf { pf } else { pg };
            let views = Views {
                f: fc,
                g: gc,
                f_cur: self.view(s, fc, fs, pf, pf)?,
                f_pred: self.view(s, fc, fs, pf, pg)?,
                g_match: self.view(s, gc, gs, pg, g_to)?,
            };
            aligned.push(Some(aligner.align_views(&views, false)?));
        }
        let frames: Vec<&CodeImage> = aligned
            .iter()
            .map(|a| a.as_ref().map_or(fc, |a| &a.frame))
            .collect();
        let radiance = s.merges[start % n].merge(&frames)?;
        // The moving mask: the first aligned frame's, or'ed with the others'.
        let mut moving: Vec<u8> = Vec::new();
        let mut motion = Vec::with_capacity(n - 1);
        for a in aligned.into_iter().flatten() {
            motion.push(a.report);
            if moving.is_empty() {
                moving = a.moving;
            } else {
                for (m, &a) in moving.iter_mut().zip(&a.moving) {
                    *m |= a;
                }
            }
        }
        moving.resize(s.width * s.height, 0);
        let moving_pixels = moving.iter().map(|&m| m as usize).sum();
        Ok(TemporalFrame {
            index: f,
            radiance,
            moving,
            report: TemporalReport {
                window_start: start,
                window_len: n,
                motion,
                moving_pixels,
            },
        })
    }
}
