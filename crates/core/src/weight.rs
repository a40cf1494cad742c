/// Certainty weight of a code value, used by calibration (Debevec's data and smoothness terms) and
/// by merging. Evaluated on `levels = 2^bits` codes so one definition serves every bit depth.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Weight {
    /// Debevec & Malik's hat: `z − zmin` below the middle, `zmax − z` above; 0 at both ends
    /// (seed 002 Eq. 3.9, REFERENCE §1.1). OpenCV's CalibrateDebevec uses this weight since 2025
    /// (opencv/opencv#27270); its current expected test curve is reproduced with it.
    #[default]
    Hat,
    /// OpenCV's `triangleWeights`: `z + 1` below the middle, `levels − z` above; never zero
    /// (range 1..levels/2), so clipped codes still count a little. Used by OpenCV's MergeDebevec
    /// and, before opencv/opencv#27270 (2025), by its CalibrateDebevec.
    Triangle,
}

impl Weight {
    /// Parses `hat` or `triangle`.
    pub fn parse(name: &str) -> Option<Weight> {
        match name.to_ascii_lowercase().as_str() {
            "hat" => Some(Weight::Hat),
            "triangle" | "opencv" => Some(Weight::Triangle),
            _ => None,
        }
    }

    /// Name as accepted by [`Weight::parse`].
    pub fn name(&self) -> &'static str {
        match self {
            Weight::Hat => "hat",
            Weight::Triangle => "triangle",
        }
    }

    /// Weight of code `z` among `levels` codes, in code units (the hat peaks at `(levels−1)/2`).
    pub fn eval(&self, z: usize, levels: usize) -> f64 {
        let zmax = (levels - 1) as f64;
        let z = z as f64;
        match self {
            // Paper: w = z − zmin for z ≤ (zmin+zmax)/2, else zmax − z.
            Weight::Hat => {
                if z <= 0.5 * zmax {
                    z
                } else {
                    zmax - z
                }
            }
            Weight::Triangle => {
                if z < (levels / 2) as f64 {
                    z + 1.0
                } else {
                    levels as f64 - z
                }
            }
        }
    }

    /// The weight of every code, `levels` entries.
    pub fn table(&self, levels: usize) -> Vec<f64> {
        (0..levels).map(|z| self.eval(z, levels)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hat_matches_the_paper_at_8_bits() {
        let w = Weight::Hat.table(256);
        assert_eq!(
            (w[0], w[1], w[127], w[128], w[254], w[255]),
            (0.0, 1.0, 127.0, 127.0, 1.0, 0.0)
        );
    }

    #[test]
    fn triangle_matches_opencv_at_8_bits() {
        // OpenCV triangleWeights: z+1 for z < 128, 256 − z otherwise.
        let w = Weight::Triangle.table(256);
        assert_eq!((w[0], w[127], w[128], w[255]), (1.0, 128.0, 128.0, 1.0));
    }
}
