//! Exposure-aware motion estimation and compensation for a fixed camera with moving objects
//! (seed 002 §3.5): one frame `g` (exposure `t_g`) of a camera is aligned to its reference frame
//! `f` (exposure `t_f`).
//!
//! The pipeline follows the spatial mode's blocks (§3.4.3) with the temporal treatment of each
//! class:
//! 1. Matching images in 8 bits ([`CodeLut::to_u8`]), the shorter exposure re-exposed to the
//!    longer time (§3.3), so both frames show the scene at the same brightness.
//! 2. [`classify`] of `f`'s regions, with `f` re-exposed to `t_g` as the prediction.
//! 3. R₃ ([`RegionClass::Matchable`]): a motion vector by [`match_regions`] (SAD) in a window
//!    of ±`search` pixels. Most of a fixed camera's view is static, so the zero vector is tested
//!    first and kept when its cost is within [`MotionParams::zero_threshold`]; only the other
//!    regions are searched, first in a near window ([`MotionParams::near`]) and in the full
//!    window where that gives no clear answer. A region whose best cost is still above
//!    [`MotionParams::reject_threshold`] (typically background that the moving object covers in
//!    `g`) has no counterpart and keeps its own data, as R₁. Within a matched region, a pixel
//!    whose fetched value disagrees with its own (the block straddles the object's edge) keeps
//!    its own data too ([`MotionParams::pixel_threshold`]).
//! 4. R₂ ([`RegionClass::ClippedHere`]): copied from `g` at zero motion, assuming the clipped
//!    part does not move.
//! 5. R₁ ([`RegionClass::ClippedThere`]): `f` re-exposed to `t_g`; its clipped codes get zero
//!    weight in the hat merge, so the HDR value comes from `f` alone.
//!
//! The aligned frame has `g`'s exposure time and `f`'s geometry, at full bit depth, ready for
//! [`crate::HatMerge`].

use crate::classify::{classify, ClipRule, Exposure, RegionClass};
use crate::error::{Result, StereoError};
use crate::lut::CodeLut;
use crate::matching::{match_regions, Cost, Match, Search};
use crate::regions::Regions;
use hdrkit_core::{CodeData, CodeImage, Image, Response};
use rayon::prelude::*;
use std::sync::Arc;

/// The largest search radius accepted, in pixels.
pub const MAX_SEARCH: u32 = 256;

/// Parameters of the motion estimation.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionParams {
    /// Side of the square blocks ([`Regions::grid`]), in pixels. Default 16.
    pub block: usize,
    /// Search radius: offsets −search..=search on both axes. Default 16.
    pub search: u32,
    /// Radius of the first, near search (at most `search`; equal turns it off). A region whose
    /// best offset there is a noise-level match, or a match below `reject_threshold` strictly
    /// inside the near window, is decided without the full window: slow objects, the common
    /// case, cost (2·near+1)² offsets instead of (2·search+1)². Default 6.
    pub near: u32,
    /// Motion compensation on (default). `false` is the "no motion compensation" baseline of the
    /// seed's Fig. 3.20(a): zero motion everywhere, the region classes still applied.
    pub compensate: bool,
    /// A matchable region keeps the zero vector without a search when its mean absolute
    /// difference (8-bit units, per value) at zero offset is at most this: sensor noise plus
    /// the re-exposure's quantisation. Default 4.
    pub zero_threshold: f32,
    /// A searched region whose best mean absolute difference is above this has no counterpart
    /// in the other frame (occluded, or the object changed) and keeps its own data. Default 20.
    pub reject_threshold: f32,
    /// Per-pixel check of a matched region (with compensation on): a pixel whose matching
    /// values differ from the fetched ones by more than this in any channel (8-bit units) keeps
    /// its own data. A block that straddles the moving object's edge thus takes the object from
    /// the other frame and keeps its own background. 255 turns the check off. Default 32.
    pub pixel_threshold: u8,
    /// Noise adaptation, with `noise` the median zero-motion cost of the matchable regions (the
    /// static background's, as long as less than half the view moves): the zero-motion
    /// threshold is raised to `noise_factor · noise` when that is larger, the rejection
    /// threshold by the same amount, and the pixel threshold to `3 · noise_factor · noise`.
    /// Sensor noise in the short exposure, amplified by the exposure ratio when it is
    /// re-exposed, then does not send the whole background to the search. 0 turns it off.
    /// Default 2.
    pub noise_factor: f32,
    /// When a matching value counts as clipped ([`classify`]).
    pub clip: ClipRule,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            block: 16,
            search: 16,
            near: 6,
            compensate: true,
            zero_threshold: 4.0,
            reject_threshold: 20.0,
            pixel_threshold: 32,
            noise_factor: 2.0,
            clip: ClipRule::default(),
        }
    }
}

impl MotionParams {
    /// Checks the ranges of every field.
    pub fn validate(&self) -> Result<()> {
        if self.block == 0 {
            return Err(StereoError::Parameter("block size 0".into()));
        }
        if self.search > MAX_SEARCH {
            return Err(StereoError::Parameter(format!(
                "search radius {} px is above {MAX_SEARCH}",
                self.search
            )));
        }
        for (name, v) in [
            ("zero-motion threshold", self.zero_threshold),
            ("rejection threshold", self.reject_threshold),
            ("noise factor", self.noise_factor),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StereoError::Parameter(format!(
                    "{name} {v} is not a finite non-negative number"
                )));
            }
        }
        if !(0.0..1.0).contains(&self.clip.fraction) {
            return Err(StereoError::Parameter(format!(
                "clipped fraction {} is outside [0, 1)",
                self.clip.fraction
            )));
        }
        Ok(())
    }
}

/// Per-pixel motion vectors: the aligned frame at (x, y) was read from the other frame at
/// (x + dx, y + dy).
#[derive(Clone, Debug, PartialEq)]
pub struct MotionField {
    width: usize,
    height: usize,
    vectors: Vec<[i16; 2]>,
}

impl MotionField {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The (dx, dy) of every pixel, row-major.
    pub fn vectors(&self) -> &[[i16; 2]] {
        &self.vectors
    }
    /// The (dx, dy) of pixel (x, y).
    pub fn at(&self, x: usize, y: usize) -> (i32, i32) {
        let [dx, dy] = self.vectors[y * self.width + x];
        (dx as i32, dy as i32)
    }
}

/// What happened to the regions of one alignment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionReport {
    /// Number of regions.
    pub regions: usize,
    /// R₁ regions (predicted clipped in the other frame): own data.
    pub clipped_there: usize,
    /// R₂ regions (clipped in the reference): copied at zero motion.
    pub clipped_here: usize,
    /// R₃ regions (matchable).
    pub matchable: usize,
    /// R₃ regions kept at zero motion by the zero-vector test, without a search.
    pub still: usize,
    /// R₃ regions searched.
    pub searched: usize,
    /// Searched regions decided in the near window, without the full search.
    pub near: usize,
    /// Searched regions with a nonzero vector (the moving mask).
    pub moved: usize,
    /// Searched regions without a match below the rejection threshold: own data.
    pub rejected: usize,
    /// Pixels in the moving mask.
    pub moving_pixels: usize,
    /// Median zero-motion cost of the matchable regions (8-bit units per value): the noise
    /// level. 0 without compensation.
    pub noise: f32,
    /// The zero-motion threshold used ([`MotionParams::noise_factor`]); the configured one when
    /// the noise is low.
    pub zero_threshold: f32,
}

/// One frame aligned to the reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Aligned {
    /// The other frame warped to the reference's geometry (its exposure time, full depth).
    pub frame: CodeImage,
    /// Per-pixel motion vectors (zero where the data is not fetched from a moved position).
    pub motion: MotionField,
    /// 1 for the pixels of regions with nonzero motion, 0 elsewhere, row-major.
    pub moving: Vec<u8>,
    /// Region counts.
    pub report: MotionReport,
}

/// Aligns `g` (taken at `t_g` seconds) to the reference `f` (taken at `t_f`), both codes of one
/// camera with the inverse `response`. For many frames of one size and pair of times, build an
/// [`Aligner`] once instead.
pub fn align(
    f: &CodeImage,
    t_f: f64,
    g: &CodeImage,
    t_g: f64,
    response: &Response,
    params: &MotionParams,
) -> Result<Aligned> {
    Aligner::new(
        response,
        f.width(),
        f.height(),
        f.bits(),
        f.channels(),
        t_f,
        t_g,
        params,
    )?
    .align(f, g)
}

/// Prepared alignment of frames taken at `t_g` to reference frames taken at `t_f`: the
/// re-exposure tables and the block grid, built once.
#[derive(Clone, Debug)]
pub struct Aligner {
    regions: Arc<Regions>,
    params: MotionParams,
    bits: u8,
    channels: usize,
    t_f: f64,
    t_g: f64,
    /// `f` to 8 bits at its own time (classification's current image).
    f_cur: CodeLut,
    /// `f` re-exposed to `t_g`, 8 bits (classification's prediction).
    f_pred: CodeLut,
    /// `g` as matched: re-exposed to `t_f` when it is the shorter one, else as it is; 8 bits.
    g_match: CodeLut,
    /// `f` re-exposed to `t_g` at full depth (own data).
    own: CodeLut,
}

impl Aligner {
    /// Tables for `width` × `height` frames of `bits`-bit codes with `channels` channels.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        response: &Response,
        width: usize,
        height: usize,
        bits: u8,
        channels: usize,
        t_f: f64,
        t_g: f64,
        params: &MotionParams,
    ) -> Result<Aligner> {
        params.validate()?;
        let regions = Arc::new(Regions::grid(width, height, params.block)?);
        Aligner::with_regions(regions, response, bits, channels, t_f, t_g, params)
    }

    pub(crate) fn with_regions(
        regions: Arc<Regions>,
        response: &Response,
        bits: u8,
        channels: usize,
        t_f: f64,
        t_g: f64,
        params: &MotionParams,
    ) -> Result<Aligner> {
        params.validate()?;
        let own = CodeLut::reexpose(response, bits, channels, t_f, t_g)?;
        let g_match = if t_g < t_f {
            CodeLut::reexpose(response, bits, channels, t_g, t_f)?
        } else {
            CodeLut::identity(bits, channels)?
        };
        Ok(Aligner {
            regions,
            params: params.clone(),
            bits,
            channels,
            t_f,
            t_g,
            f_cur: CodeLut::identity(bits, channels)?.to_u8(),
            f_pred: own.to_u8(),
            g_match: g_match.to_u8(),
            own,
        })
    }

    /// The block grid.
    pub fn regions(&self) -> &Regions {
        &self.regions
    }

    /// Aligns `g` to `f` (sizes, depth and channels as given to [`Aligner::new`]).
    pub fn align(&self, f: &CodeImage, g: &CodeImage) -> Result<Aligned> {
        self.check(f, "reference frame")?;
        self.check(g, "other frame")?;
        let f_cur = self.f_cur.apply_u8(f)?;
        let f_pred = self.f_pred.apply_u8(f)?;
        let g_match = self.g_match.apply_u8(g)?;
        self.align_views(
            &Views {
                f,
                g,
                f_cur: &f_cur,
                f_pred: &f_pred,
                g_match: &g_match,
            },
            true,
        )
    }

    fn check(&self, img: &CodeImage, name: &str) -> Result<()> {
        let (w, h) = (self.regions.width(), self.regions.height());
        if img.width() != w || img.height() != h {
            return Err(StereoError::Mismatch(format!(
                "{name} is {}x{}, the aligner was built for {w}x{h}",
                img.width(),
                img.height()
            )));
        }
        if img.bits() != self.bits || img.channels() != self.channels {
            return Err(StereoError::Mismatch(format!(
                "{name} has {}-bit codes with {} channels, the aligner was built for {}-bit codes with {}",
                img.bits(),
                img.channels(),
                self.bits,
                self.channels
            )));
        }
        Ok(())
    }

    /// The alignment from prepared 8-bit images (the temporal mode caches them per frame).
    /// Without `field` the motion field is left empty (the temporal mode does not return it).
    pub(crate) fn align_views(&self, v: &Views<'_>, field: bool) -> Result<Aligned> {
        let regions = &*self.regions;
        let exposure = if self.t_f > self.t_g {
            Exposure::Long
        } else {
            Exposure::Short
        };
        let classes = classify(regions, v.f_cur, v.f_pred, exposure, &self.params.clip)?;
        let mut report = MotionReport {
            regions: regions.count(),
            zero_threshold: self.params.zero_threshold,
            ..MotionReport::default()
        };
        let mut sources: Vec<Source> = classes
            .iter()
            .map(|c| match c {
                RegionClass::ClippedThere => {
                    report.clipped_there += 1;
                    Source::Own
                }
                RegionClass::ClippedHere => {
                    report.clipped_here += 1;
                    Source::Copy
                }
                RegionClass::Matchable => {
                    report.matchable += 1;
                    if self.params.compensate {
                        Source::Other { dx: 0, dy: 0 }
                    } else {
                        Source::Copy
                    }
                }
            })
            .collect();
        // The shorter exposure re-exposed to the longer time: f's prediction when f is the
        // shorter one, f as it is otherwise (g's table does the same on its side).
        let f_match = if self.t_f < self.t_g {
            v.f_pred
        } else {
            v.f_cur
        };
        let mut limits = Limits {
            zero: self.params.zero_threshold,
            reject: self.params.reject_threshold,
            pixel: self.params.pixel_threshold,
        };
        if self.params.compensate && report.matchable > 0 {
            let matchable: Vec<bool> = classes
                .iter()
                .map(|c| *c == RegionClass::Matchable)
                .collect();
            let zero = Search {
                dx: (0, 0),
                dy: (0, 0),
            };
            let at_zero = match_regions(
                regions,
                f_match,
                v.g_match,
                &zero,
                Cost::Sad,
                Some(&matchable),
            )?;
            // The static background's cost at zero motion is the noise level: the median over
            // the matchable regions (most of a fixed camera's view does not move).
            let mut costs: Vec<f32> = at_zero.iter().flatten().map(|m| m.cost).collect();
            if !costs.is_empty() {
                let mid = costs.len() / 2;
                costs.select_nth_unstable_by(mid, f32::total_cmp);
                report.noise = costs[mid];
            }
            let p = &self.params;
            let level = p.noise_factor * report.noise;
            let zero = p.zero_threshold.max(level);
            limits = Limits {
                zero,
                reject: p.reject_threshold + (zero - p.zero_threshold),
                pixel: (p.pixel_threshold as f32).max(3.0 * level).min(255.0) as u8,
            };
            report.zero_threshold = limits.zero;
            let moving: Vec<bool> = at_zero
                .iter()
                .map(|m| m.is_some_and(|m| m.cost > limits.zero))
                .collect();
            report.searched = moving.iter().filter(|&&m| m).count();
            report.still = report.matchable - report.searched;
            if report.searched > 0 {
                let found =
                    self.search(regions, f_match, v.g_match, moving, &limits, &mut report)?;
                for (s, m) in found.iter().enumerate() {
                    let Some(m) = m else { continue };
                    if m.cost > limits.reject {
                        report.rejected += 1;
                        sources[s] = Source::Own;
                    } else {
                        if m.dx != 0 || m.dy != 0 {
                            report.moved += 1;
                        }
                        sources[s] = Source::Other { dx: m.dx, dy: m.dy };
                    }
                }
            }
        } else {
            report.still = report.matchable;
        }
        let (frame, motion, moving) = self.assemble(v, f_match, &sources, limits.pixel, field)?;
        report.moving_pixels = moving.iter().map(|&m| m as usize).sum();
        Ok(Aligned {
            frame,
            motion,
            moving,
            report,
        })
    }

    /// The best offsets of the `selected` regions: first in the near window, then, for the
    /// regions it leaves undecided, in the full window.
    fn search(
        &self,
        regions: &Regions,
        f_match: &Image<u8>,
        g_match: &Image<u8>,
        mut selected: Vec<bool>,
        limits: &Limits,
        report: &mut MotionReport,
    ) -> Result<Vec<Option<Match>>> {
        let window = |r: i32| Search {
            dx: (-r, r),
            dy: (-r, r),
        };
        let (r, near) = (
            self.params.search as i32,
            self.params.near.min(self.params.search) as i32,
        );
        let mut found = vec![None; regions.count()];
        if near < r {
            let first = match_regions(
                regions,
                f_match,
                g_match,
                &window(near),
                Cost::Sad,
                Some(&selected),
            )?;
            for (s, m) in first.into_iter().enumerate() {
                let Some(m) = m else { continue };
                // A noise-level match, or a good one inside the window (a minimum on its border
                // may continue outside).
                let inside = m.dx.abs() < near && m.dy.abs() < near;
                if m.cost <= limits.zero || (inside && m.cost <= limits.reject) {
                    report.near += 1;
                    selected[s] = false;
                    found[s] = Some(m);
                }
            }
            if report.near == report.searched {
                return Ok(found);
            }
        }
        let rest = match_regions(
            regions,
            f_match,
            g_match,
            &window(r),
            Cost::Sad,
            Some(&selected),
        )?;
        for (s, m) in rest.into_iter().enumerate() {
            if m.is_some() {
                found[s] = m;
            }
        }
        Ok(found)
    }

    /// One fused pass over the rows: the aligned codes, the motion field and the moving mask.
    fn assemble(
        &self,
        v: &Views<'_>,
        f_match: &Image<u8>,
        sources: &[Source],
        pixel_threshold: u8,
        field: bool,
    ) -> Result<(CodeImage, MotionField, Vec<u8>)> {
        let (f, g) = (v.f, v.g);
        let regions = &*self.regions;
        let (w, h, ch) = (regions.width(), regions.height(), self.channels);
        let mut motion = if field {
            vec![[0i16; 2]; w * h]
        } else {
            Vec::new()
        };
        let mut moving = vec![0u8; w * h];
        let ctx = Assemble {
            labels: regions.labels(),
            sources,
            own: &self.own,
            f_match: f_match.data(),
            g_match: v.g_match.data(),
            pixel_threshold,
            w,
            h,
            ch,
        };
        let data = match (f.data(), g.data()) {
            (CodeData::U8(fd), CodeData::U8(gd)) => {
                let mut out = vec![0u8; fd.len()];
                ctx.run(fd, gd, &mut out, &mut motion, &mut moving, |z| z as u8);
                CodeData::U8(out)
            }
            (CodeData::U16(fd), CodeData::U16(gd)) => {
                let mut out = vec![0u16; fd.len()];
                ctx.run(fd, gd, &mut out, &mut motion, &mut moving, |z| z);
                CodeData::U16(out)
            }
            _ => {
                return Err(StereoError::Mismatch(
                    "the two frames store their codes in different widths".into(),
                ))
            }
        };
        let frame = CodeImage::new(w, h, ch, self.bits, data)?;
        Ok((
            frame,
            MotionField {
                width: w,
                height: h,
                vectors: motion,
            },
            moving,
        ))
    }

    /// Reference exposure time.
    pub fn t_f(&self) -> f64 {
        self.t_f
    }
    /// Exposure time of the frames aligned.
    pub fn t_g(&self) -> f64 {
        self.t_g
    }
}

/// The 8-bit images an alignment reads, with the frames they came from.
pub(crate) struct Views<'a> {
    pub f: &'a CodeImage,
    pub g: &'a CodeImage,
    /// `f` in 8 bits at its own time.
    pub f_cur: &'a Image<u8>,
    /// `f` re-exposed to `t_g`, 8 bits.
    pub f_pred: &'a Image<u8>,
    /// `g` re-exposed to `t_f` when shorter, as it is otherwise; 8 bits.
    pub g_match: &'a Image<u8>,
}

/// The thresholds of one alignment, scaled to the measured noise.
#[derive(Clone, Copy, Debug)]
struct Limits {
    zero: f32,
    reject: f32,
    pixel: u8,
}

/// Where a region's aligned data comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    /// The reference re-exposed to the other frame's time.
    Own,
    /// The other frame at the same position, unchecked (clipped in the reference, or no
    /// compensation).
    Copy,
    /// The other frame at (x + dx, y + dy), where its matching values agree with the
    /// reference's (own data elsewhere).
    Other { dx: i32, dy: i32 },
}

struct Assemble<'a> {
    labels: &'a [u32],
    sources: &'a [Source],
    own: &'a CodeLut,
    f_match: &'a [u8],
    g_match: &'a [u8],
    pixel_threshold: u8,
    w: usize,
    h: usize,
    ch: usize,
}

impl Assemble<'_> {
    fn run<T>(
        &self,
        f: &[T],
        g: &[T],
        out: &mut [T],
        motion: &mut [[i16; 2]],
        moving: &mut [u8],
        put: impl Fn(u16) -> T + Sync,
    ) where
        T: Copy + Into<u16> + Send + Sync,
    {
        // Constant channel counts let the per-pixel loops unroll.
        match self.ch {
            1 => self.rows::<T, 1>(f, g, out, motion, moving, &put),
            3 => self.rows::<T, 3>(f, g, out, motion, moving, &put),
            4 => self.rows::<T, 4>(f, g, out, motion, moving, &put),
            _ => self.rows::<T, 0>(f, g, out, motion, moving, &put),
        }
    }

    /// The rows in parallel, each as runs of one region; `C` is the channel count (0: any).
    fn rows<T, const C: usize>(
        &self,
        f: &[T],
        g: &[T],
        out: &mut [T],
        motion: &mut [[i16; 2]],
        moving: &mut [u8],
        put: &(impl Fn(u16) -> T + Sync),
    ) where
        T: Copy + Into<u16> + Send + Sync,
    {
        let (w, h) = (self.w, self.h);
        let ch = if C > 0 { C } else { self.ch };
        let row_len = w * ch;
        // Without a field (empty `motion`), one dummy entry per row stands in for it.
        let field = !motion.is_empty();
        let mut dummy = Vec::new();
        let (motion, motion_chunk) = if field {
            (motion, w)
        } else {
            dummy.resize(h, [0i16; 2]);
            (&mut dummy[..], 1)
        };
        out.par_chunks_mut(row_len)
            .zip(motion.par_chunks_mut(motion_chunk))
            .zip(moving.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((out_row, motion_row), moving_row))| {
                let labels = &self.labels[y * w..(y + 1) * w];
                let row = y * row_len..(y + 1) * row_len;
                let (f_row, g_row) = (&f[row.clone()], &g[row.clone()]);
                let fm_row = &self.f_match[row];
                let mut x0 = 0;
                while x0 < w {
                    let s = labels[x0];
                    let x1 = labels[x0..]
                        .iter()
                        .position(|&l| l != s)
                        .map_or(w, |n| x0 + n);
                    let run = x0 * ch..x1 * ch;
                    match self.sources[s as usize] {
                        Source::Own => {
                            self.own_run::<T, C>(&f_row[run.clone()], &mut out_row[run], put)
                        }
                        Source::Copy => out_row[run.clone()].copy_from_slice(&g_row[run]),
                        Source::Other { dx, dy } => {
                            let moved = dx != 0 || dy != 0;
                            if moved {
                                moving_row[x0..x1].fill(1);
                            }
                            // Columns whose source (x + dx, y + dy) is inside the other frame.
                            let ys = y as i64 + dy as i64;
                            let (xa, xb) = if (0..h as i64).contains(&ys) {
                                (
                                    (x0 as i64).max(-(dx as i64)).min(x1 as i64) as usize,
                                    (x1 as i64).min(w as i64 - dx as i64).max(x0 as i64) as usize,
                                )
                            } else {
                                (x1, x1)
                            };
                            let xb = xb.max(xa);
                            for (a, b) in [(x0, xa), (xb, x1)] {
                                if a < b {
                                    let part = a * ch..b * ch;
                                    self.own_run::<T, C>(
                                        &f_row[part.clone()],
                                        &mut out_row[part],
                                        put,
                                    );
                                }
                            }
                            if xa < xb {
                                let src_row = ys as usize * row_len;
                                let sa = src_row + (xa as i64 + dx as i64) as usize * ch;
                                let sb = sa + (xb - xa) * ch;
                                let motion = (field && moved)
                                    .then(|| (&mut motion_row[xa..xb], [dx as i16, dy as i16]));
                                self.fetch_run::<T, C>(
                                    &f_row[xa * ch..xb * ch],
                                    &fm_row[xa * ch..xb * ch],
                                    &g[sa..sb],
                                    &self.g_match[sa..sb],
                                    &mut out_row[xa * ch..xb * ch],
                                    motion,
                                    put,
                                );
                            }
                        }
                    }
                    x0 = x1;
                }
            });
    }

    /// The reference re-exposed to the other frame's time, over a run of whole pixels.
    #[inline]
    fn own_run<T, const C: usize>(&self, f: &[T], out: &mut [T], put: &impl Fn(u16) -> T)
    where
        T: Copy + Into<u16>,
    {
        let ch = if C > 0 { C } else { self.ch };
        for (o, z) in out.chunks_exact_mut(ch).zip(f.chunks_exact(ch)) {
            for c in 0..ch {
                o[c] = put(self.own.get(z[c].into(), c));
            }
        }
    }

    /// The other frame's pixels where their matching values agree with the reference's, own
    /// data elsewhere, over a run; `vector` goes to `motion` for the pixels fetched.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn fetch_run<T, const C: usize>(
        &self,
        f: &[T],
        f_match: &[u8],
        g: &[T],
        g_match: &[u8],
        out: &mut [T],
        mut motion: Option<(&mut [[i16; 2]], [i16; 2])>,
        put: &impl Fn(u16) -> T,
    ) where
        T: Copy + Into<u16>,
    {
        let ch = if C > 0 { C } else { self.ch };
        let t = self.pixel_threshold;
        let pixels = out
            .chunks_exact_mut(ch)
            .zip(f.chunks_exact(ch))
            .zip(g.chunks_exact(ch))
            .zip(f_match.chunks_exact(ch).zip(g_match.chunks_exact(ch)));
        for (x, (((o, z), q), (a, b))) in pixels.enumerate() {
            let mut ok = true;
            for c in 0..ch {
                ok &= a[c].abs_diff(b[c]) <= t;
            }
            if ok {
                o[..ch].copy_from_slice(&q[..ch]);
                if let Some((m, v)) = motion.as_mut() {
                    m[x] = *v;
                }
            } else {
                for c in 0..ch {
                    o[c] = put(self.own.get(z[c].into(), c));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Linear 8-bit codes of a radiance function at time `t`: z = round(E · t · 128).
    fn capture(w: usize, h: usize, t: f64, e: impl Fn(usize, usize) -> f64) -> CodeImage {
        let mut data = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                data.push((e(x, y) * t * 128.0).round().clamp(0.0, 255.0) as u8);
            }
        }
        CodeImage::from_u8(w, h, 1, data).unwrap()
    }

    fn texture(x: usize, y: usize) -> f64 {
        let v = ((x as u32).wrapping_mul(73856093) ^ (y as u32).wrapping_mul(19349663))
            .wrapping_mul(2654435761)
            >> 24;
        0.1 + 0.3 * v as f64 / 255.0
    }

    #[test]
    fn a_moved_block_is_found_and_the_static_rest_copied() {
        // A textured 16x16 object at block (1, 1) in f, moved by (+5, −3) in g.
        let (w, h) = (64, 48);
        let obj = |x: usize, y: usize, ox: usize, oy: usize| {
            (x >= ox && x < ox + 16 && y >= oy && y < oy + 16)
                .then(|| 0.5 * texture(x - ox + 7, y - oy + 3))
        };
        let scene = |ox, oy| move |x, y| obj(x, y, ox, oy).unwrap_or_else(|| texture(x, y));
        let (t_f, t_g) = (2.0, 1.0);
        let f = capture(w, h, t_f, scene(16, 16));
        let g = capture(w, h, t_g, scene(21, 13));
        let r = Response::linear(8, 1).unwrap();
        let a = align(&f, t_f, &g, t_g, &r, &MotionParams::default()).unwrap();
        assert_eq!(a.motion.at(20, 20), (5, -3));
        assert_eq!(a.moving[20 * w + 20], 1);
        assert_eq!(a.motion.at(50, 40), (0, 0));
        assert_eq!(a.report.moved, 1, "{:?}", a.report);
        // The object's block reads g's object; the untouched blocks are g itself.
        for (x, y) in [(16, 16), (31, 31), (40, 5), (63, 47)] {
            let (dx, dy) = a.motion.at(x, y);
            let (xs, ys) = ((x as i32 + dx) as usize, (y as i32 + dy) as usize);
            assert_eq!(
                a.frame.code(y * w + x, 0),
                g.code(ys * w + xs, 0),
                "pixel ({x}, {y})"
            );
        }
        let baseline = MotionParams {
            compensate: false,
            ..MotionParams::default()
        };
        let b = align(&f, t_f, &g, t_g, &r, &baseline).unwrap();
        assert_eq!(b.report.moving_pixels, 0);
        assert_eq!(b.frame, g, "no compensation: g as it is");
    }

    #[test]
    fn clipped_regions_follow_their_class() {
        // f is long: a white block (R2, from g at zero motion) and a dark block that re-exposes
        // to black in the short g (R1, f's own data re-exposed).
        let (w, h) = (32, 16);
        let e = |x: usize, _y: usize| if x < 16 { 1.0 } else { 0.004 };
        let (t_f, t_g) = (4.0, 1.0);
        let f = capture(w, h, t_f, e);
        let g = capture(w, h, t_g, e);
        let r = Response::linear(8, 1).unwrap();
        let a = align(&f, t_f, &g, t_g, &r, &MotionParams::default()).unwrap();
        assert_eq!((a.report.clipped_here, a.report.clipped_there), (1, 1));
        assert_eq!(a.frame.code(0, 0), g.code(0, 0));
        let own = CodeLut::reexpose(&r, 8, 1, t_f, t_g).unwrap();
        assert_eq!(a.frame.code(20, 0), own.get(f.code(20, 0), 0));
    }

    #[test]
    fn a_fast_object_is_found_by_the_full_window() {
        // A 16x16 block moved by (+11, +9): outside the near window, inside the full one.
        let (w, h) = (80, 64);
        let scene = |ox: usize, oy: usize| {
            move |x: usize, y: usize| {
                if (ox..ox + 16).contains(&x) && (oy..oy + 16).contains(&y) {
                    0.5 * texture(x - ox + 5, y - oy + 9)
                } else {
                    texture(x, y)
                }
            }
        };
        let f = capture(w, h, 1.0, scene(16, 16));
        let g = capture(w, h, 1.0, scene(27, 25));
        let r = Response::linear(8, 1).unwrap();
        for near in [2, 16] {
            let p = MotionParams {
                near,
                ..MotionParams::default()
            };
            let a = align(&f, 1.0, &g, 1.0, &r, &p).unwrap();
            assert_eq!(a.motion.at(20, 20), (11, 9), "near window {near}");
        }
    }

    #[test]
    fn sources_outside_the_other_frame_keep_the_reference() {
        // Two channels (the generic path); everything moves 6 px left, so the first 6 columns
        // of the reference have no source. Noise adaptation off: the whole view moves.
        let (w, h, ch) = (48, 16, 2);
        let code = |x: usize, y: usize, c: usize| (texture(x + 3 * c, y) * 400.0) as u8;
        let mk = |shift: usize| {
            let data = (0..w * h * ch)
                .map(|i| code((i / ch) % w + shift, i / ch / w, i % ch))
                .collect();
            CodeImage::from_u8(w, h, ch, data).unwrap()
        };
        let (f, g) = (mk(0), mk(6));
        let r = Response::linear(8, 1).unwrap();
        let p = MotionParams {
            noise_factor: 0.0,
            ..MotionParams::default()
        };
        let a = align(&f, 1.0, &g, 1.0, &r, &p).unwrap();
        let own = CodeLut::reexpose(&r, 8, ch, 1.0, 1.0).unwrap();
        for y in [0, 9, 15] {
            for x in [0, 5, 6, 20, 47] {
                let (dx, dy) = a.motion.at(x, y);
                for c in 0..ch {
                    let got = a.frame.code(y * w + x, c);
                    if x < 6 {
                        assert_eq!((dx, dy), (0, 0));
                        assert_eq!(got, own.get(f.code(y * w + x, c), c), "({x}, {y})");
                    } else if x < 32 {
                        assert_eq!((dx, dy), (-6, 0), "({x}, {y})");
                        assert_eq!(got, g.code(y * w + x - 6, c), "({x}, {y})");
                    }
                }
            }
        }
        assert_eq!(
            a.moving[0], 1,
            "the region moved, even where nothing was fetched"
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let r = Response::linear(8, 1).unwrap();
        let f = CodeImage::from_u8(8, 8, 1, vec![100; 64]).unwrap();
        let g = CodeImage::from_u8(8, 4, 1, vec![100; 32]).unwrap();
        let p = MotionParams::default();
        assert!(align(&f, 1.0, &g, 2.0, &r, &p).is_err(), "sizes differ");
        let rgb = CodeImage::from_u8(8, 8, 3, vec![100; 192]).unwrap();
        assert!(
            align(&f, 1.0, &rgb, 2.0, &r, &p).is_err(),
            "channels differ"
        );
        assert!(align(&f, 0.0, &f, 2.0, &r, &p).is_err(), "time 0");
        for bad in [
            MotionParams {
                block: 0,
                ..p.clone()
            },
            MotionParams {
                search: MAX_SEARCH + 1,
                ..p.clone()
            },
            MotionParams {
                zero_threshold: f32::NAN,
                ..p.clone()
            },
        ] {
            assert!(align(&f, 1.0, &f, 2.0, &r, &bad).is_err(), "{bad:?}");
        }
    }
}
