//! White balance and the camera → output colour space matrix, the dcraw / DNG way.
//!
//! A [`ColourTransform`] maps demosaiced camera RGB to an output space in two steps:
//!
//! 1. **White balance**: each channel times `white_balance`, the reciprocal of the scene's white
//!    in camera values (DNG `AsShotNeutral`) normalised so that green's multiplier is 1. Without
//!    an as-shot neutral, the white is the camera's response to D65 white through the colour
//!    matrix, `xyz_to_camera · XYZ_D65`.
//! 2. **Matrix**: for [`ColourSpace::LinearSrgb`], dcraw's `cam_rgb = xyz_to_camera ·
//!    M_xyz_from_srgb` with each row scaled to sum 1 (so camera white (1, 1, 1) is sRGB white),
//!    inverted. [`ColourSpace::Xyz`] is `M_xyz_from_srgb` times that; [`ColourSpace::Camera`]
//!    is the identity.
//!
//! **Scale contract**: the green channel's scale is never changed, and the white-balanced white
//! (1, 1, 1) maps to (1, 1, 1) in camera and linear sRGB and to D65 white with Y = 1 in XYZ. So
//! after developing, a neutral surface (one of the scene white's colour) has R = G = B = its green
//! raw signal (in XYZ, Y = that signal): the radiance scale of the CFA merge carries through.

use std::str::FromStr;

use hdrkit_core::Radiance;
use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{RawError, Result};
use crate::frame::RawInfo;

/// Linear sRGB (Rec. 709 primaries, D65) to CIE XYZ, IEC 61966-2-1 (the primaries' and D65's
/// chromaticities to 7 digits, as hdrkit-metrics' `SRGB_TO_XYZ`). Its rows sum to D65 white.
pub const XYZ_FROM_SRGB: [[f64; 3]; 3] = [
    [0.4124564, 0.3575761, 0.1804375],
    [0.2126729, 0.7151522, 0.0721750],
    [0.0193339, 0.1191920, 0.9503041],
];

/// The space a [`ColourTransform`] writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColourSpace {
    /// The camera's own channels, white balanced (the identity matrix): for files without a
    /// colour matrix, or for a colour pipeline of one's own.
    Camera,
    /// Scene-linear Rec. 709 / sRGB primaries, D65 white, no transfer curve.
    #[default]
    #[serde(rename = "srgb-linear")]
    LinearSrgb,
    /// CIE 1931 XYZ, D65 white (the white-balanced white is D65 with Y = green's signal).
    Xyz,
}

impl ColourSpace {
    /// Every space, in declaration order.
    pub const ALL: &'static [ColourSpace] = &[
        ColourSpace::Camera,
        ColourSpace::LinearSrgb,
        ColourSpace::Xyz,
    ];
    /// Every space's name, in declaration order.
    pub const NAMES: &'static [&'static str] = &["camera", "srgb-linear", "xyz"];

    /// "camera", "srgb-linear" or "xyz" (what `FromStr` reads and `Display` writes).
    pub fn name(self) -> &'static str {
        match self {
            ColourSpace::Camera => "camera",
            ColourSpace::LinearSrgb => "srgb-linear",
            ColourSpace::Xyz => "xyz",
        }
    }
}

impl std::fmt::Display for ColourSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ColourSpace {
    type Err = String;

    /// A name of [`ColourSpace::NAMES`] in any case; "linear-srgb" and "srgb" also read as
    /// [`ColourSpace::LinearSrgb`] (the output is always linear).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "camera" => Ok(ColourSpace::Camera),
            "srgb-linear" | "linear-srgb" | "srgb" => Ok(ColourSpace::LinearSrgb),
            "xyz" => Ok(ColourSpace::Xyz),
            _ => Err(format!(
                "unknown colour space '{s}' ({})",
                ColourSpace::NAMES.join(", ")
            )),
        }
    }
}

/// White balance and matrix from camera RGB to a [`ColourSpace`]: `out = matrix ·
/// (white_balance ⊙ camera)`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ColourTransform {
    /// The output space.
    pub space: ColourSpace,
    /// Per-channel multipliers (red, green, blue) applied first; green's is 1.
    pub white_balance: [f64; 3],
    /// The white-balanced camera RGB → output matrix (rows: output channels).
    pub matrix: [[f64; 3]; 3],
}

impl ColourTransform {
    /// The transform for a shot's metadata (see the module docs for the rules).
    ///
    /// Errors when `space` is not [`ColourSpace::Camera`] and the file has no colour matrix, when
    /// the as-shot neutral or the matrix's D65 neutral is not positive, or when the matrix cannot
    /// be inverted.
    pub fn new(info: &RawInfo, space: ColourSpace) -> Result<ColourTransform> {
        let camera = info.camera();
        if let Some(m) = &info.xyz_to_camera {
            if m.iter().flatten().any(|v| !v.is_finite()) {
                return Err(RawError::Parameter(format!(
                    "the colour matrix of {camera} has a non-finite entry: {m:?}"
                )));
            }
        }
        let white_balance = match (info.as_shot_neutral, &info.xyz_to_camera) {
            (Some(n), _) => multipliers(n).ok_or_else(|| {
                RawError::Parameter(format!(
                    "the as-shot neutral {n:?} of {camera} is not three positive numbers"
                ))
            })?,
            (None, Some(m)) => {
                let n = mul3(m, &XYZ_FROM_SRGB).map(|row| row.iter().sum::<f64>());
                multipliers(n).ok_or_else(|| {
                    RawError::Parameter(format!(
                        "the colour matrix of {camera} gives D65 white the camera values {n:?}, \
                         not three positive numbers: no white balance can be derived"
                    ))
                })?
            }
            (None, None) => [1.0; 3],
        };
        let matrix = match space {
            ColourSpace::Camera => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            ColourSpace::LinearSrgb | ColourSpace::Xyz => {
                let m = info.xyz_to_camera.as_ref().ok_or_else(|| {
                    RawError::Parameter(format!(
                        "{camera}: the file has no colour matrix (DNG ColorMatrix), so its colours \
                         cannot be converted to {space}; use the camera colour space"
                    ))
                })?;
                let srgb = srgb_from_camera(m, &camera)?;
                if space == ColourSpace::Xyz {
                    mul3(&XYZ_FROM_SRGB, &srgb)
                } else {
                    srgb
                }
            }
        };
        Ok(ColourTransform {
            space,
            white_balance,
            matrix,
        })
    }

    /// Converts a 3-channel camera RGB image in place (errors on any other channel count).
    pub fn apply(&self, rgb: &mut Radiance) -> Result<()> {
        if rgb.channels() != 3 {
            return Err(RawError::Parameter(format!(
                "the colour transform needs a 3-channel camera RGB image, not {} channel(s)",
                rgb.channels()
            )));
        }
        let m = self.fused();
        rgb.data_mut().par_chunks_mut(3 * 4096).for_each(|chunk| {
            for p in chunk.chunks_exact_mut(3) {
                let out = apply_fused(&m, [p[0], p[1], p[2]]);
                p.copy_from_slice(&out);
            }
        });
        Ok(())
    }

    /// Converts one camera RGB value (as [`ColourTransform::apply`] does each pixel).
    pub fn apply_pixel(&self, rgb: [f32; 3]) -> [f32; 3] {
        apply_fused(&self.fused(), rgb)
    }

    /// `matrix · diag(white_balance)`.
    fn fused(&self) -> [[f64; 3]; 3] {
        self.matrix
            .map(|row| [0, 1, 2].map(|j| row[j] * self.white_balance[j]))
    }
}

fn apply_fused(m: &[[f64; 3]; 3], rgb: [f32; 3]) -> [f32; 3] {
    let v = rgb.map(f64::from);
    m.map(|row| (row[0] * v[0] + row[1] * v[1] + row[2] * v[2]) as f32)
}

/// `1 / neutral`, normalised so that green's is 1; `None` unless all three are positive and finite.
fn multipliers(neutral: [f64; 3]) -> Option<[f64; 3]> {
    if neutral.iter().all(|v| v.is_finite() && *v > 0.0) {
        let wb = neutral.map(|v| neutral[1] / v);
        wb.iter().all(|v| v.is_finite()).then_some(wb)
    } else {
        None
    }
}

/// dcraw's `cam_rgb` (camera from sRGB, rows scaled to sum 1), inverted.
fn srgb_from_camera(xyz_to_camera: &[[f64; 3]; 3], camera: &str) -> Result<[[f64; 3]; 3]> {
    let mut cam_rgb = mul3(xyz_to_camera, &XYZ_FROM_SRGB);
    for row in cam_rgb.iter_mut() {
        let sum: f64 = row.iter().sum();
        if !(sum.is_finite() && sum > 0.0) {
            return Err(RawError::Parameter(format!(
                "the colour matrix of {camera} gives a camera channel a response of {sum} to \
                 white: it cannot be normalised"
            )));
        }
        row.iter_mut().for_each(|v| *v /= sum);
    }
    let out = inverse3(&cam_rgb).ok_or_else(|| {
        RawError::Parameter(format!(
            "the colour matrix of {camera} is (nearly) singular: camera RGB cannot be converted"
        ))
    })?;
    Ok(out)
}

fn to_matrix(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

/// The product `a · b` of 3×3 matrices.
pub fn mul3(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// The inverse of a 3×3 matrix; `None` when it is singular (its determinant below 1e-9 of its
/// largest entry cubed) or an entry of the inverse is not finite.
pub fn inverse3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let a = to_matrix(m);
    let scale = m.iter().flatten().fold(0f64, |s, v| s.max(v.abs()));
    let det = a.determinant();
    if !(det.is_finite() && det.abs() > 1e-9 * scale.powi(3)) {
        return None;
    }
    let inv = a.try_inverse()?;
    let out: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| inv[(i, j)]));
    out.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic camera: camera RGB from linear sRGB (green's row sums to 1).
    const CAMERA_FROM_SRGB: [[f64; 3]; 3] =
        [[0.55, 0.20, -0.02], [0.10, 0.85, 0.05], [0.00, 0.20, 0.45]];

    fn inverse(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let inv = to_matrix(m).try_inverse().unwrap();
        std::array::from_fn(|i| std::array::from_fn(|j| inv[(i, j)]))
    }

    fn apply_matrix(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        m.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
    }

    fn synthetic_info(with_neutral: bool) -> RawInfo {
        RawInfo {
            make: "Synthetic".into(),
            model: "Camera".into(),
            xyz_to_camera: Some(mul3(&CAMERA_FROM_SRGB, &inverse(&XYZ_FROM_SRGB))),
            as_shot_neutral: with_neutral.then(|| apply_matrix(&CAMERA_FROM_SRGB, [1.0; 3])),
            ..RawInfo::default()
        }
    }

    /// Deterministic values in [0, 1).
    fn randoms(n: usize) -> Vec<f64> {
        let mut s = 0x2545_F491_4F6C_DD1Du64;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    fn random_rgb(n: usize) -> Vec<[f64; 3]> {
        randoms(3 * n)
            .chunks_exact(3)
            .map(|c| [c[0] * 2.0, c[1] * 2.0, c[2] * 2.0])
            .collect()
    }

    fn camera_image(rgb: &[[f64; 3]]) -> Radiance {
        let data = rgb
            .iter()
            .flat_map(|p| apply_matrix(&CAMERA_FROM_SRGB, *p).map(|v| v as f32))
            .collect();
        Radiance::from_vec(rgb.len(), 1, 3, data).unwrap()
    }

    #[test]
    fn names_parse_and_print() {
        for &s in ColourSpace::ALL {
            assert_eq!(s.name().parse::<ColourSpace>(), Ok(s));
            assert_eq!(s.to_string(), s.name());
        }
        for alias in ["linear-srgb", "sRGB", " srgb-linear "] {
            assert_eq!(alias.parse::<ColourSpace>(), Ok(ColourSpace::LinearSrgb));
        }
        assert_eq!(ColourSpace::default(), ColourSpace::LinearSrgb);
        let err = "adobe".parse::<ColourSpace>().unwrap_err();
        assert!(err.contains("camera, srgb-linear, xyz"), "{err}");
    }

    #[test]
    fn camera_srgb_round_trips() {
        for with_neutral in [true, false] {
            let t = ColourTransform::new(&synthetic_info(with_neutral), ColourSpace::LinearSrgb)
                .unwrap();
            assert_eq!(t.white_balance[1], 1.0);
            let rgb = random_rgb(1000);
            let mut img = camera_image(&rgb);
            t.apply(&mut img).unwrap();
            for (p, want) in img.data().chunks_exact(3).zip(&rgb) {
                for c in 0..3 {
                    let d = (f64::from(p[c]) - want[c]).abs();
                    assert!(d < 1e-5, "{p:?} vs {want:?}");
                }
            }
        }
    }

    #[test]
    fn xyz_is_the_srgb_matrix_times_rgb() {
        let t = ColourTransform::new(&synthetic_info(true), ColourSpace::Xyz).unwrap();
        for rgb in random_rgb(200) {
            let cam = apply_matrix(&CAMERA_FROM_SRGB, rgb).map(|v| v as f32);
            let got = t.apply_pixel(cam);
            let want = apply_matrix(&XYZ_FROM_SRGB, rgb);
            for c in 0..3 {
                assert!(
                    (f64::from(got[c]) - want[c]).abs() < 1e-5,
                    "{got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn a_neutral_surface_keeps_its_green_signal() {
        // The scene white of an as-shot neutral far from D65 (tungsten-like): after white balance
        // and the matrix it is grey at its green raw value, in every space.
        let mut info = synthetic_info(true);
        let neutral = [0.9, 1.0, 0.35];
        info.as_shot_neutral = Some(neutral);
        for &space in ColourSpace::ALL {
            let t = ColourTransform::new(&info, space).unwrap();
            let g = 0.37;
            let out = t.apply_pixel(neutral.map(|v| (v * g) as f32));
            let want = match space {
                ColourSpace::Xyz => XYZ_FROM_SRGB.map(|r| r.iter().sum::<f64>() * g),
                _ => [g; 3],
            };
            for c in 0..3 {
                assert!(
                    (f64::from(out[c]) - want[c]).abs() < 1e-6,
                    "{space}: {out:?}"
                );
            }
        }
    }

    #[test]
    fn neutral_is_derived_from_the_matrix_when_absent() {
        let t = ColourTransform::new(&synthetic_info(false), ColourSpace::LinearSrgb).unwrap();
        // The camera's response to D65 (sRGB white) is the row sums of CAMERA_FROM_SRGB.
        let n = apply_matrix(&CAMERA_FROM_SRGB, [1.0; 3]);
        for c in 0..3 {
            assert!(
                (t.white_balance[c] - n[1] / n[c]).abs() < 1e-9,
                "{:?}",
                t.white_balance
            );
        }
        let with = ColourTransform::new(&synthetic_info(true), ColourSpace::LinearSrgb).unwrap();
        for c in 0..3 {
            assert!((t.white_balance[c] - with.white_balance[c]).abs() < 1e-9);
        }
    }

    #[test]
    fn camera_space_is_white_balance_only() {
        let info = RawInfo {
            as_shot_neutral: Some([0.5, 1.0, 0.8]),
            ..RawInfo::default()
        };
        let t = ColourTransform::new(&info, ColourSpace::Camera).unwrap();
        assert_eq!(t.white_balance, [2.0, 1.0, 1.25]);
        assert_eq!(t.apply_pixel([0.5, 0.25, 0.8]), [1.0, 0.25, 1.0]);
        let bare = ColourTransform::new(&RawInfo::default(), ColourSpace::Camera).unwrap();
        assert_eq!(bare.white_balance, [1.0; 3]);
        assert_eq!(bare.apply_pixel([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]);
    }

    #[test]
    fn errors_name_the_problem() {
        let mut info = RawInfo {
            make: "Acme".into(),
            model: "X1".into(),
            ..RawInfo::default()
        };
        for space in [ColourSpace::LinearSrgb, ColourSpace::Xyz] {
            let err = ColourTransform::new(&info, space).unwrap_err().to_string();
            assert!(
                err.contains("Acme X1")
                    && err.contains("no colour matrix")
                    && err.contains("camera"),
                "{err}"
            );
        }
        info.as_shot_neutral = Some([0.5, 0.0, 0.7]);
        let err = ColourTransform::new(&info, ColourSpace::Camera)
            .unwrap_err()
            .to_string();
        assert!(err.contains("as-shot neutral"), "{err}");

        info.as_shot_neutral = None;
        info.xyz_to_camera = Some([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.5, 0.1, 0.2]]);
        let err = ColourTransform::new(&info, ColourSpace::LinearSrgb)
            .unwrap_err()
            .to_string();
        assert!(err.contains("singular"), "{err}");

        let t = ColourTransform::new(&synthetic_info(true), ColourSpace::LinearSrgb).unwrap();
        let mut grey = Radiance::new(4, 2, 1);
        let err = t.apply(&mut grey).unwrap_err().to_string();
        assert!(err.contains("3-channel"), "{err}");
        // An empty image is fine.
        t.apply(&mut Radiance::new(0, 0, 3)).unwrap();
    }
}
