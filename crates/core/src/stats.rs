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
    fn dynamic_range_in_stops() {
        let v = [0.0, 1.0, 2.0, 1024.0];
        let (lo, hi, stops) = dynamic_range(&v, 0.0, 100.0).unwrap();
        assert_eq!((lo, hi, stops), (1.0, 1024.0, 10.0));
    }
}
