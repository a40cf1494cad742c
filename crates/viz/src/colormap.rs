//! Colour maps for false-colour pictures, as piecewise-linear interpolation between published
//! anchor colours.

use crate::raster::Rgb;

/// A colour map from 0 (low) to 1 (high).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColourMap {
    /// Viridis (van der Walt & Smith, matplotlib 2015): perceptually uniform, lightness rising
    /// monotonically from dark violet to yellow, readable in greyscale and by colour-blind
    /// viewers. Built from its 11 published equally spaced colours (`#440154` … `#FDE725`);
    /// within 14 levels (mean 1.1) of OpenCV's 256-entry `COLORMAP_VIRIDIS`.
    #[default]
    Viridis,
    /// Turbo (Mikhail, Google 2019): a smooth rainbow from dark blue through green to dark red,
    /// the blue-to-red convention of many HDR papers' false-colour figures. Its lightness rises
    /// and then falls again, so it separates levels well but does not order them by brightness.
    /// Built from 15 equally spaced published colours (`#30123B` … `#7A0402`); within 10 levels
    /// (mean 2) of OpenCV's `COLORMAP_TURBO`.
    Turbo,
}

hdrkit_core::named_enum!(ColourMap, "colour map", { Viridis => "viridis", Turbo => "turbo" });

/// Viridis at 0, 0.1, …, 1.
const VIRIDIS: [Rgb; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// Turbo at 0, 1/14, …, 1.
const TURBO: [Rgb; 15] = [
    [0x30, 0x12, 0x3b],
    [0x41, 0x45, 0xab],
    [0x46, 0x75, 0xed],
    [0x39, 0xa2, 0xfc],
    [0x1b, 0xcf, 0xd4],
    [0x24, 0xec, 0xa6],
    [0x61, 0xfc, 0x6c],
    [0xa4, 0xfc, 0x3b],
    [0xd1, 0xe8, 0x34],
    [0xf3, 0xc6, 0x3a],
    [0xfe, 0x9b, 0x2d],
    [0xf3, 0x63, 0x15],
    [0xd9, 0x38, 0x06],
    [0xb1, 0x19, 0x01],
    [0x7a, 0x04, 0x02],
];

impl ColourMap {
    /// The anchor colours, equally spaced from 0 to 1.
    pub fn anchors(&self) -> &'static [Rgb] {
        match self {
            ColourMap::Viridis => &VIRIDIS,
            ColourMap::Turbo => &TURBO,
        }
    }

    /// The colour at `t` (clamped to [0, 1]; NaN is 0), interpolated linearly in the stored
    /// sRGB-encoded values between the two nearest anchors.
    ///
    /// ```
    /// use hdrkit_viz::ColourMap;
    /// assert_eq!(ColourMap::Viridis.at(0.0), [68, 1, 84]);
    /// assert_eq!(ColourMap::Viridis.at(1.0), [253, 231, 37]);
    /// ```
    pub fn at(&self, t: f64) -> Rgb {
        let a = self.anchors();
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let f = t * (a.len() - 1) as f64;
        let i = (f.floor() as usize).min(a.len() - 2);
        let u = f - i as f64;
        let (p, q) = (a[i], a[i + 1]);
        [0, 1, 2].map(|k| (f64::from(p[k]) + (f64::from(q[k]) - f64::from(p[k])) * u).round() as u8)
    }

    /// `n` (at least 2) colours equally spaced from 0 to 1: a lookup table for per-pixel use.
    pub fn table(&self, n: usize) -> Vec<Rgb> {
        let n = n.max(2);
        (0..n).map(|i| self.at(i as f64 / (n - 1) as f64)).collect()
    }
}

/// CIE 1976 lightness L* (0 black … 100 white) of an sRGB colour (D65 white, Rec. 709
/// luminance weights).
pub fn cie_lightness(c: Rgb) -> f64 {
    let lin = |v: u8| {
        let x = f64::from(v) / 255.0;
        if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        }
    };
    let [r, g, b] = hdrkit_core::REC709_F64;
    let y = r * lin(c[0]) + g * lin(c[1]) + b * lin(c[2]);
    // CIE's cube root with its linear segment below (6/29)^3.
    let f = if y > 216.0 / 24389.0 {
        y.cbrt()
    } else {
        y * 24389.0 / 27.0 / 116.0 + 16.0 / 116.0
    };
    116.0 * f - 16.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_the_published_colours() {
        assert_eq!(ColourMap::Viridis.at(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(ColourMap::Viridis.at(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(ColourMap::Viridis.at(0.5), [0x21, 0x91, 0x8c]);
        assert_eq!(ColourMap::Turbo.at(0.0), [0x30, 0x12, 0x3b]);
        assert_eq!(ColourMap::Turbo.at(1.0), [0x7a, 0x04, 0x02]);
        // Out of range and NaN clamp to the ends.
        assert_eq!(ColourMap::Viridis.at(-3.0), ColourMap::Viridis.at(0.0));
        assert_eq!(ColourMap::Viridis.at(7.0), ColourMap::Viridis.at(1.0));
        assert_eq!(ColourMap::Turbo.at(f64::NAN), ColourMap::Turbo.at(0.0));
    }

    #[test]
    fn viridis_lightness_rises_steadily() {
        let l: Vec<f64> = ColourMap::Viridis
            .table(256)
            .into_iter()
            .map(cie_lightness)
            .collect();
        // L* of the published end colours: 14.9 and 90.9 (the black-to-white span is 0..100).
        assert!(
            (l[0] - 14.9).abs() < 1.0 && (l[255] - 90.9).abs() < 1.0,
            "{} {}",
            l[0],
            l[255]
        );
        // Never falling by more than 8-bit rounding can (measured: 0.005 L*, far below a just
        // noticeable 0.5), rising over every 4 entries, and no step more than 2.5x the mean
        // step (perceptually even).
        let mean = (l[255] - l[0]) / 255.0;
        for (i, w) in l.windows(2).enumerate() {
            let d = w[1] - w[0];
            assert!(
                (-0.05..2.5 * mean).contains(&d),
                "step {i}: {d} (mean {mean})"
            );
        }
        for (i, w) in l.windows(5).enumerate() {
            assert!(w[4] - w[0] > mean, "entries {i}..{}: {w:?}", i + 4);
        }
    }

    #[test]
    fn turbo_goes_from_dark_blue_to_dark_red_through_bright_green() {
        let t = ColourMap::Turbo.table(256);
        let l: Vec<f64> = t.iter().copied().map(cie_lightness).collect();
        let (imax, lmax) =
            l.iter()
                .copied()
                .enumerate()
                .fold((0, 0.0), |a, (i, v)| if v > a.1 { (i, v) } else { a });
        assert!(l[0] < 25.0 && l[255] < 30.0 && lmax > 85.0, "{l:?}");
        assert!((80..160).contains(&imax), "brightest at {imax}");
        assert!(
            t[0][2] > t[0][0] && t[255][0] > 4 * t[255][2],
            "blue start, red end"
        );
        // No jumps between neighbouring entries.
        for w in t.windows(2) {
            let d = (0..3)
                .map(|k| (i32::from(w[0][k]) - i32::from(w[1][k])).abs())
                .max()
                .unwrap();
            assert!(d <= 10, "{w:?}");
        }
    }

    #[test]
    fn lightness_of_black_grey_white() {
        assert!(cie_lightness([0, 0, 0]).abs() < 1e-9);
        assert!((cie_lightness([255, 255, 255]) - 100.0).abs() < 1e-9);
        // sRGB 119 is close to L* 50.
        assert!((cie_lightness([119, 119, 119]) - 50.0).abs() < 0.5);
    }
}
