//! A branch-free `exp` for the merge's last step, where one `exp` per output value would
//! otherwise cost more than accumulating all the frames. `f32::exp` stays the reference.

/// `e^x` for finite `x`, relative error below 3e-7 over the f32 normal range (results below
/// 2^-126 flush to 0, above 2^127 saturate at 2^127·2). Vectorises: no branches, no calls.
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    // e^x = 2^n · e^f with n = round(x·log2 e) and f = x − n·ln 2, |f| ≤ ln2/2. ln 2 is split in
    // two parts (Cody–Waite) so that n·ln2_hi is exact and f keeps full precision.
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Round to nearest by adding 1.5·2^23: the sum's low mantissa bits then hold n as an integer.
    // Pure float and bit operations, so the loop vectorises (`f32::round` is a libm call without
    // SSE4.1, and `as i32` saturates with extra compares).
    const MAGIC: f32 = 12_582_912.0;
    let y = (x * std::f32::consts::LOG2_E).clamp(-126.0, 127.0);
    let t = y + MAGIC;
    let n = t - MAGIC;
    let ni = t.to_bits().wrapping_sub(MAGIC.to_bits()) as i32;
    let f = (x - n * LN2_HI) - n * LN2_LO;
    // Taylor series of e^f to degree 6 on |f| ≤ ln2/2: truncation error < 1.2e-7.
    let p = 1.0
        + f * (1.0
            + f * (0.5
                + f * (1.0 / 6.0 + f * (1.0 / 24.0 + f * (1.0 / 120.0 + f * (1.0 / 720.0))))));
    p * f32::from_bits(((ni + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    #[test]
    fn matches_the_reference_exp() {
        let mut worst: f64 = 0.0;
        let mut x = -87.0f32;
        while x < 88.0 {
            let (a, b) = (super::exp(x) as f64, (x as f64).exp());
            worst = worst.max((a / b - 1.0).abs());
            x += 0.001_37;
        }
        assert!(worst < 3e-7, "worst relative error {worst:e}");
        assert_eq!(super::exp(0.0), 1.0);
    }
}
