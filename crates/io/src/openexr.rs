//! OpenEXR through the `exr` crate.
//!
//! Reading takes the first valid part (layer) and its largest resolution level; scan-line and
//! tiled files, mip- and rip-maps, and f16/f32/u32 channels are accepted. The data window is
//! returned (its offset inside the display window is not applied). Channels are chosen as:
//! 1. any of `R`, `G`, `B` present → 3 channels, a missing one filled with 0 (OpenEXR's RGBA
//!    interface does the same; alpha is dropped);
//! 2. else `Y` with `RY` and `BY` → luminance/chroma converted to RGB (`R = (RY + 1)·Y`,
//!    `B = (BY + 1)·Y`, `G = (Y − wr·R − wb·B)/wg` with the luminance weights of the file's
//!    `chromaticities`, Rec. 709 by default); OpenEXR writes such chroma subsampled 2 × 2, which
//!    the `exr` crate does not read, so those files are reported as unsupported;
//! 3. else `Y` alone → 1 channel;
//! 4. else a single channel of any name → 1 channel; anything else is unsupported.
//!
//! `u32` samples are converted to f32. No colour-space conversion is applied for the
//! `chromaticities` attribute. Values are returned as stored, NaN and ±∞ included.
//!
//! Writing stores `R`, `G`, `B` (3 channels) or `Y` (1 channel) as f32 or f16, ZIP-compressed
//! scan lines (lossless). f16 rounds to nearest; a finite value beyond f16's range (±65504) is
//! an error naming the first such pixel, rather than a silent ±∞ (non-finite values are stored as
//! they are).

use std::io::{BufReader, Cursor, Seek};
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels,
    ReadLayers, SmallVec, WritableImage,
};
use half::f16;
use hdrkit_core::Radiance;

use crate::atomic::write_atomic_with;
use crate::error::{no_panic, IoError, Result};

/// Reads an OpenEXR file (see the [module docs](self) for the channels accepted).
pub fn read_exr(path: &Path) -> Result<Radiance> {
    let mut file = crate::inputs::open(path).map_err(|e| IoError::io(path, e))?;
    no_panic(path, "OpenEXR", || {
        // The headers first: a data window's declared size is checked against the limits
        // before the decoder reserves memory for it.
        let meta = exr::meta::MetaData::read_from_buffered(BufReader::new(&mut file), false)
            .map_err(|e| exr_error(path, e))?;
        file.seek(std::io::SeekFrom::Start(0))
            .map_err(|e| IoError::io(path, e))?;
        for h in &meta.headers {
            let (w, hh) = (h.layer_size.x(), h.layer_size.y());
            hdrkit_core::limits::check_image(w, hh, h.channels.list.len(), 4, "the data window")
                .map_err(|e| IoError::decode(path, e.to_string()))?;
        }
        let img = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(BufReader::new(file))
            .map_err(|e| exr_error(path, e))?;
        let weights = luminance_weights(img.attributes.chromaticities.as_ref());
        let layer = img.layer_data;
        let (w, h) = (layer.size.x(), layer.size.y());
        let list = layer.channel_data.list;
        let names: Vec<String> = list.iter().map(|c| c.name.to_string()).collect();
        let find = |n: &str| names.iter().position(|m| m == n);
        let values = |i: usize| -> Result<Vec<f32>> {
            let v: Vec<f32> = match &list[i].sample_data {
                FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
                FlatSamples::F32(v) => v.clone(),
                FlatSamples::U32(v) => v.iter().map(|&x| x as f32).collect(),
            };
            if v.len() != w * h {
                return Err(IoError::unsupported(
                    path,
                    format!(
                        "unsupported: channel {} holds {} samples for a {w}x{h} image",
                        names[i],
                        v.len()
                    ),
                ));
            }
            Ok(v)
        };
        let (r, g, b) = (find("R"), find("G"), find("B"));
        let channels: Vec<Vec<f32>> = if r.is_some() || g.is_some() || b.is_some() {
            let zero = || vec![0f32; w * h];
            vec![
                r.map(values).transpose()?.unwrap_or_else(zero),
                g.map(values).transpose()?.unwrap_or_else(zero),
                b.map(values).transpose()?.unwrap_or_else(zero),
            ]
        } else if let Some(y) = find("Y") {
            match (find("RY"), find("BY")) {
                (Some(ry), Some(by)) => {
                    let (y, ry, by) = (values(y)?, values(ry)?, values(by)?);
                    let mut rgb = [vec![0f32; w * h], vec![0f32; w * h], vec![0f32; w * h]];
                    for i in 0..w * h {
                        let p = yca_to_rgb(y[i], ry[i], by[i], weights);
                        for c in 0..3 {
                            rgb[c][i] = p[c];
                        }
                    }
                    rgb.into()
                }
                _ => vec![values(y)?],
            }
        } else if list.len() == 1 {
            vec![values(0)?]
        } else {
            return Err(IoError::unsupported(
                path,
                format!("unsupported EXR channel set {names:?} (expected R/G/B, Y, Y/RY/BY or a single channel)"),
            ));
        };
        let c = channels.len();
        let mut data = vec![0f32; w * h * c];
        for (k, ch) in channels.iter().enumerate() {
            for (d, &v) in data.iter_mut().skip(k).step_by(c).zip(ch) {
                *d = v;
            }
        }
        Radiance::from_vec(w, h, c, data).map_err(|e| IoError::decode(path, e.to_string()))
    })
}

fn exr_error(path: &Path, e: exr::error::Error) -> IoError {
    use exr::error::Error as E;
    match e {
        E::NotSupported(m) => {
            let hint = if m.contains("subsampling") {
                " (luminance/chroma Y/RY/BY images store subsampled chroma)"
            } else {
                ""
            };
            IoError::unsupported(path, format!("unsupported OpenEXR feature: {m}{hint}"))
        }
        E::Invalid(m) => IoError::decode(path, format!("invalid OpenEXR file: {m}")),
        E::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::decode(path, "the file is truncated")
        }
        E::Io(io) => IoError::decode(path, io.to_string()),
        E::Aborted => IoError::decode(path, "reading was aborted"),
    }
}

/// The luminance weights (wr, wg, wb) of RGB primaries given by an EXR `chromaticities`
/// attribute (Rec. 709 primaries with a D65 white when absent).
fn luminance_weights(c: Option<&exr::meta::attribute::Chromaticities>) -> [f32; 3] {
    let xy = |v: exr::math::Vec2<f32>| [f64::from(v.x()), f64::from(v.y())];
    let (prim, white) = match c {
        Some(c) => ([xy(c.red), xy(c.green), xy(c.blue)], xy(c.white)),
        None => ([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]], [0.3127, 0.3290]),
    };
    let m = crate::color::rgb_to_xyz(prim, white);
    let s = m[1][0] + m[1][1] + m[1][2];
    if !(s.is_finite() && s > 0.0 && m[1][1] > 0.0) {
        return hdrkit_core::REC709;
    }
    m[1].map(|v| (v / s) as f32)
}

/// OpenEXR's luminance/chroma → RGB: RY = (R − Y)/Y, BY = (B − Y)/Y, both 0 for grey.
fn yca_to_rgb(y: f32, ry: f32, by: f32, w: [f32; 3]) -> [f32; 3] {
    if ry == 0.0 && by == 0.0 {
        return [y; 3];
    }
    let r = (ry + 1.0) * y;
    let b = (by + 1.0) * y;
    let g = (y - r * w[0] - b * w[2]) / w[1];
    [r, g, b]
}

/// Writes a 1-channel (`Y`) or 3-channel (`R`, `G`, `B`) image as OpenEXR, f16 when `half`,
/// else f32, atomically.
pub fn write_exr(path: &Path, img: &Radiance, half: bool) -> Result<()> {
    let (w, h, c) = (img.width(), img.height(), img.channels());
    let names: &[&str] = match c {
        3 => &["R", "G", "B"],
        1 => &["Y"],
        _ => {
            return Err(IoError::encode(
                path,
                format!("EXR output holds 1 (Y) or 3 (RGB) channels, not {c}"),
            ))
        }
    };
    if w == 0 || h == 0 {
        return Err(IoError::encode(
            path,
            format!("cannot store a {w}x{h} image"),
        ));
    }
    if half {
        if let Some(i) = img
            .data()
            .iter()
            .position(|v| v.is_finite() && v.abs() > f16::MAX.to_f32())
        {
            let p = i / c;
            return Err(IoError::encode(
                path,
                format!(
                    "value {} at pixel ({}, {}) exceeds half precision's largest, 65504: write \
                     32-bit floats (without --half) or scale the map",
                    img.data()[i],
                    p % w,
                    p / w
                ),
            ));
        }
    }
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let it = img.data().iter().skip(k).step_by(c).copied();
            let samples = if half {
                FlatSamples::F16(it.map(f16::from_f32).collect())
            } else {
                FlatSamples::F32(it.collect())
            };
            AnyChannel::new(*name, samples)
        })
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let image = Image::from_layer(layer);
    let mut cur = Cursor::new(Vec::new());
    no_panic(path, "OpenEXR", || {
        image
            .write()
            .to_buffered(&mut cur)
            .map_err(|e| IoError::encode(path, e.to_string()))
    })?;
    let bytes = cur.into_inner();
    write_atomic_with(path, |out| {
        out.write_all(&bytes).map_err(|e| IoError::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yca_inverts_openexr_forward_transform() {
        let wts = luminance_weights(None);
        for rgb in [[0.2f32, 0.5, 0.9], [3.0, 1.0, 0.1], [0.4, 0.4, 0.4]] {
            let y = wts[0] * rgb[0] + wts[1] * rgb[1] + wts[2] * rgb[2];
            let (ry, by) = ((rgb[0] - y) / y, (rgb[2] - y) / y);
            let back = yca_to_rgb(y, ry, by, wts);
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() < 1e-5, "{rgb:?} -> {back:?}");
            }
        }
        assert_eq!(yca_to_rgb(2.0, 0.0, 0.0, wts), [2.0; 3]);
    }
}
