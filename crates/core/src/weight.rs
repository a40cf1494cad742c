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
    /// A Gaussian on normalised codes `x = z/(levels−1)`: `exp(−(x − ½)² / (2σ²))`. σ = 0.2 in
    /// the polarization seed (000 Eq. 12); pfstools' `--gauss` default is also 0.2.
    Gaussian {
        /// Standard deviation in normalised code units.
        sigma: f64,
    },
    /// Robertson et al.'s weight as OpenCV's `RobertsonWeights` lays it out: the 1999 Gaussian
    /// `exp(−4(z − c)²/c²)`, `c = (levels−1)/2`, shifted and scaled to be exactly 0 at both ends
    /// and 1 in the middle (REFERENCE §1.2).
    Robertson,
}

impl Weight {
    /// Parses `hat`, `triangle`, `robertson`, `gaussian` (σ 0.2) or `gaussian:SIGMA`.
    pub fn parse(name: &str) -> Option<Weight> {
        let n = name.to_ascii_lowercase();
        match n.split_once(':') {
            Some(("gaussian", s)) => s
                .trim()
                .parse()
                .ok()
                .filter(|s: &f64| *s > 0.0)
                .map(|sigma| Weight::Gaussian { sigma }),
            Some(_) => None,
            None => match n.as_str() {
                "hat" => Some(Weight::Hat),
                "triangle" | "opencv" => Some(Weight::Triangle),
                "gaussian" => Some(Weight::Gaussian { sigma: 0.2 }),
                "robertson" => Some(Weight::Robertson),
                _ => None,
            },
        }
    }

    /// Name as accepted by [`Weight::parse`].
    pub fn name(&self) -> String {
        match self {
            Weight::Hat => "hat".into(),
            Weight::Triangle => "triangle".into(),
            Weight::Gaussian { sigma } => format!("gaussian:{sigma}"),
            Weight::Robertson => "robertson".into(),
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
            Weight::Gaussian { sigma } => {
                let x = z / zmax - 0.5;
                (-x * x / (2.0 * sigma * sigma)).exp()
            }
            Weight::Robertson => {
                // v = z/q − 2 with q = zmax/4; e⁴/(e⁴−1)·exp(−v²) + 1/(1−e⁴).
                let v = z / (zmax / 4.0) - 2.0;
                let e4 = 4f64.exp();
                (e4 / (e4 - 1.0) * (-v * v).exp() + 1.0 / (1.0 - e4)).max(0.0)
            }
        }
    }

    /// The weight of every code, `levels` entries.
    pub fn table(&self, levels: usize) -> Vec<f64> {
        (0..levels).map(|z| self.eval(z, levels)).collect()
    }
}

impl std::fmt::Display for Weight {
    /// [`Weight::name`].
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

impl std::str::FromStr for Weight {
    type Err = String;

    /// [`Weight::parse`], with a message listing the names.
    fn from_str(s: &str) -> Result<Self, String> {
        Weight::parse(s).ok_or_else(|| {
            format!("unknown weight '{s}' (hat, triangle, robertson, gaussian or gaussian:SIGMA)")
        })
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
    fn gaussian_and_robertson_shapes() {
        let g = Weight::Gaussian { sigma: 0.2 };
        assert!((g.eval(0, 256) - (-0.125f64 / 0.04).exp()).abs() < 1e-12);
        assert!(
            (Weight::Robertson.eval(0, 256)).abs() < 1e-12
                && Weight::Robertson.eval(255, 256).abs() < 1e-12
        );
        assert!((Weight::Robertson.eval(255, 511) - 1.0).abs() < 1e-12); // exact middle of 511 levels
        assert_eq!(
            Weight::parse("gaussian:0.3"),
            Some(Weight::Gaussian { sigma: 0.3 })
        );
        assert_eq!(Weight::parse("robertson"), Some(Weight::Robertson));
        assert_eq!(Weight::parse("gaussian:-1"), None);
    }

    #[test]
    fn triangle_matches_opencv_at_8_bits() {
        // OpenCV triangleWeights: z+1 for z < 128, 256 − z otherwise.
        let w = Weight::Triangle.table(256);
        assert_eq!((w[0], w[127], w[128], w[255]), (1.0, 128.0, 128.0, 1.0));
    }
}
