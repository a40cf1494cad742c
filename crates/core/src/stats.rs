//! Small statistics used across hdrkit (info summaries, test figures, robust ranges).

/// The `p`-th percentile (0..=100) of `values` by linear interpolation between order statistics
/// (numpy's default). Non-finite values are ignored; `None` when nothing is left.
pub fn percentile(values: &[f32], p: f64) -> Option<f64> {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    percentiles_sorted(sort(&mut v), &[p]).map(|r| r[0])
}

/// Several percentiles at once (one sort).
pub fn percentiles(values: &[f32], ps: &[f64]) -> Option<Vec<f64>> {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    percentiles_sorted(sort(&mut v), ps)
}

/// Median of the finite values.
pub fn median(values: &[f32]) -> Option<f64> {
    percentile(values, 50.0)
}

fn sort(v: &mut [f32]) -> &[f32] {
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    v
}

fn percentiles_sorted(v: &[f32], ps: &[f64]) -> Option<Vec<f64>> {
    if v.is_empty() {
        return None;
    }
    Some(
        ps.iter()
            .map(|p| {
                let x = (p.clamp(0.0, 100.0) / 100.0) * (v.len() - 1) as f64;
                let i = x.floor() as usize;
                let j = (i + 1).min(v.len() - 1);
                let f = x - i as f64;
                v[i] as f64 * (1.0 - f) + v[j] as f64 * f
            })
            .collect(),
    )
}

/// Dynamic range of the positive finite values between two percentiles, as (low, high, stops).
/// Stops = log2(high / low). `None` when there are no positive values.
pub fn dynamic_range(values: &[f32], low_pct: f64, high_pct: f64) -> Option<(f64, f64, f64)> {
    let mut v: Vec<f32> = values
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    let r = percentiles_sorted(sort(&mut v), &[low_pct, high_pct])?;
    Some((r[0], r[1], (r[1] / r[0]).log2()))
}

/// The smallest and largest positive finite value, `None` when there is none.
pub fn positive_range(values: &[f32]) -> Option<(f32, f32)> {
    values
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold(None, |r, v| match r {
            None => Some((v, v)),
            Some((lo, hi)) => Some((v.min(lo), v.max(hi))),
        })
}

/// What `hdrkit info` says about an image's values.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Per channel, the smallest and largest finite value (∞, −∞ when a channel has none).
    pub per_channel: Vec<(f32, f32)>,
    /// Values that are NaN or infinite.
    pub non_finite: usize,
    /// The luminance percentiles [`Summary::PERCENTILES`] (empty when nothing is finite).
    pub luminance_percentiles: Vec<f64>,
    /// Dynamic range of the positive luminance between its 1st and 99th percentiles.
    pub robust_range: Option<(f64, f64, f64)>,
    /// Dynamic range of all positive luminance.
    pub full_range: Option<(f64, f64, f64)>,
}

impl Summary {
    /// The luminance percentiles a summary reports.
    pub const PERCENTILES: [f64; 7] = [0.0, 1.0, 5.0, 50.0, 95.0, 99.0, 100.0];

    /// Summarises `img`'s values (Rec. 709 luminance for 3 channels).
    pub fn of(img: &crate::Radiance) -> Summary {
        let c = img.channels();
        let per_channel = (0..c)
            .map(|k| {
                img.data()
                    .iter()
                    .skip(k)
                    .step_by(c)
                    .filter(|v| v.is_finite())
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                        (lo.min(v), hi.max(v))
                    })
            })
            .collect();
        let lum = img.luminance();
        Summary {
            per_channel,
            non_finite: img.count_non_finite(),
            luminance_percentiles: percentiles(&lum, &Self::PERCENTILES).unwrap_or_default(),
            robust_range: dynamic_range(&lum, 1.0, 99.0),
            full_range: dynamic_range(&lum, 0.0, 100.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_numpy_linear_interpolation() {
        let v = [4.0, 1.0, 3.0, 2.0, f32::NAN];
        assert_eq!(median(&v), Some(2.5));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 100.0), Some(4.0));
        assert!((percentile(&v, 10.0).unwrap() - 1.3).abs() < 1e-9);
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn a_summary_keeps_channels_apart_and_skips_non_finite_values() {
        let img = crate::Radiance::from_vec(2, 1, 2, vec![1.0, 8.0, f32::NAN, 2.0]).unwrap();
        let s = Summary::of(&img);
        assert_eq!(s.per_channel, vec![(1.0, 1.0), (2.0, 8.0)]);
        assert_eq!(s.non_finite, 1);
        assert_eq!(s.full_range.map(|r| r.2), Some(0.0));
        assert_eq!(
            positive_range(&[0.0, 3.0, f32::INFINITY, 0.5]),
            Some((0.5, 3.0))
        );
        assert_eq!(positive_range(&[0.0, -1.0]), None);
    }

    #[test]
    fn dynamic_range_in_stops() {
        let v = [0.0, 1.0, 2.0, 1024.0];
        let (lo, hi, stops) = dynamic_range(&v, 0.0, 100.0).unwrap();
        assert_eq!((lo, hi, stops), (1.0, 1024.0, 10.0));
    }
}
