//! hdrkit's DNG files decoded by rawler (the decoder hdrkit reads RAW files with): the data, the
//! CFA, the levels, the colour matrix, the white balance and the exposure come back as written.
#![cfg(feature = "rawler")]

use hdrkit_raw::dng::{encode_dng, DngData, DngImage};
use hdrkit_raw::{Bayer, RawInfo};
use rawler::decoders::RawDecodeParams;
use rawler::imgop::xyz::Illuminant;
use rawler::rawsource::RawSource;
use rawler::RawImageData;

fn info() -> RawInfo {
    RawInfo {
        make: "hdrkit".into(),
        model: "virtual camera".into(),
        exposure_time_s: Some(1.0 / 125.0),
        f_number: Some(5.6),
        iso: Some(800.0),
        xyz_to_camera: Some([
            [0.8134, -0.2340, -0.0637],
            [-0.3994, 1.1672, 0.2603],
            [-0.0693, 0.1645, 0.6021],
        ]),
        capture_time_s: Some(1_798_000_000.25),
        as_shot_neutral: Some([0.4721, 1.0, 0.7395]),
    }
}

/// Decodes `bytes` with rawler and checks everything but the data, which it returns.
fn decode(bytes: &[u8], image: &DngImage<'_>) -> RawImageData {
    let src = RawSource::new_from_slice(bytes);
    let decoder = rawler::get_decoder(&src).expect("rawler recognises the DNG");
    let params = RawDecodeParams::default();
    let raw = decoder
        .raw_image(&src, &params, false)
        .expect("rawler decodes the DNG");
    assert_eq!(
        (raw.width, raw.height, raw.cpp),
        (image.width, image.height, 1)
    );
    assert_eq!(raw.camera.cfa.name, image.cfa.name());
    assert_eq!(raw.blacklevel.as_bayer_array(), image.black);
    assert_eq!(raw.whitelevel.0, [image.white as u32]);
    let info = image.info;
    if let Some(m) = info.xyz_to_camera {
        let got = &raw.color_matrix[&Illuminant::D65];
        assert_eq!(got.len(), 9);
        for (g, want) in got.iter().zip(m.iter().flatten()) {
            // Stored in 1/10 000ths.
            assert!(
                (f64::from(*g) - want).abs() <= 0.5e-4 + 1e-6,
                "{got:?} vs {m:?}"
            );
        }
    }
    if let Some(n) = info.as_shot_neutral {
        for (c, want) in raw.wb_coeffs[..3].iter().zip(n) {
            assert!(
                (f64::from(*c) * want - 1.0).abs() < 1e-6,
                "{:?}",
                raw.wb_coeffs
            );
        }
    }
    let meta = decoder
        .raw_metadata(&src, &params)
        .expect("rawler reads the metadata");
    assert_eq!(meta.make, info.make);
    assert_eq!(meta.model, info.model);
    let ratio =
        |r: Option<rawler::formats::tiff::Rational>| r.map(|r| f64::from(r.n) / f64::from(r.d));
    assert_eq!(ratio(meta.exif.exposure_time), info.exposure_time_s);
    assert_eq!(ratio(meta.exif.fnumber), info.f_number);
    assert_eq!(meta.exif.iso_speed_ratings.map(f64::from), info.iso);
    // The capture time, to the millisecond, through DateTimeOriginal and SubSecTimeOriginal.
    let when =
        meta.exif.date_time_original.as_deref().and_then(|t| {
            hdrkit_io::exif_time_seconds(t, meta.exif.sub_sec_time_original.as_deref())
        });
    assert_eq!(when, info.capture_time_s);
    raw.data
}

#[test]
fn rawler_reads_integer_dngs_as_written() {
    let info = info();
    let (w, h) = (34, 20);
    for (cfa, bits) in [
        (Bayer::RGGB, 14),
        (Bayer::BGGR, 12),
        (Bayer::GRBG, 16),
        (Bayer::GBRG, 10),
    ] {
        let white = ((1u32 << bits) - 1) as f32;
        let codes: Vec<u16> = (0..w * h)
            .map(|i| ((i * 7919) % (white as usize + 1)) as u16)
            .collect();
        let image = DngImage {
            width: w,
            height: h,
            data: DngData::U16(&codes),
            cfa,
            black: [64.0, 65.0, 66.0, 67.5],
            white,
            info: &info,
        };
        match decode(&encode_dng(&image).unwrap(), &image) {
            RawImageData::Integer(d) => assert_eq!(d, codes, "{}", cfa.name()),
            RawImageData::Float(_) => panic!("integer DNG decoded as floats"),
        }
    }
}

#[test]
fn rawler_reads_float_dngs_as_written() {
    let info = info();
    let (w, h) = (30, 16);
    // Normalised, with highlights above white and noise below black, as a merge writes.
    let v: Vec<f32> = (0..w * h)
        .map(|i| (i as f32 * 0.618_034).fract() * 3.0 - 0.02)
        .collect();
    let image = DngImage {
        width: w,
        height: h,
        data: DngData::F32(&v),
        cfa: Bayer::GBRG,
        black: [0.0; 4],
        white: 1.0,
        info: &info,
    };
    match decode(&encode_dng(&image).unwrap(), &image) {
        RawImageData::Float(d) => assert_eq!(d, v),
        RawImageData::Integer(_) => panic!("float DNG decoded as integers"),
    }
    // Code units and an unknown camera: nothing but the levels.
    let bare = RawInfo::default();
    let codes: Vec<f32> = v.iter().map(|x| 512.0 + x * 15871.0).collect();
    let image = DngImage {
        data: DngData::F32(&codes),
        black: [512.0; 4],
        white: 16383.0,
        info: &bare,
        ..image
    };
    match decode(&encode_dng(&image).unwrap(), &image) {
        RawImageData::Float(d) => assert_eq!(d, codes),
        RawImageData::Integer(_) => panic!("float DNG decoded as integers"),
    }
}
