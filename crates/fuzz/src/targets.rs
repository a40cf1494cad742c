//! The fuzz targets: one per parser hdrkit owns or configures, each called through the public,
//! path-based entry point a user hits, with seeds made by hdrkit's own writers.

use std::path::Path;

use hdrkit_core::{CodeData, CodeImage, Radiance, Response};
use hdrkit_io::MosaicFormat;
use hdrkit_photometric::{Calibration, Encoding, Exposure, Fit, Model};
use hdrkit_video::{RawVideoInfo, RawVideoReader, RawVideoWriter};

use crate::mutate::InputKind;

/// What one execution of a target gives: `Ok` when the input parsed, else the error message.
pub type Outcome = Result<(), String>;

/// A fuzz target.
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// Name used on the command line and for the regressions folder.
    pub name: &'static str,
    /// What the target reads.
    pub about: &'static str,
    /// The mutations that suit its input.
    pub kind: InputKind,
    /// Extension of the file each execution writes (readers that dispatch on it see it).
    pub ext: &'static str,
    /// Bytes at the start of each input that are parameters for the call (the CLI's
    /// `--width/--height/--bits` of a headerless raw frame), not file content.
    pub params: usize,
    /// Generated seeds, written by hdrkit's writers into the given scratch folder and read back.
    pub seeds: fn(&Path) -> Vec<Vec<u8>>,
    /// Whether a real data file (by its path) is a seed for this target, and its seed bytes
    /// (`params` prepended where the target has them).
    pub real: fn(&Path) -> Option<Vec<u8>>,
    /// One execution: the path holds the input's file content, the slice its parameters.
    pub run: fn(&Path, &[u8]) -> Outcome,
}

/// Every target.
pub const TARGETS: &[Target] = &[
    Target {
        name: "rgbe",
        about: "Radiance .hdr: hdrkit_io::rgbe::read_hdr (flat, new- and old-style RLE, 8 orientations, XYZE)",
        kind: InputKind::TextHeader,
        ext: "hdr",
        params: 0,
        seeds: seeds_rgbe,
        real: |p| with_ext(p, &["hdr", "pic"]),
        run: |p, _| {
            hdrkit_io::rgbe::read_hdr(p).map(drop).map_err(msg)?;
            // The extension dispatcher on the same file.
            hdrkit_io::read_radiance(p).map(drop).map_err(msg)
        },
    },
    Target {
        name: "pfm",
        about: "PFM: hdrkit_io::pfm::read_pfm (grey and RGB, both byte orders)",
        kind: InputKind::TextHeader,
        ext: "pfm",
        params: 0,
        seeds: seeds_pfm,
        real: |p| with_ext(p, &["pfm"]),
        run: |p, _| hdrkit_io::pfm::read_pfm(p).map(drop).map_err(msg),
    },
    Target {
        name: "exr",
        about: "OpenEXR: hdrkit_io::openexr::read_exr (header checks, then the exr crate)",
        kind: InputKind::Binary,
        ext: "exr",
        params: 0,
        seeds: seeds_exr,
        real: |p| with_ext(p, &["exr"]),
        run: |p, _| hdrkit_io::openexr::read_exr(p).map(drop).map_err(msg),
    },
    Target {
        name: "tiff_float",
        about: "float TIFF: hdrkit_io::tiff_float::read_tiff_float",
        kind: InputKind::Binary,
        ext: "tif",
        params: 0,
        seeds: seeds_tiff_float,
        real: |p| with_ext(p, &["tif", "tiff"]),
        run: |p, _| hdrkit_io::tiff_float::read_tiff_float(p).map(drop).map_err(msg),
    },
    Target {
        name: "codes",
        about: "integer images: hdrkit_io::read_codes (PNG, TIFF, JPEG; 8/16-bit, grey/RGB/alpha)",
        kind: InputKind::Binary,
        ext: "png",
        params: 0,
        seeds: seeds_codes,
        real: |p| with_ext(p, &["png", "jpg", "jpeg", "tif", "tiff"]),
        run: |p, _| hdrkit_io::read_codes(p).map(drop).map_err(msg),
    },
    Target {
        name: "exif",
        about: "EXIF exposure: hdrkit_io::read_exif (JPEG APP1, TIFF IFDs)",
        kind: InputKind::Binary,
        ext: "jpg",
        params: 0,
        seeds: seeds_exif,
        real: |p| with_ext(p, &["jpg", "jpeg"]),
        run: |p, _| hdrkit_io::read_exif(p).map(drop).map_err(msg),
    },
    Target {
        name: "polar_raw",
        about: "headerless polarization mosaics: hdrkit_io::read_mosaic / read_raw with fuzzed \
                width, height, bits and byte order (18 parameter bytes)",
        kind: InputKind::Binary,
        ext: "raw",
        params: RAW_PARAMS,
        seeds: seeds_polar_raw,
        real: |p| {
            // The Xie et al. frames: 1224 × 1024, 8-bit.
            let bytes = with_ext(p, &["raw"])?;
            Some([raw_params(1224, 1024, 8, false), bytes].concat())
        },
        run: run_polar_raw,
    },
    Target {
        name: "polar_mosaic",
        about: "PNG/TIFF polarization mosaics: hdrkit_io::read_mosaic with a fuzzed declared \
                depth (1 parameter byte)",
        kind: InputKind::Binary,
        ext: "png",
        params: 1,
        seeds: seeds_polar_mosaic,
        real: |p| {
            let bytes = with_ext(p, &["png", "tif", "tiff"])?;
            Some([vec![0], bytes].concat())
        },
        run: run_polar_mosaic,
    },
    Target {
        name: "hkrv",
        about: "raw radiance video: hdrkit_video RawVideoReader::open + next_frame, read_raw_video",
        kind: InputKind::Binary,
        ext: "hkrv",
        params: 0,
        seeds: seeds_hkrv,
        real: |p| with_ext(p, &["hkrv"]),
        run: run_hkrv,
    },
    Target {
        name: "exposure_list",
        about: "exposure list files: hdrkit_io::read_exposure_list",
        kind: InputKind::Text,
        ext: "txt",
        params: 0,
        seeds: |_| text_seeds(EXPOSURE_LISTS),
        real: real_exposure_list,
        run: |p, _| hdrkit_io::read_exposure_list(p).map(drop).map_err(msg),
    },
    Target {
        name: "times",
        about: "exposure times: hdrkit_io::parse_times on the text, hdrkit_video::read_times_file \
                and TimesSpec::parse_cycle",
        kind: InputKind::Text,
        ext: "txt",
        params: 0,
        seeds: |_| text_seeds(TIMES),
        real: real_exposure_list,
        run: run_times,
    },
    Target {
        name: "response_csv",
        about: "inverse response CSV: hdrkit_io::read_response",
        kind: InputKind::Text,
        ext: "csv",
        params: 0,
        seeds: seeds_response,
        real: |p| {
            let name = p.to_string_lossy();
            let ok = name.contains("response") || name.contains("calibrate/");
            with_ext(p, &["csv"]).filter(|_| ok)
        },
        run: |p, _| hdrkit_io::read_response(p).map(drop).map_err(msg),
    },
    Target {
        name: "patches",
        about: "photometric patches CSV: hdrkit_photometric::read_patches",
        kind: InputKind::Text,
        ext: "csv",
        params: 0,
        seeds: |_| text_seeds(PATCHES),
        real: |_| None,
        run: |p, _| hdrkit_photometric::read_patches(p).map(drop).map_err(msg),
    },
    Target {
        name: "points",
        about: "photometric points CSV: hdrkit_photometric::read_points, then fit",
        kind: InputKind::Text,
        ext: "csv",
        params: 0,
        seeds: |_| text_seeds(POINTS),
        real: |_| None,
        run: |p, _| {
            let pts = hdrkit_photometric::read_points(p).map_err(msg)?;
            for m in [Model::Log, Model::Linear, Model::Gamma] {
                let _ = hdrkit_photometric::fit(m, &pts);
            }
            Ok(())
        },
    },
    Target {
        name: "calibration",
        about: "calibration JSON: Calibration::read, validate, encoding, response, fitted, \
                apply_codes",
        kind: InputKind::Text,
        ext: "json",
        params: 0,
        seeds: seeds_calibration,
        real: |p| with_ext(p, &["json"]),
        run: run_calibration,
    },
    Target {
        name: "specs",
        about: "command-line specs, one per line: Encoding, Exposure, Model, Curve, Scene, Weight, \
                BayerPattern, MosaicLayout, ItmMethod, HdrMethod, Weighting, FramesSpec",
        kind: InputKind::Text,
        ext: "txt",
        params: 0,
        seeds: |_| text_seeds(SPECS),
        real: |_| None,
        run: run_specs,
    },
];

/// The target called `name`.
pub fn find(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

fn msg(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The file's bytes when its extension is one of `exts` (any case).
fn with_ext(p: &Path, exts: &[&str]) -> Option<Vec<u8>> {
    let e = p.extension()?.to_str()?.to_ascii_lowercase();
    exts.contains(&e.as_str())
        .then(|| std::fs::read(p).ok())
        .flatten()
}

/// Exposure lists in the data sets (`list.txt`, `exposures.txt`, `*_list.txt`).
fn real_exposure_list(p: &Path) -> Option<Vec<u8>> {
    let name = p.file_name()?.to_str()?;
    (name.contains("list") || name.contains("exposures"))
        .then(|| with_ext(p, &["txt"]))
        .flatten()
}

fn text_seeds(texts: &[&str]) -> Vec<Vec<u8>> {
    texts.iter().map(|t| t.as_bytes().to_vec()).collect()
}

/// Writes with `write` into `dir/name` and returns the bytes, or nothing when the writer refused.
fn written(
    dir: &Path,
    name: &str,
    write: impl FnOnce(&Path) -> Result<(), String>,
) -> Option<Vec<u8>> {
    let p = dir.join(name);
    write(&p).ok()?;
    let b = std::fs::read(&p).ok();
    let _ = std::fs::remove_file(&p);
    b
}

/// A small image with varied, positive values (a ramp with a spread of magnitudes).
fn ramp(w: usize, h: usize, c: usize) -> Radiance {
    let data = (0..w * h * c)
        .map(|i| {
            let v = (i % 17) as f32 * 0.37 + 0.01;
            if i % 5 == 0 {
                v * 1e3
            } else {
                v
            }
        })
        .collect();
    Radiance::from_vec(w, h, c, data).expect("sizes agree")
}

fn seeds_rgbe(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let write = |img: Radiance| move |p: &Path| hdrkit_io::rgbe::write_hdr(p, &img).map_err(msg);
    // 7 wide: flat pixels; 9 and 40 wide: new-style RLE.
    let flat = written(dir, "a.hdr", write(ramp(7, 5, 3)));
    out.extend(written(dir, "b.hdr", write(ramp(9, 5, 3))));
    out.extend(written(dir, "c.hdr", write(ramp(9, 5, 1))));
    let mut runs = Radiance::new(40, 3, 3);
    for (i, v) in runs.data_mut().iter_mut().enumerate() {
        *v = ((i / 30) % 3) as f32;
    }
    out.extend(written(dir, "d.hdr", write(runs)));
    if let Some(flat) = flat {
        let text = String::from_utf8_lossy(&flat).into_owned();
        let split = text
            .find("-Y 5 +X 7\n")
            .expect("the writer's resolution line");
        let (head, pixels) = (&flat[..split], &flat[split + "-Y 5 +X 7\n".len()..]);
        // All eight orientations, and XYZE.
        for res in [
            "-Y 5 +X 7",
            "-Y 5 -X 7",
            "+Y 5 +X 7",
            "+Y 5 -X 7",
            "+X 5 -Y 7",
            "-X 5 -Y 7",
            "+X 5 +Y 7",
            "-X 5 +Y 7",
        ] {
            out.push([head, format!("{res}\n").as_bytes(), pixels].concat());
        }
        let xyze = String::from_utf8_lossy(head).replace("32-bit_rle_rgbe", "32-bit_rle_xyze");
        out.push([xyze.as_bytes(), b"-Y 5 +X 7\n", pixels].concat());
        // Old-style RLE: each row is its first pixel then `1 1 1 6` (repeat it 6 times); the
        // last row uses two consecutive repeat codes (2 + (0 << 8)... = 2, then 4 flat pixels).
        let mut old = [head, b"-Y 5 +X 7\n"].concat();
        for row in 0..5 {
            let p = &pixels[row * 28..row * 28 + 4];
            old.extend_from_slice(p);
            if row < 4 {
                old.extend_from_slice(&[1, 1, 1, 6]);
            } else {
                old.extend_from_slice(&[1, 1, 1, 2]);
                old.extend_from_slice(&pixels[row * 28 + 12..row * 28 + 28]);
            }
        }
        out.push(old);
        out.push(flat);
    }
    out
}

fn seeds_pfm(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, c) in [("a.pfm", 3), ("b.pfm", 1)] {
        out.extend(written(dir, name, |p| {
            hdrkit_io::pfm::write_pfm(p, &ramp(7, 5, c)).map_err(msg)
        }));
    }
    // Big-endian (positive scale), by hand.
    let img = ramp(7, 5, 3);
    let mut be = b"PF\n7 5\n1.0\n".to_vec();
    for row in (0..5).rev() {
        for v in &img.data()[row * 21..row * 21 + 21] {
            be.extend_from_slice(&v.to_be_bytes());
        }
    }
    out.push(be);
    out
}

fn seeds_exr(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, c, half) in [("a.exr", 3, true), ("b.exr", 3, false), ("c.exr", 1, false)] {
        out.extend(written(dir, name, |p| {
            hdrkit_io::openexr::write_exr(p, &ramp(7, 5, c), half).map_err(msg)
        }));
    }
    out
}

fn seeds_tiff_float(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, c) in [("a.tif", 3), ("b.tif", 1)] {
        out.extend(written(dir, name, |p| {
            hdrkit_io::tiff_float::write_tiff_float(p, &ramp(7, 5, c)).map_err(msg)
        }));
    }
    out
}

/// A 7 × 5 code image with `c` channels at `bits`.
fn codes(c: usize, bits: u8) -> CodeImage {
    let n = 7 * 5 * c;
    let max = (1u32 << bits) - 1;
    let v = |i: usize| ((i as u32 * 37) % (max + 1)) as u16;
    let data = if bits <= 8 {
        CodeData::U8((0..n).map(|i| v(i) as u8).collect())
    } else {
        CodeData::U16((0..n).map(v).collect())
    };
    CodeImage::new(7, 5, c, bits, data).expect("sizes agree")
}

/// A baseline JPEG of 7 × 5 RGB pixels.
fn jpeg() -> Vec<u8> {
    use image::ImageEncoder;
    let img = codes(3, 8);
    let CodeData::U8(px) = img.data() else {
        unreachable!("8-bit codes")
    };
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
        .write_image(px, 7, 5, image::ExtendedColorType::Rgb8)
        .expect("in-memory JPEG");
    out
}

/// A JPEG with an EXIF APP1 segment holding ExposureTime 1/60, FNumber 8 and ISO 200.
fn jpeg_with_exif() -> Vec<u8> {
    // TIFF structure, little-endian: IFD0 with one ExifIFD pointer, then the Exif IFD.
    let mut t = b"II*\0".to_vec();
    t.extend_from_slice(&8u32.to_le_bytes());
    let entry = |t: &mut Vec<u8>, tag: u16, ty: u16, count: u32, value: u32| {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&ty.to_le_bytes());
        t.extend_from_slice(&count.to_le_bytes());
        t.extend_from_slice(&value.to_le_bytes());
    };
    // IFD0 at 8: 1 entry (2 + 12 + 4 bytes) -> Exif IFD at 26.
    t.extend_from_slice(&1u16.to_le_bytes());
    entry(&mut t, 0x8769, 4, 1, 26);
    t.extend_from_slice(&0u32.to_le_bytes());
    // Exif IFD at 26: 3 entries (2 + 36 + 4 bytes) -> rationals at 68.
    t.extend_from_slice(&3u16.to_le_bytes());
    entry(&mut t, 0x829a, 5, 1, 68); // ExposureTime
    entry(&mut t, 0x829d, 5, 1, 76); // FNumber
    entry(&mut t, 0x8827, 3, 1, 200); // ISO
    t.extend_from_slice(&0u32.to_le_bytes());
    for (n, d) in [(1u32, 60u32), (8, 1)] {
        t.extend_from_slice(&n.to_le_bytes());
        t.extend_from_slice(&d.to_le_bytes());
    }
    let mut app1 = b"Exif\0\0".to_vec();
    app1.extend_from_slice(&t);
    let jpg = jpeg();
    let mut out = jpg[..2].to_vec(); // SOI
    out.extend_from_slice(&[0xff, 0xe1]);
    out.extend_from_slice(&((app1.len() + 2) as u16).to_be_bytes());
    out.extend_from_slice(&app1);
    out.extend_from_slice(&jpg[2..]);
    out
}

fn seeds_codes(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, c, bits) in [
        ("a.png", 3, 8),
        ("b.png", 1, 16),
        ("c.png", 1, 12),
        ("d.tif", 3, 8),
        ("e.tif", 3, 16),
        ("f.tif", 1, 8),
    ] {
        out.extend(written(dir, name, |p| {
            hdrkit_io::write_codes(p, &codes(c, bits)).map_err(msg)
        }));
    }
    // Grey + alpha and RGBA PNGs (alpha is dropped on reading).
    for (name, c) in [("g.png", 2), ("h.png", 4)] {
        let px: Vec<u8> = (0..7 * 5 * c).map(|i| (i * 29 % 256) as u8).collect();
        out.extend(written(dir, name, |p| {
            hdrkit_io::write_png8(p, 7, 5, c, &px).map_err(msg)
        }));
    }
    out.push(jpeg());
    out
}

fn seeds_exif(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = vec![jpeg_with_exif(), jpeg()];
    out.extend(written(dir, "a.tif", |p| {
        hdrkit_io::write_codes(p, &codes(3, 8)).map_err(msg)
    }));
    out
}

/// Parameter bytes of a `polar_raw` input: width and height (u64 LE), bits, big-endian flag.
const RAW_PARAMS: usize = 18;

fn raw_params(w: u64, h: u64, bits: u8, big_endian: bool) -> Vec<u8> {
    let mut p = w.to_le_bytes().to_vec();
    p.extend_from_slice(&h.to_le_bytes());
    p.push(bits);
    p.push(big_endian as u8);
    p
}

fn seeds_polar_raw(_dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (bits, be) in [
        (8u8, false),
        (12, false),
        (10, true),
        (16, false),
        (1, false),
    ] {
        let img = codes(1, bits);
        let mut bytes = raw_params(7, 5, bits, be);
        match img.data() {
            CodeData::U8(v) => bytes.extend_from_slice(v),
            CodeData::U16(v) => {
                for x in v {
                    bytes.extend_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() });
                }
            }
        }
        out.push(bytes);
    }
    out
}

fn run_polar_raw(path: &Path, params: &[u8]) -> Outcome {
    let u = |i: usize| u64::from_le_bytes(params[i..i + 8].try_into().expect("8 bytes")) as usize;
    let (w, h, bits, big_endian) = (u(0), u(8), params[16], params[17] & 1 == 1);
    let fmt = MosaicFormat {
        width: Some(w),
        height: Some(h),
        bits: Some(bits),
        big_endian,
    };
    let a = hdrkit_io::read_mosaic(path, &fmt).map(drop).map_err(msg);
    let b = if big_endian {
        hdrkit_io::read_raw_with(path, w, h, bits, true)
    } else {
        hdrkit_io::read_raw(path, w, h, bits)
    };
    a.and(b.map(drop).map_err(msg))
}

fn seeds_polar_mosaic(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, bits, declared) in [
        ("a.png", 8, 0u8),
        ("b.png", 12, 12),
        ("c.tif", 16, 0),
        ("d.tif", 10, 10),
    ] {
        out.extend(
            written(dir, name, |p| {
                hdrkit_io::write_codes(p, &codes(1, bits)).map_err(msg)
            })
            .map(|b| [vec![declared], b].concat()),
        );
    }
    out
}

fn run_polar_mosaic(path: &Path, params: &[u8]) -> Outcome {
    let fmt = MosaicFormat {
        width: None,
        height: None,
        bits: (params[0] != 0).then_some(params[0]),
        big_endian: false,
    };
    hdrkit_io::read_mosaic(path, &fmt).map(drop).map_err(msg)
}

fn seeds_hkrv(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, w, h, c, frames) in [
        ("a.hkrv", 7, 5, 3, 2),
        ("b.hkrv", 7, 5, 1, 3),
        ("c.hkrv", 1, 1, 16, 1),
    ] {
        out.extend(written(dir, name, |p| {
            let info = RawVideoInfo {
                width: w,
                height: h,
                channels: c,
                frames,
                exposures: 2,
                camera_id: 1,
            };
            let mut wr = RawVideoWriter::create(p, info).map_err(msg)?;
            for _ in 0..frames {
                wr.write_frame(&ramp(w as usize, h as usize, c as usize))
                    .map_err(msg)?;
            }
            wr.finish().map_err(msg)
        }));
    }
    out
}

fn run_hkrv(path: &Path, _: &[u8]) -> Outcome {
    let mut r = RawVideoReader::open(path).map_err(msg)?;
    let _ = (r.channels(), r.info());
    let streamed = loop {
        match r.next_frame() {
            Ok(Some(_)) => continue,
            Ok(None) => break Ok(()),
            Err(e) => break Err(msg(e)),
        }
    };
    // Once finished, the reader gives no more frames.
    if matches!(r.next_frame(), Ok(Some(_))) {
        return Err("a frame after the end".into());
    }
    let whole = hdrkit_video::read_raw_video(path).map(drop).map_err(msg);
    if streamed.is_ok() != whole.is_ok() {
        panic!("read_raw_video ({whole:?}) disagrees with the frame loop ({streamed:?})");
    }
    whole
}

const EXPOSURE_LISTS: &[&str] = &[
    "a.png 1/30\nb.png 0.1\n\"with space.png\" 2\n# comment\n\nc.png 1 / 4 # trailing\n",
    "memorial00.png 0.03125\nmemorial01.png 0.0625\r\nmemorial02.png 1e-3\n",
    "/abs/path/x.tif 2.5/100\n",
];

const TIMES: &[&str] = &[
    "1/30, 1/10, 0.5",
    "1/60\n1/30\n# comment\n\n0.25\n",
    "a.png 1/30\nb.png 0.1\n",
    "2.5/100,1e-3,4",
];

fn run_times(path: &Path, _: &[u8]) -> Outcome {
    let text = String::from_utf8_lossy(&std::fs::read(path).map_err(msg)?).into_owned();
    // A `--times` list or a times file: the input parses when either reader takes it.
    let list = hdrkit_io::parse_times(&text).map(drop).map_err(msg);
    let _ = hdrkit_video::TimesSpec::parse_cycle(&text);
    let file = hdrkit_video::read_times_file(path).map(drop).map_err(msg);
    match (list, file) {
        (Err(a), Err(b)) => Err(format!("{a} / {b}")),
        _ => Ok(()),
    }
}

fn seeds_response(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (name, bits, c) in [("a.csv", 8, 3), ("b.csv", 4, 1), ("c.csv", 2, 3)] {
        out.extend(written(dir, name, |p| {
            let r = Response::linear(bits, c).map_err(msg)?;
            hdrkit_io::write_response(p, &r).map_err(msg)
        }));
    }
    out
}

const PATCHES: &[&str] = &[
    "condition,x,y,w,h,luminance\n# a comment\nbright,0,0,2,2,100\ndim, 3, 1, 2, 3, 0.5\n\nbright,1,1,1,1,1e4\n",
    "Condition, X, Y, W, H, Luminance\nnd2,10,20,30,40,12.5\n",
];

const POINTS: &[&str] = &[
    "code,luminance\n10,0.5\n80,3\n160,20\n220,150\n250,900\n",
    "# measured\nCode, Luminance\n\n0.5,1e-3\n1023,4e4\n512,12\n",
];

fn seeds_calibration(dir: &Path) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut cals = Vec::new();
    for (enc, bits, channels) in [("linear:4", 4, 1), ("linear:4", 4, 3), ("linear:4", 4, 2)] {
        let e = Encoding::parse(enc).expect("a known encoding");
        let r = Response::linear(bits, channels).expect("a linear response");
        cals.push(Calibration::from_response(
            &e,
            Some(&r),
            12.5,
            (1.0, 900.0),
            6,
            0.02,
        ));
    }
    let e = Encoding::parse("mantissa-exponent:e4m12").expect("a known encoding");
    cals.push(Calibration::from_response(
        &e,
        None,
        3.0,
        (0.1, 1e5),
        4,
        0.1,
    ));
    let e = Encoding::parse("log10").expect("a known encoding");
    let fit = Fit {
        model: Model::Log,
        a: 80.0,
        b: 340.0,
        g: 1.0,
        luminance_range: (0.5, 900.0),
        points: 5,
        rms_code: 0.0,
        mean_relative_error: 0.01,
        max_relative_error: 0.02,
    };
    cals.push(Calibration::from_fit(&e, &fit));
    for (i, c) in cals.iter_mut().enumerate() {
        // A fixed creation time keeps the seeds, and so the runs, reproducible.
        c.created = "2026-01-01T00:00:00Z".into();
        out.extend(written(dir, &format!("{i}.json"), |p| {
            c.write(p).map_err(msg)
        }));
    }
    out
}

fn run_calibration(path: &Path, _: &[u8]) -> Outcome {
    let c = Calibration::read(path).map_err(msg)?;
    c.validate().map_err(msg)?;
    let enc = c.encoding().map_err(msg)?;
    let _ = c.response().map_err(msg)?;
    let _ = c.fitted();
    // Apply it to small images of the calibration's depth, 1 and 3 channels.
    let bits = enc.bits().clamp(1, 16);
    let max = enc.max_code().min((1 << bits) - 1);
    for ch in [1, 3] {
        let vals: Vec<u16> = (0..4 * ch)
            .map(|i| (max as usize * i / (4 * ch)) as u16)
            .collect();
        let data = if bits <= 8 {
            CodeData::U8(vals.iter().map(|&v| v as u8).collect())
        } else {
            CodeData::U16(vals)
        };
        if let Ok(codes) = CodeImage::new(2, 2, ch, bits, data) {
            let _ = c.apply_codes(&codes, 1.0);
        }
    }
    Ok(())
}

const SPECS: &[&str] = &[
    "linear12\nlinear:10\nmantissa-exponent\nmantissa-exponent:e4m12\nmantissa-exponent:m10e5\nlog10\nlog10:min=40\n",
    "t=1/30,N=8,iso=200,gain=2,nd=10\n1/60\nf=2.8,time=0.5\n",
    "log\nlinear\ngamma\nsrgb\ngamma:2.4\nfilmic:1.2\nsigmoid:4,0\nlog:12\npoly:0,1,0.5\n",
    "ramp\nwindow\nchart\nhat\ngaussian:0.3\nrobertson\n",
    "rggb\ncv:BG\n90,45,135,0\n90 45 / 135 0\nimx250mzr\n",
    "landis\nakyuz\neq13\nhybrid\nnoise-optimal\ntime\nframes/left_%04d.png\nframes/*.tif\n",
];

fn run_specs(path: &Path, _: &[u8]) -> Outcome {
    let text = String::from_utf8_lossy(&std::fs::read(path).map_err(msg)?).into_owned();
    let mut parsed = 0;
    for line in text.lines() {
        if let Ok(e) = Encoding::parse(line) {
            // A parsed encoding must decode every code it declares and build its response.
            let _ = e.decode(e.max_code());
            let _ = e.decode(0);
            let _ = e.response(1);
            parsed += 1;
        }
        if let Ok(x) = Exposure::parse(line) {
            let _ = x.relative();
            parsed += 1;
        }
        parsed += Model::parse(line).is_ok() as usize;
        if let Ok(c) = hdrkit_simulate::Curve::parse(line) {
            let _ = format!("{c:?}");
            parsed += 1;
        }
        parsed += hdrkit_simulate::Scene::parse(line).is_ok() as usize;
        parsed += hdrkit_core::Weight::parse(line).is_some() as usize;
        parsed += hdrkit_polar::BayerPattern::parse(line).is_ok() as usize;
        parsed += hdrkit_polar::MosaicLayout::parse(line).is_ok() as usize;
        parsed += hdrkit_polar::ItmMethod::parse(line).is_some() as usize;
        parsed += hdrkit_polar::HdrMethod::parse(line).is_some() as usize;
        parsed += hdrkit_polar::Weighting::parse(line).is_some() as usize;
        let _ = hdrkit_video::FramesSpec::parse(line);
    }
    if parsed == 0 {
        return Err("no spec parsed".into());
    }
    Ok(())
}
