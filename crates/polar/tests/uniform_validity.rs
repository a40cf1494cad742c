//! Validity on uniform mosaics at every code level, 8 to 16 bits, for every method and weighting,
//! on both paths (the fused mosaic kernel and the reference on angle planes): a unit whose four
//! codes are the top code is clipped high, one whose codes are all below the well-exposed band
//! is black, and every other unit is valid with the model's value — including bright codes above
//! the band (issue 17: uniform 250 at 8 bits was flagged black). The report's written range is
//! the file's.

use hdrkit_core::{CodeData, CodeImage, Response};
use hdrkit_polar::{
    reconstruct, reconstruct_mosaic, split_superpixel, HdrMethod, HdrParams, MosaicLayout,
    NoiseModel, Weighting, CLIPPED_HIGH, CLIPPED_LOW, VALID,
};

/// A mosaic of one row of 2×2 units, unit k uniform at `codes[k]`.
fn mosaic(bits: u8, codes: &[u32]) -> CodeImage {
    let w = 2 * codes.len();
    let mut values = vec![0u32; 2 * w];
    for (k, &z) in codes.iter().enumerate() {
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            values[y * w + 2 * k + x] = z;
        }
    }
    let data = if bits <= 8 {
        CodeData::U8(values.iter().map(|&z| z as u8).collect())
    } else {
        CodeData::U16(values.iter().map(|&z| z as u16).collect())
    };
    CodeImage::new(w, 2, 1, bits, data).unwrap()
}

/// The codes to try at `bits`: all of them at 8 bits, else ~500 spread over the range plus the
/// ends; codes within one of the band's floor are left to its rounding.
fn codes(bits: u8, floor: f64) -> Vec<u32> {
    let top = (1u32 << bits) - 1;
    let step = if bits <= 8 { 1 } else { top / 500 };
    let mut c: Vec<u32> = (0..=top).step_by(step as usize).collect();
    c.extend([1, top - 1, top]);
    c.sort();
    c.dedup();
    c.retain(|&z| (f64::from(z) - floor).abs() > 1.0);
    c
}

/// What a uniform unit of `z` must be flagged.
fn expected(z: u32, top: u32, floor: f64) -> u8 {
    if z == top {
        CLIPPED_HIGH
    } else if f64::from(z) < floor {
        CLIPPED_LOW
    } else {
        VALID
    }
}

/// Checks one reconstruction of the mosaic of `zs` (unit k = `zs[k]`).
fn check(what: &str, r: &hdrkit_polar::HdrResult, zs: &[u32], g: &[f64], top: u32, floor: f64) {
    for (k, &z) in zs.iter().enumerate() {
        let expect = expected(z, top, floor);
        let v = r.validity.data()[k];
        assert_eq!(
            v, expect,
            "{what}, code {z}: validity {v}, expected {expect}"
        );
        // The value written: the pair sum g(z) + g(z), per second of t0.
        let value = (2.0 * g[z as usize] / 0.01) as f32;
        let got = r.radiance.data()[k];
        assert!(
            (got - value).abs() <= 1e-5 * value.abs().max(1e-6),
            "{what}, code {z}: radiance {got}, expected {value}"
        );
    }
    let written: Vec<f32> = r.radiance.data().to_vec();
    let lo = written.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = written.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    assert_eq!(
        r.report.written_range,
        (f64::from(lo), f64::from(hi)),
        "{what}"
    );
}

#[test]
fn uniform_mosaics_are_classified_at_every_code() {
    let layout = MosaicLayout::default();
    let methods = [HdrMethod::Eq13, HdrMethod::Eq16, HdrMethod::Hybrid];
    let weightings = [
        Weighting::Seed,
        Weighting::Exposure,
        Weighting::NoiseOptimal(NoiseModel::default()),
    ];
    for bits in [8u8, 10, 12, 14, 16] {
        let top = (1u32 << bits) - 1;
        let response = Response::linear(bits, 1).unwrap();
        let g = &response.tables()[0];
        let defaults = HdrParams::default();
        let floor = defaults.well_exposed[0] * f64::from(top);
        let zs = codes(bits, floor);
        for &method in &methods {
            // Without the fill the units are independent: every code in one mosaic.
            for &weighting in &weightings {
                let params = HdrParams {
                    method,
                    weighting,
                    fill_polarization: None,
                    ..HdrParams::default()
                };
                let m = mosaic(bits, &zs);
                let what = format!("{bits} bits, {method:?}, {weighting:?}, no fill");
                let fused = reconstruct_mosaic(&m, &layout, 0.01, &response, &params).unwrap();
                check(&format!("fused, {what}"), &fused, &zs, g, top, floor);
                let planes = split_superpixel(&m, &layout).unwrap();
                let refr = reconstruct(&planes, 0.01, &response, &params).unwrap();
                check(&format!("reference, {what}"), &refr, &zs, g, top, floor);
            }
            // With the fill (the default) a unit borrows from its neighbours: one code per
            // mosaic, every 8th code.
            let params = HdrParams {
                method,
                ..HdrParams::default()
            };
            for &z in zs.iter().step_by(8).chain([top].iter()) {
                let m = mosaic(bits, &[z; 4]);
                let what = format!("{bits} bits, {method:?}, fill");
                let fused = reconstruct_mosaic(&m, &layout, 0.01, &response, &params).unwrap();
                check(&format!("fused, {what}"), &fused, &[z; 4], g, top, floor);
                let planes = split_superpixel(&m, &layout).unwrap();
                let refr = reconstruct(&planes, 0.01, &response, &params).unwrap();
                check(&format!("reference, {what}"), &refr, &[z; 4], g, top, floor);
            }
        }
    }
}
