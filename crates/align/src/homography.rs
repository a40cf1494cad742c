//! Homography alignment of hand-held brackets: rotation, scale and perspective besides
//! translation, robust to the exposure differences of a bracket.
//!
//! **Method.** Intensity-based ECC (Evangelidis & Psarakis, "Parametric image alignment using
//! enhanced correlation coefficient maximization", PAMI 2008): the 8 parameters of the
//! homography that maximise the correlation coefficient between the reference and the warped
//! frame, by the paper's Gauss–Newton iterations in the forward-additive form OpenCV's
//! `findTransformECC` implements (with its λ, which absorbs a gain and an offset between the
//! images), each frame registered directly to the reference (no chain of sub-pixel links whose
//! errors would add up). Per frame:
//! 1. the start is Ward's MTB translation ([`crate::estimate_shifts`], chained through the
//!    exposures; shifts up to `2^max_bits − 1` px, 63 by default);
//! 2. at the coarsest level of a 5-tap Gaussian pyramid ([`HomographyParams::levels`]), every
//!    integer translation within ±8 of its pixels (±64 px at full resolution for a 320 × 240
//!    frame's 4 levels) is scored by the correlation and the best kept: on the virtual camera a
//!    rotated frame's MTB shift was up to 33 px off;
//! 3. ECC at the coarsest level on the translation, then the affine part, then the whole
//!    homography; at each finer level on the homography, down to the second finest;
//! 4. ECC at the full resolution, with the rank images counted afresh over the region the two
//!    frames share under the estimate (below).
//!
//! A level is done when an iteration moves no corner of the frame by more than
//! [`HomographyParams::epsilon`] pixels of that level; a step that lowers the correlation is
//! halved (ECC's steps can overshoot far from the optimum). The parameters are those of the
//! homography in coordinates centred on the frame and scaled by half its larger side, the same at
//! every level, so that the 8 × 8 normal equations (Cholesky, nalgebra) are well conditioned.
//! Each iteration is one pass over the reference's pixels, rows in parallel; the sums of a row
//! are factored (every Jacobian entry is one of 3 image terms times `x̂`, `ŷ` or 1, and `ŷ` is
//! constant along a row).
//!
//! **Representation: the rank image.** ECC is invariant to an affine change of brightness, but
//! the exposures of a bracket differ by a *non-linear* map: the camera's response, applied to
//! radiance scaled by each exposure time, then clipped at both ends. Each frame is therefore
//! compared through the normalised rank of its grey level: a pixel becomes the fraction of the
//! pixels darker than it plus half of those as bright (histogram equalisation with mid-ranks). A
//! monotone response preserves the order of radiances, so wherever two frames see the same scene
//! and neither clips, a pixel's rank is the same in both (the fraction of the scene that is
//! darker), whatever the response, exposure time, gain or bit depth, and it needs no
//! calibration, which comes after alignment. What would break the invariance is dealt with:
//! - **clipping**: a pixel with a channel within [`HomographyParams::clip_margin`] of black or
//!   of the top code takes the lowest or the highest rank, and both frames' rank images are
//!   clamped from below at the larger of the two frames' black fractions and from above at one
//!   minus the larger of their clipped fractions. A pixel black or clipped in either frame then
//!   has the same constant value in both, which carries no gradient: only the contour of the
//!   clipping, at the same radiance in both, is compared. (Masking such pixels out instead,
//!   with the blur's support around them, erased every edge against a black background: the
//!   chart scene's patches.)
//! - **content**: the ranks are counted over the region the two frames share (first under the
//!   MTB shift, then under the translation found, then under the homography), not over the
//!   whole frames, whose histograms differ by what each sees alone. Counted over whole frames
//!   they left a systematic error of 0.3–0.6 px at the corners of a 320 × 240 frame.
//! - **quantisation**: the grey level keeps Ward's weights `54 R + 183 G + 19 B` unrounded
//!   (MTB's grey divides by 256): three channels quantised separately resolve levels between
//!   their codes. With MTB's grey a dark frame's coarse codes left 1.5 px at the corners, 2 stops
//!   under the reference on a noiseless 8-bit camera; unrounded, 0.3.
//!
//! The alternatives were weaker: log-linearised values need the response; a median threshold
//! bitmap, even smoothed, keeps one bit per pixel, with gradients only on the contour of one
//! grey level. The rank image keeps every edge at every grey level.
//!
//! **Warping.** The codes themselves are resampled bilinearly into the reference frame's
//! geometry and rounded to the nearest code (bit depth kept). A sample whose bilinear taps
//! (those with a weight of at least 1/256) include the top code takes the top code, and
//! otherwise one that includes black (code 0) is black, so the merges, which never use either,
//! leave out what they would have left out; an interpolated value there would be neither
//! exposure's measurement. Whole-pixel shifts copy the codes. Pixels whose source falls outside
//! the frame are black too. [`HomographyParams::crop`] (the default, as MTB's
//! [`crate::MtbParams::crop`]) cuts every frame to the largest axis-aligned rectangle that every
//! warped frame covers, so no such pixel is left.
//!
//! **Measured** (the crate's tests, 320 × 240 frames of the virtual camera, noisy 8-bit sRGB,
//! rotations up to 3°, scales up to 3 %, perspective, shifts up to 60 px, 5 frames 1 stop apart
//! or 3 frames 2 stops apart): every homography within 0.4 px RMS of the truth over the common
//! area (0.15–0.25 px on the window scene, 0.2–0.4 px on the chart); the Debevec merge of the
//! aligned 5-frame bracket is within 0.5 stop of the merge of the frames warped by the true
//! homographies at the 99th percentile (4.0 stops with MTB's translations alone), 0.027 stop on
//! average (0.26). A frame is not converged when it cannot be registered: no contrast (a flat
//! frame), no grey level exposed in both frames, the correlation falling to zero or below
//! [`HomographyParams::min_correlation`] (frames of different scenes), a step that would fold
//! the frame, or no settling within [`HomographyParams::max_iterations`].

use crate::error::{AlignError, Result};
use crate::mtb::{estimate_shifts, mtb_reference, MtbParams};
use hdrkit_core::filter::{convolve_separable, pyr_down_into, Border, BINOMIAL5};
use hdrkit_core::{CodeData, CodeImage, ExposureStack, Frame};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// A plane projective transform in pixel coordinates (pixel centres at integers, `(0, 0)` the
/// centre of the top-left pixel): `(x, y) ↦ ((h00 x + h01 y + h02) / d, (h10 x + h11 y + h12) / d)`
/// with `d = h20 x + h21 y + h22`. Those of [`align_homography`] map the reference frame's pixels
/// to the frame's (`aligned(x, y) = frame(H(x, y))`) and have `h22 = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography(pub [[f64; 3]; 3]);

impl Homography {
    /// The identity.
    pub const IDENTITY: Homography =
        Homography([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// The translation `(x, y) ↦ (x + dx, y + dy)`.
    pub fn translation(dx: f64, dy: f64) -> Homography {
        Homography([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
    }

    /// The image of `(x, y)`, or `None` where the denominator is not positive (the point maps to
    /// or beyond the horizon) or the result is not finite.
    #[inline]
    pub fn map(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let h = &self.0;
        let d = h[2][0] * x + h[2][1] * y + h[2][2];
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let u = (h[0][0] * x + h[0][1] * y + h[0][2]) / d;
        let v = (h[1][0] * x + h[1][1] * y + h[1][2]) / d;
        (u.is_finite() && v.is_finite()).then_some((u, v))
    }

    /// `self ∘ other`: the map `x ↦ self(other(x))` (the matrix product `self · other`),
    /// scaled so that `h22 = 1` where it is not 0.
    pub fn compose(&self, other: &Homography) -> Homography {
        Homography::from_matrix(&(self.matrix() * other.matrix()))
    }

    /// The inverse map (scaled so that `h22 = 1` where it is not 0), or `None` when the matrix
    /// is singular.
    pub fn inverse(&self) -> Option<Homography> {
        self.matrix()
            .try_inverse()
            .map(|m| Homography::from_matrix(&m))
    }

    /// How the map moves the neighbourhood of `(x, y)`: the shift, rotation and scale of its
    /// first-order approximation there; `None` where [`Homography::map`] is.
    pub fn local_motion(&self, x: f64, y: f64) -> Option<LocalMotion> {
        let (u, v) = self.map(x, y)?;
        let h = &self.0;
        let d = h[2][0] * x + h[2][1] * y + h[2][2];
        let (ux, uy) = ((h[0][0] - u * h[2][0]) / d, (h[0][1] - u * h[2][1]) / d);
        let (vx, vy) = ((h[1][0] - v * h[2][0]) / d, (h[1][1] - v * h[2][1]) / d);
        Some(LocalMotion {
            shift: (x - u, y - v),
            degrees: (vx - uy).atan2(ux + vy).to_degrees(),
            scale: (ux * vy - uy * vx).abs().sqrt(),
        })
    }

    fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let h = &self.0;
        nalgebra::Matrix3::new(
            h[0][0], h[0][1], h[0][2], h[1][0], h[1][1], h[1][2], h[2][0], h[2][1], h[2][2],
        )
    }

    fn from_matrix(m: &nalgebra::Matrix3<f64>) -> Homography {
        let s = if m[(2, 2)] != 0.0 { m[(2, 2)] } else { 1.0 };
        Homography(std::array::from_fn(|r| {
            std::array::from_fn(|c| m[(r, c)] / s)
        }))
    }
}

/// The first-order motion of a [`Homography`] at a point ([`Homography::local_motion`]), for
/// messages: for the homographies of [`align_homography`] (reference → frame), at the frame's
/// centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalMotion {
    /// The point minus its image: the shift that brings the frame's content there back onto the
    /// reference, with MTB's sign (a frame whose content is the reference's moved by `(a, b)`
    /// gives `(−a, −b)`, as [`crate::estimate_shifts`]).
    pub shift: (f64, f64),
    /// The rotation of the map, degrees, from the x axis towards the y axis (clockwise on a
    /// screen, whose y axis points down).
    pub degrees: f64,
    /// The map's scale: the square root of its Jacobian's determinant.
    pub scale: f64,
}

/// Parameters of [`align_homography`] and [`estimate_homographies`].
#[derive(Clone, Debug, PartialEq)]
pub struct HomographyParams {
    /// The MTB translation that starts every frame's iterations, and the reference frame
    /// ([`MtbParams::reference`]: by default the middle exposure). Its `max_bits` sets the
    /// largest shift found (63 px by default; frames need `2^(max_bits+1)` px a side) and its
    /// `crop` is not used ([`HomographyParams::crop`] is). Default [`MtbParams::default`].
    pub mtb: MtbParams,
    /// Whether [`align_homography`] cuts every warped frame to the largest axis-aligned rectangle
    /// that all of them cover; otherwise the reference's size is kept and pixels from outside a
    /// frame are code 0 (black, which merging never uses). Default true.
    pub crop: bool,
    /// Pyramid levels, 1..=8, the finest the full resolution. Default 5. Levels whose shorter
    /// side would fall below 24 pixels are not used (a 320 × 240 frame gets 4, a 2000 × 1500
    /// frame 5).
    pub levels: usize,
    /// Most ECC iterations at each level and model, 1..=10 000. Default 50 (on the virtual
    /// camera 2–4 at the full resolution, 30 in all).
    pub max_iterations: usize,
    /// A level is done when an iteration moves no corner of the frame by more than this many
    /// pixels of that level (positive). Default 0.01.
    pub epsilon: f64,
    /// A pixel with a channel within this many 8-bit code units of black or of the top code is
    /// black or clipped: compared only through the contour of the region (see the module's
    /// documentation). Scaled by `2^(bits−8)` for other depths (16 codes at 10 bits). 0..=63.
    /// Default 4, the width of MTB's exclusion band ([`MtbParams::exclude_range`]); 1 and 4 gave
    /// the same accuracy to 0.02 px on the virtual camera.
    pub clip_margin: u32,
    /// A frame whose correlation with the reference at the full resolution, at the end, is below
    /// this did not converge. −1..=1. Default 0.7: the rank images of a bracket's well-aligned
    /// frames correlate at 0.987–0.998 on the virtual camera (noise and the dark frames' coarse
    /// codes are what is left), a frame of the chart against the window scene at 0.49.
    pub min_correlation: f64,
    /// Whether [`align_homography`] fails ([`AlignError::NotConverged`]) when a frame did not
    /// converge. Default true; when false the frame is warped by the last estimate and its
    /// report says why it did not converge.
    pub require_convergence: bool,
}

impl Default for HomographyParams {
    fn default() -> Self {
        HomographyParams {
            mtb: MtbParams::default(),
            crop: true,
            levels: 5,
            max_iterations: 50,
            epsilon: 0.01,
            clip_margin: 4,
            min_correlation: 0.7,
            require_convergence: true,
        }
    }
}

/// Largest [`HomographyParams::levels`].
const MAX_LEVELS: usize = 8;
/// Levels whose shorter side would be below this are not used.
const MIN_LEVEL_SIDE: usize = 24;
/// Pixels of a level this close to its edge are not compared: the blurs there mirror the frame's
/// own edge, which is somewhere else in the other frame.
const EDGE: usize = 3;
/// Fewest pixels compared at a level for an iteration to go ahead.
const MIN_PIXELS: usize = 200;
/// The denominator of the warp must stay above this at the frame's corners (normalised
/// coordinates): smaller would fold the frame towards the horizon.
const DEN_MIN: f64 = 0.2;

impl HomographyParams {
    /// Checks the ranges documented on each field (the MTB parameters are checked by
    /// [`crate::estimate_shifts`] against the frames).
    pub fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(AlignError::Parameter(what));
        if !(1..=MAX_LEVELS).contains(&self.levels) {
            return bad(format!(
                "homography levels {} is outside 1..={MAX_LEVELS}",
                self.levels
            ));
        }
        if !(1..=10_000).contains(&self.max_iterations) {
            return bad(format!(
                "homography max_iterations {} is outside 1..=10000",
                self.max_iterations
            ));
        }
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return bad(format!(
                "homography epsilon {} is not a positive number",
                self.epsilon
            ));
        }
        if self.clip_margin > 63 {
            return bad(format!(
                "homography clip_margin {} is outside 0..=63",
                self.clip_margin
            ));
        }
        if !(self.min_correlation.is_finite() && (-1.0..=1.0).contains(&self.min_correlation)) {
            return bad(format!(
                "homography min_correlation {} is outside -1..=1",
                self.min_correlation
            ));
        }
        Ok(())
    }

    /// The clipping margin in units of `bits`-bit codes.
    fn margin_at(&self, bits: u8) -> u32 {
        let scaled = f64::from(self.clip_margin) * (f64::from(bits) - 8.0).exp2();
        scaled.floor() as u32
    }
}

/// How one frame's registration went.
#[derive(Clone, Debug, PartialEq)]
pub struct HomographyReport {
    /// The MTB translation the iterations started from (the shift of [`crate::estimate_shifts`]:
    /// the start is the homography `(x, y) ↦ (x − dx, y − dy)`).
    pub initial_shift: (i32, i32),
    /// ECC iterations, summed over the levels (0 for the reference).
    pub iterations: usize,
    /// Iterations at the full resolution.
    pub final_iterations: usize,
    /// The correlation coefficient of the reference's and the warped frame's rank images over
    /// the pixels compared, at the full resolution, at the last iteration (1 for the reference,
    /// NaN when no iteration could be made).
    pub correlation: f64,
    /// Reference pixels compared at the full resolution (those that fall inside the frame, a
    /// few pixels from its edge); every pixel for the reference itself.
    pub pixels: usize,
    /// Whether the iterations settled at the full resolution with a correlation of at least
    /// [`HomographyParams::min_correlation`].
    pub converged: bool,
    /// Why not, when `converged` is false.
    pub failure: Option<String>,
}

/// A stack aligned by [`align_homography`].
#[derive(Clone, Debug)]
pub struct AlignedHomography {
    /// The frames resampled into the reference frame's geometry (cropped with
    /// [`HomographyParams::crop`]), same depth, times and names.
    pub stack: ExposureStack,
    /// Per frame (stack order), the homography from the reference frame's pixel coordinates to
    /// the frame's: `aligned(x, y) = frame(H(x + x0, y + y0))`, `(x0, y0)` the origin.
    pub homographies: Vec<Homography>,
    /// The reference frame (the middle exposure unless [`MtbParams::reference`] says otherwise).
    pub reference: usize,
    /// Top-left corner of the output in the reference frame's pixel coordinates ((0, 0) without
    /// cropping).
    pub origin: (usize, usize),
    /// Per frame, how the registration went.
    pub reports: Vec<HomographyReport>,
}

/// [`estimate_homographies`] then [`apply_homographies`] with `params.crop`. With
/// `params.require_convergence` (the default), a frame that did not converge is an
/// [`AlignError::NotConverged`] naming it and saying why.
pub fn align_homography(
    stack: &ExposureStack,
    params: &HomographyParams,
) -> Result<AlignedHomography> {
    let (homographies, reports) = estimate_homographies(stack, params)?;
    if params.require_convergence {
        if let Some((f, r)) = stack
            .frames()
            .iter()
            .zip(&reports)
            .find(|(_, r)| !r.converged)
        {
            return Err(AlignError::NotConverged {
                frame: f.name.clone(),
                reason: r.failure.clone().unwrap_or_default(),
            });
        }
    }
    let reference = mtb_reference(stack, &params.mtb)?;
    let (out, origin) = apply_homographies(stack, &homographies, params.crop)?;
    Ok(AlignedHomography {
        stack: out,
        homographies,
        reference,
        origin,
        reports,
    })
}

/// The homography of every frame (stack order) from the reference frame's pixel coordinates to
/// its own, with a report each (see the module's documentation for the method). Fails only for
/// parameters or frames the method cannot take (e.g. frames too small for the MTB search); a
/// frame that cannot be registered is reported as not converged, with the last estimate (the
/// MTB translation when the iterations failed from the start). Frames run in parallel.
pub fn estimate_homographies(
    stack: &ExposureStack,
    params: &HomographyParams,
) -> Result<(Vec<Homography>, Vec<HomographyReport>)> {
    params.validate()?;
    let shifts = estimate_shifts(stack, &params.mtb)?;
    let r = mtb_reference(stack, &params.mtb)?;
    let (w, h) = (stack.width(), stack.height());
    let levels = usable_levels(w, h, params.levels);
    let norm = Norm::new(w, h);
    let margin = params.margin_at(stack.bits());
    let greys: Vec<FineGrey> = stack
        .frames()
        .par_iter()
        .map(|f| fine_grey(&f.image, margin))
        .collect();
    let out: Vec<(Homography, HomographyReport)> = (0..stack.len())
        .into_par_iter()
        .map(|i| {
            if i == r {
                let report = HomographyReport {
                    initial_shift: shifts[i],
                    iterations: 0,
                    final_iterations: 0,
                    correlation: 1.0,
                    pixels: w * h,
                    converged: true,
                    failure: None,
                };
                return (Homography::IDENTITY, report);
            }
            register(&greys[r], &greys[i], &norm, levels, shifts[i], params)
        })
        .collect();
    Ok(out.into_iter().unzip())
}

/// Levels used for `w × h` frames: at most `wanted`, each at least [`MIN_LEVEL_SIDE`] a side.
fn usable_levels(w: usize, h: usize, wanted: usize) -> usize {
    let side = w.min(h);
    let mut n = 1;
    while n < wanted && side >> n >= MIN_LEVEL_SIDE {
        n += 1;
    }
    n
}

/// The normalised coordinates the parameters live in: `x̂ = (X − cx) / s` for full-resolution
/// pixel coordinates `X`, `s` half the larger side.
#[derive(Clone, Copy, Debug)]
struct Norm {
    cx: f64,
    cy: f64,
    s: f64,
}

impl Norm {
    fn new(w: usize, h: usize) -> Norm {
        Norm {
            cx: (w as f64 - 1.0) / 2.0,
            cy: (h as f64 - 1.0) / 2.0,
            s: (w.max(h) as f64 / 2.0).max(1.0),
        }
    }

    /// The parameters of the homography whose pixel form is `(x, y) ↦ (x + dx, y + dy)`.
    fn translation(&self, dx: f64, dy: f64) -> [f64; 8] {
        [1.0, 0.0, dx / self.s, 0.0, 1.0, dy / self.s, 0.0, 0.0]
    }

    /// The pixel-coordinate homography `N⁻¹ Ĥ N` of the parameters `p`.
    fn pixel_homography(&self, p: &[f64; 8]) -> Homography {
        let n = Homography([
            [1.0 / self.s, 0.0, -self.cx / self.s],
            [0.0, 1.0 / self.s, -self.cy / self.s],
            [0.0, 0.0, 1.0],
        ]);
        let ninv = Homography([
            [self.s, 0.0, self.cx],
            [0.0, self.s, self.cy],
            [0.0, 0.0, 1.0],
        ]);
        let hat = Homography([[p[0], p[1], p[2]], [p[3], p[4], p[5]], [p[6], p[7], 1.0]]);
        ninv.compose(&hat).compose(&n)
    }
}

/// One pyramid level of a frame's rank image.
struct Level {
    w: usize,
    h: usize,
    /// Full-resolution pixels per pixel of this level, `2^level`.
    k: f64,
    /// Per pixel: the rank value and its x and y derivatives (central differences, per pixel of
    /// this level).
    px: Vec<[f32; 3]>,
}

/// A frame's rank image at full resolution.
struct Ranks {
    w: usize,
    h: usize,
    /// Per pixel, the mid-rank of its grey level (0..1); pixels with a channel black or clipped
    /// take the rank of the lowest or the highest level.
    rank: Vec<f32>,
    /// Fraction of the pixels with a channel within the margin of black (and none clipped).
    black: f64,
    /// Fraction of the pixels with a channel within the margin of the top code.
    clipped: f64,
}

/// A frame's grey levels ([`fine_grey`]).
struct FineGrey {
    w: usize,
    h: usize,
    g: Vec<u32>,
    levels: usize,
}

/// The rank image of a frame (see the module's documentation) with the ranks counted over the
/// pixels that `to_other` maps inside the other frame (`w × h`), the region the two share at
/// the current estimate; over the whole frame when that is nearly empty.
fn ranks(grey: &FineGrey, to_other: &Homography, w: usize, h: usize) -> Ranks {
    let gw = grey.w.max(1);
    let inside: Vec<bool> = {
        let mut m = vec![false; grey.w * grey.h];
        m.par_chunks_mut(gw).enumerate().for_each(|(y, row)| {
            for (x, v) in row.iter_mut().enumerate() {
                *v = sample_at(to_other, x as f64, y as f64, w, h).is_some();
            }
        });
        m
    };
    let mut counts = vec![0u64; grey.levels];
    let shared = inside.iter().filter(|&&v| v).count();
    let all = shared < MIN_PIXELS;
    for (&v, &i) in grey.g.iter().zip(&inside) {
        if i || all {
            counts[v as usize] += 1;
        }
    }
    let total = (counts.iter().sum::<u64>()).max(1) as f64;
    let mut below = 0u64;
    let table: Vec<f32> = counts
        .iter()
        .map(|&c| {
            let r = (below as f64 + 0.5 * c as f64) / total;
            below += c;
            r as f32
        })
        .collect();
    let mut rank = vec![0f32; grey.w * grey.h];
    rank.par_chunks_mut(gw)
        .zip(grey.g.par_chunks(gw))
        .for_each(|(o, gr)| {
            for (r, &v) in o.iter_mut().zip(gr) {
                *r = table[v as usize];
            }
        });
    Ranks {
        w: grey.w,
        h: grey.h,
        rank,
        black: counts[0] as f64 / total,
        clipped: counts[grey.levels - 1] as f64 / total,
    }
}

/// The pyramid of a rank image clamped to `lo..=hi`, finest first: the binomial blur at full
/// resolution, then Burt–Adelson reductions.
fn pyramid(r: &Ranks, lo: f32, hi: f32, levels: usize) -> Vec<Level> {
    let (w, h) = (r.w, r.h);
    let clamped: Vec<f32> = r.rank.par_iter().map(|&v| v.clamp(lo, hi)).collect();
    let mut plane = convolve_separable(&clamped, w, h, &BINOMIAL5, &BINOMIAL5, Border::Reflect101);
    let mut out = Vec::with_capacity(levels);
    let (mut lw, mut lh) = (w, h);
    for l in 0..levels {
        if l > 0 {
            let (dw, dh) = (lw.div_ceil(2), lh.div_ceil(2));
            let mut next = vec![0f32; dw * dh];
            pyr_down_into(&plane, lw, lh, 1, &mut next);
            plane = next;
            (lw, lh) = (dw, dh);
        }
        out.push(level(&plane, lw, lh, (1u64 << l) as f64));
    }
    out
}

/// Most grey levels [`fine_grey`] keeps, `2^20`.
const GREY_BITS: u32 = 20;

/// The grey value of every pixel without the rounding of MTB's grey: Ward's weights
/// `54 R + 183 G + 19 B` (three channels), the code (one), the channel sum (others), shifted down
/// to at most [`GREY_BITS`] bits, with the levels 0 for a pixel with a channel at most `margin`
/// and the top level for one with a channel at least `top − margin`; and the number of levels.
/// Three channels quantised separately resolve grey levels between their codes, which the dark
/// frames of a bracket need.
fn fine_grey(img: &CodeImage, margin: u32) -> FineGrey {
    let ch = img.channels();
    let top = (img.levels() - 1) as u32;
    let max = match ch {
        3 => 256 * u64::from(top),
        _ => ch as u64 * u64::from(top),
    };
    let shift = (64 - max.leading_zeros()).saturating_sub(GREY_BITS);
    // Levels 1..=last−1 for the pixels in range.
    let last = (max >> shift) as u32 + 2;
    let (lo, hi) = (margin, top.saturating_sub(margin));
    fn each<T: Copy + Into<u32> + Sync>(
        v: &[T],
        ch: usize,
        (lo, hi, shift, last): (u32, u32, u32, u32),
    ) -> Vec<u32> {
        v.par_chunks(ch * 1024)
            .flat_map_iter(|block| {
                block.chunks_exact(ch).map(move |p| {
                    if p.iter().any(|&z| z.into() >= hi) {
                        return last;
                    }
                    if p.iter().any(|&z| z.into() <= lo) {
                        return 0;
                    }
                    let g = if ch == 3 {
                        54 * u64::from(p[0].into())
                            + 183 * u64::from(p[1].into())
                            + 19 * u64::from(p[2].into())
                    } else {
                        p.iter().map(|&z| u64::from(z.into())).sum()
                    };
                    (g >> shift) as u32 + 1
                })
            })
            .collect()
    }
    let g = match img.data() {
        CodeData::U8(v) => each(v, ch, (lo, hi, shift, last)),
        CodeData::U16(v) => each(v, ch, (lo, hi, shift, last)),
    };
    FineGrey {
        w: img.width(),
        h: img.height(),
        g,
        levels: last as usize + 1,
    }
}

/// A [`Level`] from its blurred rank plane: the values and their central differences
/// (one-sided at the borders).
fn level(plane: &[f32], w: usize, h: usize, k: f64) -> Level {
    let mut px = vec![[0f32; 3]; w * h];
    px.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (ya, yb) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let dy = (yb - ya).max(1) as f32;
        for (x, p) in row.iter_mut().enumerate() {
            let (xa, xb) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let dx = (xb - xa).max(1) as f32;
            p[0] = plane[y * w + x];
            p[1] = (plane[y * w + xb] - plane[y * w + xa]) / dx;
            p[2] = (plane[yb * w + x] - plane[ya * w + x]) / dy;
        }
    });
    Level { w, h, k, px }
}

/// The sums one ECC iteration needs, over the pixels compared: `j` the Jacobian row of the
/// warped frame's value, `r` the reference's value, `i` the warped frame's.
#[derive(Clone, Copy)]
struct Acc {
    n: u64,
    sr: f64,
    si: f64,
    srr: f64,
    sii: f64,
    sri: f64,
    /// Σ j, Σ j·r, Σ j·i.
    g1: [f64; 8],
    gr: [f64; 8],
    gi: [f64; 8],
    /// Σ j jᵀ.
    hh: [[f64; 8]; 8],
}

impl Default for Acc {
    fn default() -> Self {
        Acc {
            n: 0,
            sr: 0.0,
            si: 0.0,
            srr: 0.0,
            sii: 0.0,
            sri: 0.0,
            g1: [0.0; 8],
            gr: [0.0; 8],
            gi: [0.0; 8],
            hh: [[0.0; 8]; 8],
        }
    }
}

impl Acc {
    /// Adds one reference row's sums (normalised ordinate `yh`).
    fn add_row(&mut self, row: &RowAcc, yh: f64) {
        if row.n == 0 {
            return;
        }
        self.n += row.n;
        self.sr += row.sr;
        self.si += row.si;
        self.srr += row.srr;
        self.sii += row.sii;
        self.sri += row.sri;
        // Parameter k is the factor Q[k] ∈ {gu, gv, gd} times the monomial M[k] ∈ {x̂, ŷ, 1}.
        const Q: [usize; 8] = [0, 0, 0, 1, 1, 1, 2, 2];
        const M: [usize; 8] = [0, 1, 2, 0, 1, 2, 0, 1];
        const P: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];
        // Σ over the row of a product with `xd` factors x̂ (ŷ is the row's constant).
        let mono = |m: usize| (usize::from(m == 0), i32::from(m == 1));
        for a in 0..8 {
            let (xa, ya) = mono(M[a]);
            let t = &row.t[Q[a]];
            let yf = yh.powi(ya);
            self.g1[a] += t[xa][0] * yf;
            self.gr[a] += t[xa][1] * yf;
            self.gi[a] += t[xa][2] * yf;
            for b in 0..8 {
                let (xb, yb) = mono(M[b]);
                self.hh[a][b] += row.s[xa + xb][P[Q[a]][Q[b]]] * yh.powi(ya + yb);
            }
        }
    }

    fn merge(mut self, o: Acc) -> Acc {
        self.n += o.n;
        self.sr += o.sr;
        self.si += o.si;
        self.srr += o.srr;
        self.sii += o.sii;
        self.sri += o.sri;
        for a in 0..8 {
            self.g1[a] += o.g1[a];
            self.gr[a] += o.gr[a];
            self.gi[a] += o.gi[a];
        }
        for (ra, rb) in self.hh.iter_mut().zip(o.hh) {
            for (a, b) in ra.iter_mut().zip(rb) {
                *a += b;
            }
        }
        self
    }
}

/// One sample of the frame's level under the warp: the reference's value `r`, the normalised
/// reference abscissa `xh` (the ordinate is the row's), its image `(u, v)`, `1/d`, and the
/// frame's bilinear value `i` and derivatives `gu`, `gv` per normalised unit.
#[derive(Clone, Copy)]
struct Sample {
    r: f64,
    xh: f64,
    u: f64,
    v: f64,
    id: f64,
    i: f64,
    gu: f64,
    gv: f64,
}

/// Calls `f` with every sample of reference row `y` whose warped position falls inside the
/// frame's level (its bilinear taps at least [`EDGE`] from the edge). The warp's numerators and
/// denominator are linear along the row, so they are stepped, not recomputed.
#[inline(always)]
fn row_samples(
    reference: &Level,
    img: &Level,
    norm: &Norm,
    p: &[f64; 8],
    y: usize,
    mut f: impl FnMut(&Sample),
) {
    let (rw, k) = (reference.w, reference.k);
    let step = k / norm.s;
    let yh = (k * y as f64 - norm.cy) / norm.s;
    let x0 = EDGE.min(rw);
    let mut xh = (k * x0 as f64 - norm.cx) / norm.s;
    let mut nx = p[0] * xh + p[1] * yh + p[2];
    let mut ny = p[3] * xh + p[4] * yh + p[5];
    let mut dn = p[6] * xh + p[7] * yh + 1.0;
    let (sx, sy, sd) = (p[0] * step, p[3] * step, p[6] * step);
    // Frame-level pixel coordinates of normalised ones: X = a·u + b.
    let (a, bx, by) = (norm.s / img.k, norm.cx / img.k, norm.cy / img.k);
    let (iw, ih) = (img.w, img.h);
    let hi_x = iw.saturating_sub(EDGE + 1);
    let hi_y = ih.saturating_sub(EDGE + 1);
    let row = &reference.px[y * rw..(y + 1) * rw];
    for rp in &row[x0..rw.saturating_sub(EDGE).max(x0)] {
        if dn > 1e-6 {
            let id = 1.0 / dn;
            let (u, v) = (nx * id, ny * id);
            let (xi, yi) = (a * u + bx, a * v + by);
            if xi >= EDGE as f64 && yi >= EDGE as f64 {
                let (xf, yf) = (xi as usize, yi as usize);
                if xf < hi_x && yf < hi_y {
                    let i00 = yf * iw + xf;
                    let t = &img.px[i00..i00 + 2];
                    let b = &img.px[i00 + iw..i00 + iw + 2];
                    let (fx, fy) = ((xi - xf as f64) as f32, (yi - yf as f64) as f32);
                    let lerp = |q: usize| {
                        let top = t[0][q] + fx * (t[1][q] - t[0][q]);
                        let bot = b[0][q] + fx * (b[1][q] - b[0][q]);
                        f64::from(top + fy * (bot - top))
                    };
                    f(&Sample {
                        r: f64::from(rp[0]),
                        xh,
                        u,
                        v,
                        id,
                        i: lerp(0),
                        gu: lerp(1) * a,
                        gv: lerp(2) * a,
                    });
                }
            }
        }
        xh += step;
        nx += sx;
        ny += sy;
        dn += sd;
    }
}

/// The sums of [`Acc`] over one reference row, factored: every Jacobian entry is one of the
/// factors `gu/d`, `gv/d`, `gd/d` times one of `x̂`, `ŷ`, 1, and `ŷ` is constant along a row, so
/// the row needs only the sums of the factors' products times `1, x̂, x̂²` (42 sums per pixel
/// instead of 94).
#[derive(Default)]
struct RowAcc {
    n: u64,
    sr: f64,
    si: f64,
    srr: f64,
    sii: f64,
    sri: f64,
    /// `s[e][k]`: Σ x̂^e · (the k-th of gu², gu·gv, gu·gd, gv², gv·gd, gd²).
    s: [[f64; 6]; 3],
    /// `t[q][e][w]`: Σ x̂^e · factor q · (1, r, i)[w].
    t: [[[f64; 3]; 2]; 3],
}

impl RowAcc {
    #[inline(always)]
    fn add(&mut self, r: f64, i: f64, xh: f64, f: [f64; 3]) {
        self.n += 1;
        self.sr += r;
        self.si += i;
        self.srr += r * r;
        self.sii += i * i;
        self.sri += r * i;
        let pr = [
            f[0] * f[0],
            f[0] * f[1],
            f[0] * f[2],
            f[1] * f[1],
            f[1] * f[2],
            f[2] * f[2],
        ];
        let x2 = xh * xh;
        for (k, &q) in pr.iter().enumerate() {
            self.s[0][k] += q;
            self.s[1][k] += q * xh;
            self.s[2][k] += q * x2;
        }
        for (t, &fq) in self.t.iter_mut().zip(&f) {
            let w = [fq, fq * r, fq * i];
            for e in 0..3 {
                t[0][e] += w[e];
                t[1][e] += w[e] * xh;
            }
        }
    }
}

/// The sums of one iteration over every reference pixel whose warped position falls inside
/// the frame.
fn accumulate(reference: &Level, img: &Level, norm: &Norm, p: &[f64; 8]) -> Acc {
    (EDGE..reference.h.saturating_sub(EDGE))
        .into_par_iter()
        .fold(Acc::default, |mut acc, y| {
            let mut row = RowAcc::default();
            row_samples(reference, img, norm, p, y, |q| {
                let (gu, gv) = (q.gu * q.id, q.gv * q.id);
                let gd = -(gu * q.u + gv * q.v);
                row.add(q.r, q.i, q.xh, [gu, gv, gd]);
            });
            acc.add_row(&row, (reference.k * y as f64 - norm.cy) / norm.s);
            acc
        })
        .reduce(Acc::default, Acc::merge)
}

/// The correlation coefficient of the reference level and the frame's warped by `p` (the same
/// samples as [`accumulate`]), NaN when fewer than [`MIN_PIXELS`] or without contrast.
fn correlation(reference: &Level, img: &Level, norm: &Norm, p: &[f64; 8]) -> f64 {
    let sums = (EDGE..reference.h.saturating_sub(EDGE))
        .into_par_iter()
        .fold(
            || [0f64; 6],
            |mut acc, y| {
                row_samples(reference, img, norm, p, y, |q| {
                    acc[0] += 1.0;
                    acc[1] += q.r;
                    acc[2] += q.i;
                    acc[3] += q.r * q.r;
                    acc[4] += q.i * q.i;
                    acc[5] += q.r * q.i;
                });
                acc
            },
        )
        .reduce(
            || [0f64; 6],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                a
            },
        );
    let [n, sr, si, srr, sii, sri] = sums;
    if n < MIN_PIXELS as f64 {
        return f64::NAN;
    }
    let (mr, mi) = (sr / n, si / n);
    let (vr, vi) = (srr - n * mr * mr, sii - n * mi * mi);
    if !(vr > 1e-9 * n && vi > 1e-9 * n) {
        return f64::NAN;
    }
    (sri - n * mr * mi) / (vr * vi).sqrt()
}

/// Radius, in pixels of the coarsest level, of the translation search that starts it.
const SEARCH_RADIUS: i32 = 8;

/// The best correlation over the integer translations (pixels of the coarsest level) within
/// ±[`SEARCH_RADIUS`] of `p`: the coarse search that catches an MTB start which rotation or
/// scale led astray. Ties go to the candidate nearest the start.
fn search_translation(reference: &Level, img: &Level, norm: &Norm, p: &mut [f64; 8]) {
    let step = reference.k / norm.s;
    let r = SEARCH_RADIUS;
    let candidates: Vec<(i32, i32)> = (-r..=r)
        .flat_map(|j| (-r..=r).map(move |i| (i, j)))
        .collect();
    let scores: Vec<f64> = candidates
        .par_iter()
        .map(|&(i, j)| {
            let mut q = *p;
            q[2] += f64::from(i) * step;
            q[5] += f64::from(j) * step;
            correlation(reference, img, norm, &q)
        })
        .collect();
    let mut best: Option<(f64, i32, (i32, i32))> = None;
    for (&(i, j), &c) in candidates.iter().zip(&scores) {
        if c.is_nan() {
            continue;
        }
        let d = i.abs() + j.abs();
        if best.is_none_or(|(bc, bd, _)| c > bc || (c == bc && d < bd)) {
            best = Some((c, d, (i, j)));
        }
    }
    if let Some((_, _, (i, j))) = best {
        p[2] += f64::from(i) * step;
        p[5] += f64::from(j) * step;
    }
}

/// The outcome of the iterations at one level.
struct LevelRun {
    iterations: usize,
    correlation: f64,
    pixels: usize,
    settled: bool,
    failure: Option<String>,
}

/// The corners of a `w × h` level (scale `k`) in normalised coordinates.
fn corners(w: usize, h: usize, k: f64, norm: &Norm) -> [(f64, f64); 4] {
    let (xa, xb) = (-norm.cx / norm.s, (k * (w - 1) as f64 - norm.cx) / norm.s);
    let (ya, yb) = (-norm.cy / norm.s, (k * (h - 1) as f64 - norm.cy) / norm.s);
    [(xa, ya), (xb, ya), (xa, yb), (xb, yb)]
}

/// The normalised warp of `(x, y)` by the parameters `p`, with its denominator.
#[inline]
fn warp_hat(p: &[f64; 8], x: f64, y: f64) -> (f64, f64, f64) {
    let d = p[6] * x + p[7] * y + 1.0;
    (
        (p[0] * x + p[1] * y + p[2]) / d,
        (p[3] * x + p[4] * y + p[5]) / d,
        d,
    )
}

/// Which parameters an ECC run adjusts (the others stay as they are).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Model {
    /// `h02`, `h12`.
    Translation,
    /// The first two rows.
    Affine,
    /// All eight.
    Homography,
}

impl Model {
    fn free(self, k: usize) -> bool {
        match self {
            Model::Translation => k == 2 || k == 5,
            Model::Affine => k < 6,
            Model::Homography => true,
        }
    }
}

/// ECC iterations at one level, from and into `p`. On a failure `p` keeps the last estimate
/// that did not fail.
fn ecc_level(
    reference: &Level,
    img: &Level,
    norm: &Norm,
    p: &mut [f64; 8],
    model: Model,
    params: &HomographyParams,
) -> LevelRun {
    let mut run = LevelRun {
        iterations: 0,
        correlation: f64::NAN,
        pixels: 0,
        settled: false,
        failure: None,
    };
    let cs = corners(reference.w, reference.h, reference.k, norm);
    // Pixels of this level per normalised unit.
    let unit = norm.s / reference.k;
    let folds = |q: &[f64; 8]| {
        !q.iter().all(|v| v.is_finite())
            || cs.iter().any(|&(x, y)| {
                let d = warp_hat(q, x, y).2;
                d.is_nan() || d <= DEN_MIN
            })
    };
    // The last step: where it started, the step, the fraction of it taken, the correlation
    // before it. A step that lowered the correlation (ECC's steps can overshoot far from the
    // optimum) is halved, up to 6 times; none that helps means the start was the optimum.
    let mut last: Option<LastStep> = None;
    for _ in 0..params.max_iterations {
        let acc = accumulate(reference, img, norm, p);
        run.iterations += 1;
        let stats = Stats::of(&acc);
        if let Some(LastStep {
            from,
            delta,
            t,
            rho,
            pixels,
            moved,
        }) = last
        {
            let worse = match &stats {
                Ok(st) => st.correlation < rho - 1e-9,
                Err(_) => true,
            };
            if worse {
                // Halving a step of a tenth of a pixel or less is not worth its iterations:
                // the start is the optimum to that precision.
                if t <= 1.0 / 64.0 || moved * t < 10.0 * params.epsilon {
                    *p = from;
                    run.correlation = rho;
                    run.pixels = pixels;
                    run.settled = true;
                    return run;
                }
                let t = 0.5 * t;
                *p = step(&from, &delta, t);
                last = Some(LastStep {
                    from,
                    delta,
                    t,
                    rho,
                    pixels,
                    moved,
                });
                continue;
            }
        }
        run.pixels = acc.n as usize;
        let st = match stats {
            Ok(st) => st,
            Err(failure) => {
                run.failure = Some(failure);
                return run;
            }
        };
        run.correlation = st.correlation;
        let gr = SVector::<f64, 8>::from_fn(|a, _| {
            if model.free(a) {
                acc.gr[a] - st.mr * acc.g1[a]
            } else {
                0.0
            }
        });
        let gi = SVector::<f64, 8>::from_fn(|a, _| {
            if model.free(a) {
                acc.gi[a] - st.mi * acc.g1[a]
            } else {
                0.0
            }
        });
        let mut hm = SMatrix::<f64, 8, 8>::identity();
        for a in 0..8 {
            for b in 0..8 {
                if model.free(a) && model.free(b) {
                    hm[(a, b)] = acc.hh[a][b];
                }
            }
        }
        let Some(chol) = hm.cholesky() else {
            run.failure = Some(
                "the image gradients do not constrain a homography (too little texture)".into(),
            );
            return run;
        };
        let hi_gi = chol.solve(&gi);
        let lambda_n = st.var_i - gi.dot(&hi_gi);
        let lambda_d = st.cov - gr.dot(&hi_gi);
        if lambda_d.is_nan() || lambda_d <= 0.0 {
            run.failure = Some(format!(
                "the correlation with the reference fell to {:.3}: the frames do not seem to show \
                 the same scene",
                run.correlation
            ));
            return run;
        }
        let lambda = lambda_n / lambda_d;
        let delta = chol.solve(&(gr * lambda - gi));
        let mut t = 1.0;
        while folds(&step(p, &delta, t)) {
            t *= 0.5;
            if t < 1.0 / 64.0 {
                run.failure = Some("the estimate diverged (the warp would fold the frame)".into());
                return run;
            }
        }
        let next = step(p, &delta, t);
        let mut moved = 0f64;
        for &(x, y) in &cs {
            let (u0, v0, _) = warp_hat(p, x, y);
            let (u1, v1, _) = warp_hat(&next, x, y);
            moved = moved.max((u1 - u0).hypot(v1 - v0) * unit);
        }
        // The movement of the whole step (t = 1 of `delta`).
        last = Some(LastStep {
            from: *p,
            delta,
            t,
            rho: run.correlation,
            pixels: run.pixels,
            moved: moved / t,
        });
        *p = next;
        if moved < params.epsilon {
            // A step this small changes the correlation by less than it can be measured.
            run.settled = true;
            return run;
        }
    }
    run
}

/// An ECC step, kept until the next iteration has measured where it led.
#[derive(Clone, Copy)]
struct LastStep {
    /// Where it started.
    from: [f64; 8],
    /// The Gauss–Newton step.
    delta: SVector<f64, 8>,
    /// The fraction of it taken.
    t: f64,
    /// The correlation and the pixels compared at `from`.
    rho: f64,
    pixels: usize,
    /// How far the whole step moves the frame's corners, pixels of the level.
    moved: f64,
}

/// `p + t·delta`.
fn step(p: &[f64; 8], delta: &SVector<f64, 8>, t: f64) -> [f64; 8] {
    std::array::from_fn(|k| p[k] + t * delta[k])
}

/// The moments of one iteration's sums.
struct Stats {
    mr: f64,
    mi: f64,
    var_i: f64,
    cov: f64,
    correlation: f64,
}

impl Stats {
    /// The moments, or why the iteration cannot go on.
    fn of(acc: &Acc) -> std::result::Result<Stats, String> {
        if (acc.n as usize) < MIN_PIXELS {
            return Err(format!(
                "only {} pixels of the reference fall inside the frame",
                acc.n
            ));
        }
        let n = acc.n as f64;
        let (mr, mi) = (acc.sr / n, acc.si / n);
        let var_r = acc.srr - n * mr * mr;
        let var_i = acc.sii - n * mi * mi;
        let cov = acc.sri - n * mr * mi;
        if !(var_r > 1e-9 * n && var_i > 1e-9 * n) {
            return Err("the frames have no contrast where both are exposed".into());
        }
        Ok(Stats {
            mr,
            mi,
            var_i,
            cov,
            correlation: cov / (var_r * var_i).sqrt(),
        })
    }
}

/// The two frames' pyramids, their rank images counted over the region they share under `p`
/// and clipped where either is; or why there are none.
fn pair_pyramids(
    reference: &FineGrey,
    img: &FineGrey,
    norm: &Norm,
    p: &[f64; 8],
    levels: usize,
) -> std::result::Result<(Vec<Level>, Vec<Level>), String> {
    let hom = norm.pixel_homography(p);
    let inv = hom
        .inverse()
        .ok_or_else(|| "the estimate became singular".to_string())?;
    let (a, b) = rayon::join(
        || ranks(reference, &hom, img.w, img.h),
        || ranks(img, &inv, reference.w, reference.h),
    );
    // Both clipped where either frame is: the same radiances in both.
    let lo = a.black.max(b.black) as f32;
    let hi = (1.0 - a.clipped.max(b.clipped)) as f32;
    if hi <= lo {
        return Err(
            "no grey level is exposed in both frames (each is black or clipped where the \
                    other is not)"
                .into(),
        );
    }
    Ok(rayon::join(
        || pyramid(&a, lo, hi, levels),
        || pyramid(&b, lo, hi, levels),
    ))
}

/// ECC over the levels of a pair, coarsest first, from and into `p`: at the coarsest level (when
/// there are several) on the translation, the affine part and the whole homography in turn; at
/// every finer level down to `finest` on the homography. Returns the iterations and the
/// finest level's run.
fn descend(
    reference: &[Level],
    img: &[Level],
    norm: &Norm,
    p: &mut [f64; 8],
    finest: usize,
    params: &HomographyParams,
) -> (usize, LevelRun) {
    let mut iterations = 0;
    let mut last = None;
    let top = reference.len() - 1;
    for l in (finest..reference.len()).rev() {
        let models: &[Model] = if l == top && l > 0 {
            &[Model::Translation, Model::Affine, Model::Homography]
        } else {
            &[Model::Homography]
        };
        for &model in models {
            let start = *p;
            let run = ecc_level(&reference[l], &img[l], norm, p, model, params);
            iterations += run.iterations;
            if l > 0 && run.failure.is_some() {
                // A coarse level that cannot be used (too little texture, a step that would
                // fold the frame): the finer levels start where it started.
                *p = start;
            }
            last = Some(run);
        }
    }
    (iterations, last.expect("at least one level"))
}

/// Registers one frame onto the reference from the MTB shift: the translation search at the
/// coarsest level with the ranks counted over the region the MTB shift makes common, then
/// [`descend`] with the ranks counted over the region the translation found makes common, then
/// once more at the full resolution with the ranks counted over the region the homography found
/// makes common (the histograms of two views differ by what each sees alone, and so would their
/// ranks: on the virtual camera, counting them over whole frames left a bias of 0.3–0.6 px at
/// the corners).
fn register(
    reference: &FineGrey,
    img: &FineGrey,
    norm: &Norm,
    levels: usize,
    shift: (i32, i32),
    params: &HomographyParams,
) -> (Homography, HomographyReport) {
    let mut p = norm.translation(-f64::from(shift.0), -f64::from(shift.1));
    let mut report = HomographyReport {
        initial_shift: shift,
        iterations: 0,
        final_iterations: 0,
        correlation: f64::NAN,
        pixels: 0,
        converged: false,
        failure: None,
    };
    if levels > 1 {
        match pair_pyramids(reference, img, norm, &p, levels) {
            Ok((pr, pi)) => search_translation(&pr[levels - 1], &pi[levels - 1], norm, &mut p),
            Err(why) => {
                report.failure = Some(why);
                return (norm.pixel_homography(&p), report);
            }
        }
    }
    let (pr, pi) = match pair_pyramids(reference, img, norm, &p, levels) {
        Ok(pair) => pair,
        Err(why) => {
            report.failure = Some(why);
            return (norm.pixel_homography(&p), report);
        }
    };
    // Down to the second finest level; the finest is run with the ranks counted afresh.
    let (mut iterations, mut run) = descend(&pr, &pi, norm, &mut p, levels.min(2) - 1, params);
    drop((pr, pi));
    // A coarse level that failed leaves the estimate where it started; the full resolution
    // still gets its chance.
    if run.failure.is_none() || levels > 1 {
        match pair_pyramids(reference, img, norm, &p, 1) {
            Ok((pr, pi)) => {
                let (more, again) = descend(&pr, &pi, norm, &mut p, 0, params);
                iterations += more;
                run = again;
            }
            Err(why) => run.failure = Some(why),
        }
    }
    let failure = if let Some(f) = run.failure {
        Some(f)
    } else if !run.settled {
        Some(format!(
            "the iterations did not settle within {} at the full resolution",
            params.max_iterations
        ))
    } else if run.correlation < params.min_correlation {
        Some(format!(
            "the correlation with the reference is {:.3}, below {}: the frames do not match",
            run.correlation, params.min_correlation
        ))
    } else {
        None
    };
    report.iterations = iterations;
    report.final_iterations = run.iterations;
    report.correlation = run.correlation;
    report.pixels = run.pixels;
    report.converged = failure.is_none();
    report.failure = failure;
    (norm.pixel_homography(&p), report)
}

/// Where output pixel `(x, y)` (reference coordinates) samples a `w × h` frame through `hom`:
/// the top-left tap and the bilinear fractions, or `None` outside the frame.
#[inline]
fn sample_at(
    hom: &Homography,
    x: f64,
    y: f64,
    w: usize,
    h: usize,
) -> Option<(usize, usize, f64, f64)> {
    let (u, v) = hom.map(x, y)?;
    if !(u >= 0.0 && v >= 0.0 && u <= (w - 1) as f64 && v <= (h - 1) as f64) {
        return None;
    }
    let (x0, y0) = (
        (u as usize).min(w.saturating_sub(2)),
        (v as usize).min(h.saturating_sub(2)),
    );
    Some((x0, y0, u - x0 as f64, v - y0 as f64))
}

/// The largest axis-aligned rectangle of the reference frame's pixels that every frame covers
/// through its homography, as ((x0, y0), (width, height)); the first of the largest in row order.
pub fn covered_region(
    width: usize,
    height: usize,
    homographies: &[Homography],
) -> Result<((usize, usize), (usize, usize))> {
    let mut covered = vec![false; width * height];
    covered
        .par_chunks_mut(width.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, c) in row.iter_mut().enumerate() {
                *c = homographies
                    .iter()
                    .all(|hm| sample_at(hm, x as f64, y as f64, width, height).is_some());
            }
        });
    // Largest rectangle of ones: the histogram of run heights per row, with a stack.
    let mut heights = vec![0usize; width];
    let mut best = (0usize, (0usize, 0usize), (0usize, 0usize));
    let mut stack: Vec<usize> = Vec::with_capacity(width + 1);
    for y in 0..height {
        for (x, hgt) in heights.iter_mut().enumerate() {
            *hgt = if covered[y * width + x] { *hgt + 1 } else { 0 };
        }
        stack.clear();
        for x in 0..=width {
            let cur = if x < width { heights[x] } else { 0 };
            while let Some(&top) = stack.last() {
                if heights[top] < cur {
                    break;
                }
                stack.pop();
                let hgt = heights[top];
                let left = stack.last().map_or(0, |&l| l + 1);
                let area = hgt * (x - left);
                if area > best.0 {
                    best = (area, (left, y + 1 - hgt), (x - left, hgt));
                }
            }
            stack.push(x);
        }
    }
    if best.0 == 0 {
        return Err(AlignError::Shifts(format!(
            "the homographies leave no region of the {width}x{height} reference frame common to \
             all frames"
        )));
    }
    Ok((best.1, best.2))
}

/// Resamples every frame into the reference frame's geometry through its homography (reference
/// → frame, as [`estimate_homographies`] gives them): bilinear on the codes, rounded, with the
/// rule for clipped and black taps of the module's documentation; pixels from outside a frame
/// are code 0. With `crop`, every frame is cut to [`covered_region`] (no such pixel is left);
/// returns the stack and the output's top-left corner in reference coordinates. Times and names
/// are kept. An identity or integer-translation homography copies the codes exactly.
pub fn apply_homographies(
    stack: &ExposureStack,
    homographies: &[Homography],
    crop: bool,
) -> Result<(ExposureStack, (usize, usize))> {
    if homographies.len() != stack.len() {
        return Err(AlignError::Shifts(format!(
            "{} homographies for {} frames",
            homographies.len(),
            stack.len()
        )));
    }
    let (w, h) = (stack.width(), stack.height());
    let (origin, (ow, oh)) = if crop {
        covered_region(w, h, homographies)?
    } else {
        ((0, 0), (w, h))
    };
    let frames: Vec<Result<Frame>> = stack
        .frames()
        .par_iter()
        .zip(homographies)
        .map(|(f, hm)| {
            let img = &f.image;
            let geo = Warp {
                w,
                h,
                ch: img.channels(),
                top: (img.levels() - 1) as u32,
                origin,
                out: (ow, oh),
                hom: *hm,
            };
            let data = match img.data() {
                CodeData::U8(v) => CodeData::U8(geo.warp(v, |z| z as u8)),
                CodeData::U16(v) => CodeData::U16(geo.warp(v, |z| z as u16)),
            };
            Ok(Frame {
                image: CodeImage::new(ow, oh, img.channels(), img.bits(), data)?,
                time: f.time,
                name: f.name.clone(),
            })
        })
        .collect();
    let out = ExposureStack::new(frames.into_iter().collect::<Result<_>>()?)?;
    Ok((out, origin))
}

/// Bilinear taps with less weight than this are left out of a resampled code (the others
/// renormalised), so that an estimate a hair from a whole-pixel shift neither spreads clipped and
/// black codes by a pixel nor differs from the shift by more than rounding.
const MIN_TAP: f64 = 1.0 / 256.0;

struct Warp {
    w: usize,
    h: usize,
    ch: usize,
    top: u32,
    origin: (usize, usize),
    out: (usize, usize),
    hom: Homography,
}

impl Warp {
    fn warp<T>(&self, src: &[T], make: fn(u32) -> T) -> Vec<T>
    where
        T: Copy + Default + Into<u32> + Send + Sync,
    {
        let (ow, oh) = self.out;
        let (w, ch, top) = (self.w, self.ch, self.top);
        let mut out = vec![T::default(); ow * oh * ch];
        let m = &self.hom.0;
        let whole = |v: f64| v == v.round() && v.abs() < 1e9;
        if [
            m[0][0], m[0][1], m[1][0], m[1][1], m[2][0], m[2][1], m[2][2],
        ] == [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]
            && whole(m[0][2])
            && whole(m[1][2])
        {
            // An integer shift (the reference itself, or MTB's start): the rows copied, which is
            // what the bilinear taps would give.
            let (dx, dy) = (
                m[0][2] as i64 + self.origin.0 as i64,
                m[1][2] as i64 + self.origin.1 as i64,
            );
            let xa = (-dx).clamp(0, ow as i64) as usize;
            let xb = (w as i64 - dx).clamp(0, ow as i64) as usize;
            out.par_chunks_mut((ow * ch).max(1))
                .enumerate()
                .for_each(|(y, row)| {
                    let sy = y as i64 + dy;
                    if xa < xb && (0..self.h as i64).contains(&sy) {
                        let start = (sy as usize * w + (xa as i64 + dx) as usize) * ch;
                        row[xa * ch..xb * ch].copy_from_slice(&src[start..start + (xb - xa) * ch]);
                    }
                });
            return out;
        }
        out.par_chunks_mut((ow * ch).max(1))
            .enumerate()
            .for_each(|(y, row)| {
                let yr = (y + self.origin.1) as f64;
                for (x, o) in row.chunks_exact_mut(ch).enumerate() {
                    let xr = (x + self.origin.0) as f64;
                    let Some((x0, y0, fx, fy)) = sample_at(&self.hom, xr, yr, w, self.h) else {
                        continue;
                    };
                    let x1 = (x0 + 1).min(w - 1);
                    let y1 = (y0 + 1).min(self.h - 1);
                    let taps = [
                        ((y0 * w + x0) * ch, (1.0 - fx) * (1.0 - fy)),
                        ((y0 * w + x1) * ch, fx * (1.0 - fy)),
                        ((y1 * w + x0) * ch, (1.0 - fx) * fy),
                        ((y1 * w + x1) * ch, fx * fy),
                    ];
                    for (c, oc) in o.iter_mut().enumerate() {
                        let (mut acc, mut sum, mut clipped, mut black) = (0.0, 0.0, false, false);
                        for &(i, wt) in &taps {
                            if wt >= MIN_TAP {
                                let z: u32 = src[i + c].into();
                                clipped |= z == top;
                                black |= z == 0;
                                acc += wt * f64::from(z);
                                sum += wt;
                            }
                        }
                        let z = if clipped {
                            top
                        } else if black {
                            0
                        } else {
                            ((acc / sum).round() as u32).min(top)
                        };
                        *oc = make(z);
                    }
                }
            });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homography_algebra() {
        let a = Homography([[1.01, 0.02, 3.0], [-0.02, 0.99, -4.0], [1e-4, -2e-4, 1.0]]);
        let inv = a.inverse().unwrap();
        let (u, v) = a.map(50.0, 70.0).unwrap();
        let (x, y) = inv.map(u, v).unwrap();
        assert!((x - 50.0).abs() < 1e-9 && (y - 70.0).abs() < 1e-9);
        let id = a.compose(&inv);
        for r in 0..3 {
            for c in 0..3 {
                let want = if r == c { 1.0 } else { 0.0 };
                assert!((id.0[r][c] - want).abs() < 1e-12, "{id:?}");
            }
        }
        assert_eq!(
            Homography::translation(2.0, -1.0).map(1.0, 1.0),
            Some((3.0, 0.0))
        );
        let behind = Homography([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]]);
        assert_eq!(behind.map(2.0, 0.0), None);
    }

    #[test]
    fn local_motion_of_a_similarity() {
        // Rotation by 2° and scale 1.01 about (100, 50), then a shift by (3, −4).
        let (sn, cs) = 2f64.to_radians().sin_cos();
        let (a, b) = (1.01 * cs, 1.01 * sn);
        let hm = Homography([
            [a, -b, 100.0 - a * 100.0 + b * 50.0 + 3.0],
            [b, a, 50.0 - b * 100.0 - a * 50.0 - 4.0],
            [0.0, 0.0, 1.0],
        ]);
        let m = hm.local_motion(100.0, 50.0).unwrap();
        assert!(
            (m.shift.0 + 3.0).abs() < 1e-9 && (m.shift.1 - 4.0).abs() < 1e-9,
            "{m:?}"
        );
        assert!(
            (m.degrees - 2.0).abs() < 1e-9 && (m.scale - 1.01).abs() < 1e-12,
            "{m:?}"
        );
        let t = Homography::translation(-5.0, 7.0)
            .local_motion(1.0, 2.0)
            .unwrap();
        assert_eq!(t.shift, (5.0, -7.0));
        assert_eq!((t.degrees, t.scale), (0.0, 1.0));
    }

    #[test]
    fn normalised_parameters_round_trip() {
        let norm = Norm::new(320, 240);
        let t = norm.pixel_homography(&norm.translation(-5.0, 7.0));
        let (u, v) = t.map(10.0, 20.0).unwrap();
        assert!((u - 5.0).abs() < 1e-12 && (v - 27.0).abs() < 1e-12);
        // A parameter vector and its pixel form agree at every level's pixel.
        let p = [1.01, 0.03, 0.05, -0.02, 0.98, -0.1, 0.02, -0.01];
        let hm = norm.pixel_homography(&p);
        for (x, y) in [(0.0, 0.0), (319.0, 239.0), (100.0, 33.0)] {
            let (xh, yh) = ((x - norm.cx) / norm.s, (y - norm.cy) / norm.s);
            let (uh, vh, _) = warp_hat(&p, xh, yh);
            let (u, v) = hm.map(x, y).unwrap();
            assert!((uh * norm.s + norm.cx - u).abs() < 1e-9);
            assert!((vh * norm.s + norm.cy - v).abs() < 1e-9);
        }
    }

    #[test]
    fn largest_covered_rectangle() {
        // One frame moved by (3, −2): the rest of the 10 × 8 frame, 7 × 6 from (0, 2).
        let homs = [Homography::IDENTITY, Homography::translation(-3.0, 2.0)];
        assert_eq!(covered_region(10, 8, &homs).unwrap(), ((3, 0), (7, 6)));
        let far = [Homography::IDENTITY, Homography::translation(20.0, 0.0)];
        assert!(covered_region(10, 8, &far).is_err());
    }

    #[test]
    fn levels_stop_at_small_sides() {
        assert_eq!(usable_levels(320, 240, 5), 4);
        assert_eq!(usable_levels(2000, 1500, 5), 5);
        assert_eq!(usable_levels(40, 30, 5), 1);
        assert_eq!(usable_levels(640, 480, 1), 1);
    }

    #[test]
    fn parameters_are_checked() {
        assert!(HomographyParams::default().validate().is_ok());
        for bad in [
            HomographyParams {
                levels: 0,
                ..Default::default()
            },
            HomographyParams {
                epsilon: 0.0,
                ..Default::default()
            },
            HomographyParams {
                clip_margin: 64,
                ..Default::default()
            },
            HomographyParams {
                min_correlation: f64::NAN,
                ..Default::default()
            },
            HomographyParams {
                max_iterations: 0,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
