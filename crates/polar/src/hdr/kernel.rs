//! The per-unit estimate shared by the planes path and the fused mosaic path: the lookup tables
//! and thresholds of one reconstruction ([`Kernel`]) and one channel of one unit through Stokes,
//! the Eq. 7 exposures and Eq. 13 / Eq. 16 ([`Kernel::unit`]), see the [module docs](super).

use super::params::{HdrMethod, HdrParams, Weighting};
use crate::error::{PolarError, Result};
use hdrkit_core::Response;

/// Per-level tables and thresholds shared by all units.
pub(super) struct Kernel {
    /// g per channel and code.
    pub(super) g: Vec<Vec<f32>>,
    /// Eq. 13 base weight per channel and code: W (seed, exposure) or 1/σ²(g) (noise).
    pub(super) w13: Vec<Vec<f32>>,
    /// Power of tᵢ/t₀ multiplying `w13`: 0 seed, 1 exposure, 2 noise.
    pub(super) tpow: u8,
    /// σ²(g) per channel and code (noise weighting only; empty otherwise).
    pub(super) var: Vec<Vec<f32>>,
    /// W per pair sum `z_i + z_{i+2}` (of the pair mean).
    pub(super) wp: Vec<f32>,
    pub(super) top: u32,
    /// Well-exposed codes `lo..=hi`, pair sums `plo..=phi`.
    pub(super) lo: u32,
    pub(super) hi: u32,
    pub(super) plo: u32,
    pub(super) phi: u32,
    pub(super) reject: bool,
    pub(super) method: HdrMethod,
}

/// Result of one channel of one unit.
#[derive(Clone, Copy, Default)]
pub(super) struct Unit {
    pub(super) value: f32,
    pub(super) dop: f32,
    pub(super) aop: f32,
    pub(super) weight: f32,
    /// 0 valid, 1 clipped high (a code at the top), 2 clipped low (under-determined, no code
    /// above the well-exposed band).
    pub(super) status: u8,
    pub(super) eq13: bool,
    pub(super) completed: bool,
    pub(super) filled: bool,
}

/// Smallest relative equivalent exposure `tᵢ/t₀` Eq. 13 divides by.
pub(super) const MIN_REL_EXPOSURE: f32 = 1e-4;

impl Kernel {
    pub(super) fn new(
        bits: u8,
        channels: usize,
        response: &Response,
        p: &HdrParams,
    ) -> Result<Kernel> {
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(PolarError::Parameter(format!(
                "weight sigma {} must be positive",
                p.sigma
            )));
        }
        let [lo, hi] = p.well_exposed;
        if !(0.0..=1.0).contains(&lo) || !(0.0..=1.0).contains(&hi) || lo > hi {
            return Err(PolarError::Parameter(format!(
                "well-exposed band [{lo}, {hi}] must satisfy 0 <= low <= high <= 1"
            )));
        }
        let r = response.resample(bits)?.with_channels(channels)?;
        let levels = r.levels();
        let top = (levels - 1) as f64;
        let gauss = |x: f64| (-(x - 0.5).powi(2) / (2.0 * p.sigma * p.sigma)).exp() as f32;
        let w: Vec<f32> = (0..levels).map(|z| gauss(z as f64 / top)).collect();
        let var: Vec<Vec<f32>> = match p.weighting {
            Weighting::NoiseOptimal(nm) => {
                if !(nm.full_well.is_finite()
                    && nm.full_well > 0.0
                    && nm.read_noise.is_finite()
                    && nm.read_noise >= 0.0)
                {
                    return Err(PolarError::Parameter(format!(
                        "noise model {nm:?}: full well must be positive, read noise non-negative"
                    )));
                }
                r.tables()
                    .iter()
                    .map(|t| {
                        let k = nm.full_well / t[levels - 1].max(1e-12);
                        (0..levels)
                            .map(|z| {
                                let (a, b) = (z.saturating_sub(1), (z + 1).min(levels - 1));
                                let q = (t[b] - t[a]) / (b - a) as f64;
                                let e2 = nm.read_noise.powi(2)
                                    + k * t[z].max(0.0)
                                    + (k * q).powi(2) / 12.0;
                                // Floor so a flat response piece cannot give infinite weight.
                                (e2 / (k * k)).max(1e-12) as f32
                            })
                            .collect()
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        Ok(Kernel {
            g: r.tables()
                .iter()
                .map(|t| t.iter().map(|&v| v as f32).collect())
                .collect(),
            w13: if var.is_empty() {
                vec![w; channels]
            } else {
                var.iter()
                    .map(|v| v.iter().map(|&s| s.recip()).collect())
                    .collect()
            },
            tpow: match p.weighting {
                Weighting::Seed => 0,
                Weighting::Exposure => 1,
                Weighting::NoiseOptimal(_) => 2,
            },
            var,
            wp: (0..2 * levels - 1)
                .map(|s| gauss(s as f64 / (2.0 * top)))
                .collect(),
            top: top as u32,
            lo: (lo * top).ceil() as u32,
            hi: (hi * top).floor() as u32,
            plo: (2.0 * lo * top).ceil() as u32,
            phi: (2.0 * hi * top).floor() as u32,
            reject: p.reject_clipped,
            method: p.method,
        })
    }

    /// Normalised Stokes `(s₁, s₂)` of a *determined* channel of a unit — all four pixels well
    /// exposed, or three and a saturated fourth completed from the model — the fill's source;
    /// `None` otherwise.
    #[inline]
    pub(super) fn determined(&self, z: [u32; 4], g: &[f32]) -> Option<(f32, f32)> {
        let mut gs = z.map(|c| g[c as usize]);
        let well = z.map(|c| (self.lo..=self.hi).contains(&c));
        let n_well = well.iter().filter(|&&b| b).count();
        if n_well < 3 {
            return None;
        }
        if n_well == 3 {
            let k = well.iter().position(|&b| !b).unwrap_or(0);
            let model = gs[(k + 1) % 4] + gs[(k + 3) % 4] - gs[(k + 2) % 4];
            if !(self.reject && z[k] == self.top && model > gs[k]) {
                return None;
            }
            gs[k] = model;
        }
        let s0 = 0.5 * (gs[0] + gs[1] + gs[2] + gs[3]);
        (s0 > 1e-12).then(|| ((gs[0] - gs[2]) / s0, (gs[1] - gs[3]) / s0))
    }

    /// One channel of one unit: codes `z` (0°, 45°, 90°, 135°), its g table, the known
    /// `(d·cos 2θ, d·sin 2θ, d, θ)` if any, and the estimate to run.
    #[inline]
    pub(super) fn unit(
        &self,
        z: [u32; 4],
        c: usize,
        known: Option<[f32; 4]>,
        method: HdrMethod,
    ) -> Unit {
        let g = &self.g[c];
        let w13 = &self.w13[c];
        let gv = z.map(|c| g[c as usize]);
        let sat = z.map(|c| self.reject && c == self.top);
        let black = z.map(|c| self.reject && c == 0);
        let n_sat = sat.iter().filter(|&&s| s).count();
        let mut u = Unit::default();

        // Stokes (in units of t0): complete a single saturated pixel from g1 + g3 = g2 + g4.
        let mut gs = gv;
        if n_sat == 1 {
            let k = sat.iter().position(|&s| s).unwrap_or(0);
            let model = gv[(k + 1) % 4] + gv[(k + 3) % 4] - gv[(k + 2) % 4];
            if model > gs[k] {
                gs[k] = model;
                u.completed = true;
            }
        }
        let (dc, ds) = match known {
            Some([dc, ds, d, th]) => {
                u.dop = d;
                u.aop = th;
                (dc, ds)
            }
            None => {
                let s0 = 0.5 * (gs[0] + gs[1] + gs[2] + gs[3]);
                let s1 = gs[0] - gs[2];
                let s2 = gs[1] - gs[3];
                if s0 > 1e-12 {
                    // Noise or misregistration can give d > 1: keep the angle, clamp d to 1.
                    let [dc, ds, d, th] = polarization_of(s1 / s0, s2 / s0);
                    u.dop = d;
                    u.aop = th;
                    (dc, ds)
                } else {
                    (0.0, 0.0)
                }
            }
        };

        // Eq. 13 with the exposures of Eq. 7, relative to t0.
        let eq13 = || {
            let e = [
                0.5 * (1.0 + dc),
                0.5 * (1.0 + ds),
                0.5 * (1.0 - dc),
                0.5 * (1.0 - ds),
            ];
            let (mut num, mut den, mut good) = (0f32, 0f32, false);
            for i in 0..4 {
                if sat[i] || black[i] || e[i] < MIN_REL_EXPOSURE {
                    continue;
                }
                let w = match self.tpow {
                    0 => w13[z[i] as usize],
                    1 => w13[z[i] as usize] * e[i],
                    _ => w13[z[i] as usize] * e[i] * e[i],
                };
                num += w * gv[i] / e[i];
                den += w;
                good |= (self.lo..=self.hi).contains(&z[i]);
            }
            // d, θ from the unit are only sound with at most one saturated pixel.
            let ok = den > 0.0 && good && (known.is_some() || n_sat <= 1);
            (num, den, ok)
        };
        // Eq. 16: the exposure-independent pair sums. A black member is only a bound (its g
        // may sit on the response's floor g(0) > 0), so pairs without one are preferred.
        let eq16 = || {
            let complete = |i: usize| !(sat[i] || sat[i + 2] || black[i] || black[i + 2]);
            let strict = complete(0) || complete(1);
            let (mut num, mut den, mut good) = (0f32, 0f32, false);
            for i in 0..2 {
                let j = i + 2;
                if sat[i] || sat[j] || (black[i] && black[j]) || (strict && !complete(i)) {
                    continue;
                }
                let s = z[i] + z[j];
                let w = match self.var.get(c) {
                    Some(v) => (v[z[i] as usize] + v[z[j] as usize]).recip(),
                    None => self.wp[s as usize],
                };
                num += w * (gv[i] + gv[j]);
                den += w;
                good |= (self.plo..=self.phi).contains(&s);
            }
            (num, den, den > 0.0 && good)
        };
        let (num, den, ok, used13) = match method {
            HdrMethod::Eq13 => {
                let (n, d, ok) = eq13();
                (n, d, ok, true)
            }
            HdrMethod::Eq16 => {
                let (n, d, ok) = eq16();
                (n, d, ok, false)
            }
            HdrMethod::Hybrid => {
                if z.iter().all(|c| (self.lo..=self.hi).contains(c)) {
                    let (n, d, ok) = eq13();
                    (n, d, ok, true)
                } else {
                    let (n, d, ok) = eq16();
                    if ok {
                        (n, d, ok, false)
                    } else {
                        let (n, d, ok) = eq13();
                        (n, d, ok, true)
                    }
                }
            }
        };
        u.weight = den;
        u.eq13 = used13 && ok;
        if ok {
            u.value = num / den;
            if used13 && n_sat > 0 {
                if let Some([dc, ds, _, _]) = known {
                    // d, θ from elsewhere may disagree with the clipped pixels: never report
                    // less than they prove, the clipped pairs and g(top)/tₖ of each one.
                    let e = [1.0 + dc, 1.0 + ds, 1.0 - dc, 1.0 - ds];
                    let mut lb = (gv[0] + gv[2]).max(gv[1] + gv[3]);
                    for k in 0..4 {
                        if sat[k] && e[k] > 2.0 * MIN_REL_EXPOSURE {
                            lb = lb.max(2.0 * gv[k] / e[k]);
                        }
                    }
                    u.value = u.value.max(lb);
                }
            }
        } else {
            // The model's bound: each pair sums to I0·t0, a clipped g is a lower bound.
            u.value = (gv[0] + gv[2]).max(gv[1] + gv[3]);
            // Clipped high where a code is the top one. A unit with no code in the band and
            // one above it, unclipped, is a measurement (its pair sums are the model's value),
            // not black. The others are under-determined: flagged low, for the fill to revisit.
            let bright = z.iter().all(|c| !(self.lo..=self.hi).contains(c))
                && z.iter().any(|&c| c > self.hi);
            u.status = if z.contains(&self.top) {
                1
            } else if bright {
                0
            } else {
                2
            };
            // Dark (nothing saturated) with d, θ from elsewhere: the exposure-aware weights'
            // mean leans on the most-exposed pixel, a better dark estimate than the pair sums.
            if u.status == 2 && self.tpow > 0 && used13 && den > 0.0 && known.is_some() {
                u.value = num / den;
            }
        }
        u
    }
}

/// Wraps an angle to `[0, π)`.
#[inline]
pub(super) fn wrap_pi(mut th: f32) -> f32 {
    if th < 0.0 {
        th += std::f32::consts::PI;
    }
    if th >= std::f32::consts::PI {
        th -= std::f32::consts::PI;
    }
    th
}

/// `(d·cos 2θ, d·sin 2θ, d, θ)` of normalised Stokes `(s₁, s₂)`, d clamped to 1.
#[inline]
pub(super) fn polarization_of(mut dc: f32, mut ds: f32) -> [f32; 4] {
    let n2 = dc * dc + ds * ds;
    if n2 > 1.0 {
        let k = n2.sqrt().recip();
        dc *= k;
        ds *= k;
    }
    [
        dc,
        ds,
        (dc * dc + ds * ds).sqrt(),
        wrap_pi(0.5 * ds.atan2(dc)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_weights_on_normalised_codes_and_pair_means() {
        let r = Response::linear(8, 1).unwrap();
        let k = Kernel::new(8, 1, &r, &HdrParams::default()).unwrap();
        // W(x) = exp(−(x − ½)²/(2·0.2²)) at x = z/255.
        for z in [0usize, 51, 128, 200, 255] {
            let x = z as f64 / 255.0;
            let want = (-(x - 0.5).powi(2) / 0.08).exp();
            assert!((f64::from(k.w13[0][z]) - want).abs() < 1e-6, "{z}");
        }
        // A pair is weighted by its mean code: (0, 255) weighs like 127.5.
        let want = (-(127.5f64 / 255.0 - 0.5).powi(2) / 0.08).exp();
        assert!((f64::from(k.wp[255]) - want).abs() < 1e-6);
        assert_eq!(k.wp[510], k.w13[0][255]);
        assert_eq!((k.lo, k.hi), (13, 242)); // ceil(0.05·255), floor(0.95·255)
    }
}
