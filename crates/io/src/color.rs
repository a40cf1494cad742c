//! Small colorimetry helpers (RGB ↔ XYZ from chromaticities).

/// The RGB → XYZ matrix of primaries `prim` (xy of R, G, B) and white point `white` (xy), with
/// the white's Y = 1 (rows X, Y, Z).
pub(crate) fn rgb_to_xyz(prim: [[f64; 2]; 3], white: [f64; 2]) -> [[f64; 3]; 3] {
    let xyz = |xy: [f64; 2]| [xy[0] / xy[1], 1.0, (1.0 - xy[0] - xy[1]) / xy[1]];
    let (r, g, b) = (xyz(prim[0]), xyz(prim[1]), xyz(prim[2]));
    let p = [[r[0], g[0], b[0]], [r[1], g[1], b[1]], [r[2], g[2], b[2]]];
    let inv = invert3(p).unwrap_or([[0.0; 3]; 3]);
    let w = xyz(white);
    let s: [f64; 3] =
        std::array::from_fn(|i| inv[i][0] * w[0] + inv[i][1] * w[1] + inv[i][2] * w[2]);
    std::array::from_fn(|i| std::array::from_fn(|j| p[i][j] * s[j]))
}

/// Inverse of a 3 × 3 matrix, `None` when singular.
pub(crate) fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    if det.abs() < 1e-300 || !det.is_finite() {
        return None;
    }
    // inverse = adjugate / det; adjugate[i][j] = cofactor[j][i].
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| c(j, i) / det)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rec709_d65_luminance_row() {
        let m = rgb_to_xyz([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], [0.3127, 0.3290]);
        let y = m[1];
        assert!(
            (y[0] - 0.2126).abs() < 1e-3
                && (y[1] - 0.7152).abs() < 1e-3
                && (y[2] - 0.0722).abs() < 1e-3,
            "{y:?}"
        );
        let inv = invert3(m).unwrap();
        for (i, row) in inv.iter().enumerate() {
            for (j, _) in m.iter().enumerate() {
                let v: f64 = (0..3).map(|k| row[k] * m[k][j]).sum();
                assert!((v - f64::from(u8::from(i == j))).abs() < 1e-12);
            }
        }
    }
}
