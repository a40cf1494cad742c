//! Camera code images: PNG, TIFF and JPEG in, PNG and TIFF out.

use std::io::Cursor;
use std::path::Path;

use hdrkit_core::{CodeData, CodeImage};
use image::{DynamicImage, ImageDecoder, ImageEncoder, ImageError};

use crate::atomic::write_atomic_with;
use crate::error::{no_panic, IoError, Result};
use crate::ext_lower;

/// Reads an 8- or 16-bit PNG, TIFF or JPEG (format found from the file's content) as camera codes.
///
/// Grey, grey+alpha, RGB and RGBA are accepted; alpha is dropped, giving 1 or 3 channels.
/// `bits` is the container depth, 8 or 16 (PNG `sBIT` is not consulted). Palette and low-depth PNGs
/// are expanded to 8 bits. Floating-point images are [`IoError::Unsupported`] here (read them with
/// [`crate::read_radiance`]). Corrupt or truncated files give [`IoError::Decode`]; the decoders
/// never panic through this call.
pub fn read_codes(path: &Path) -> Result<CodeImage> {
    let bytes = crate::inputs::read(path).map_err(|e| IoError::io(path, e))?;
    let mut reader = image::ImageReader::new(Cursor::new(&bytes[..]))
        .with_guessed_format()
        .map_err(|e| IoError::io(path, e))?;
    // The decoders check the declared size against the limits before allocating.
    let limits = hdrkit_core::limits::Limits::current();
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_alloc = Some(limits.max_bytes);
    reader.limits(decoder_limits);
    if reader.format().is_none() {
        return Err(IoError::unsupported(
            path,
            "unsupported or unrecognised image format (expected PNG, TIFF or JPEG)",
        ));
    }
    if reader.format() == Some(image::ImageFormat::Jpeg) {
        check_jpeg_complete(path, &bytes)?;
    }
    let img = no_panic(path, "image", || {
        let decoder = reader.into_decoder().map_err(|e| image_error(path, e))?;
        // Codes become f32 values in every stage: the declared size is checked as such.
        let (w, h) = decoder.dimensions();
        let channels = if decoder.color_type().has_color() {
            3
        } else {
            1
        };
        hdrkit_core::limits::check_image(w as usize, h as usize, channels, 4, "the image")
            .map_err(|e| IoError::decode(path, e.to_string()))?;
        DynamicImage::from_decoder(decoder).map_err(|e| image_error(path, e))
    })?;
    dynamic_to_codes(path, img)
}

/// The width and height of a PNG, TIFF or JPEG, read from its header (no pixels decoded).
pub fn image_dimensions(path: &Path) -> Result<(usize, usize)> {
    let file = crate::inputs::open(path).map_err(|e| IoError::io(path, e))?;
    let reader = image::ImageReader::new(std::io::BufReader::new(file))
        .with_guessed_format()
        .map_err(|e| IoError::io(path, e))?;
    if reader.format().is_none() {
        return Err(IoError::unsupported(
            path,
            "unsupported or unrecognised image format (expected PNG, TIFF or JPEG)",
        ));
    }
    let (w, h) = no_panic(path, "image", || {
        reader.into_dimensions().map_err(|e| image_error(path, e))
    })?;
    Ok((w as usize, h as usize))
}

/// A JPEG's last scan must be followed by its end-of-image marker. The decoder fills a cut-off
/// scan with grey and reports success, which would merge made-up pixels; inside entropy-coded
/// data 0xFF is always stuffed, so an `FF D9` after the last start-of-scan (`FF DA`) can only be
/// the real end.
fn check_jpeg_complete(path: &Path, bytes: &[u8]) -> Result<()> {
    let last_scan = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    let complete = last_scan.is_some_and(|s| bytes[s + 2..].windows(2).any(|w| w == [0xFF, 0xD9]));
    if complete {
        Ok(())
    } else {
        Err(IoError::decode(
            path,
            "the JPEG is truncated: its image data ends before the end-of-image marker",
        ))
    }
}

fn image_error(path: &Path, e: ImageError) -> IoError {
    match e {
        ImageError::Unsupported(u) => IoError::unsupported(path, u.to_string()),
        ImageError::Limits(l) => IoError::decode(
            path,
            format!(
                "{l}: the image would need more than the memory limit of {} MiB (raise it with \
                 --max-memory or HDRKIT_MAX_BYTES)",
                hdrkit_core::limits::Limits::current().max_bytes >> 20
            ),
        ),
        ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::decode(path, "the file is truncated")
        }
        other => IoError::decode(path, other.to_string()),
    }
}

/// Keeps the first `keep` of every `stride` values.
fn drop_alpha<T: Copy>(v: Vec<T>, stride: usize, keep: usize) -> Vec<T> {
    v.chunks_exact(stride)
        .flat_map(|p| p[..keep].iter().copied())
        .collect()
}

fn dynamic_to_codes(path: &Path, img: DynamicImage) -> Result<CodeImage> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let r = match img {
        DynamicImage::ImageLuma8(b) => CodeImage::new(w, h, 1, 8, CodeData::U8(b.into_raw())),
        DynamicImage::ImageLumaA8(b) => {
            CodeImage::new(w, h, 1, 8, CodeData::U8(drop_alpha(b.into_raw(), 2, 1)))
        }
        DynamicImage::ImageRgb8(b) => CodeImage::new(w, h, 3, 8, CodeData::U8(b.into_raw())),
        DynamicImage::ImageRgba8(b) => {
            CodeImage::new(w, h, 3, 8, CodeData::U8(drop_alpha(b.into_raw(), 4, 3)))
        }
        DynamicImage::ImageLuma16(b) => CodeImage::new(w, h, 1, 16, CodeData::U16(b.into_raw())),
        DynamicImage::ImageLumaA16(b) => {
            CodeImage::new(w, h, 1, 16, CodeData::U16(drop_alpha(b.into_raw(), 2, 1)))
        }
        DynamicImage::ImageRgb16(b) => CodeImage::new(w, h, 3, 16, CodeData::U16(b.into_raw())),
        DynamicImage::ImageRgba16(b) => {
            CodeImage::new(w, h, 3, 16, CodeData::U16(drop_alpha(b.into_raw(), 4, 3)))
        }
        DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_) => {
            return Err(IoError::unsupported(
                path,
                "floating-point image as camera codes is unsupported (read it as radiance)",
            ))
        }
        other => {
            return Err(IoError::unsupported(
                path,
                format!("unsupported pixel layout {:?}", other.color()),
            ))
        }
    };
    r.map_err(|e| IoError::decode(path, e.to_string()))
}

/// Writes interleaved 8-bit pixels (1 grey, 2 grey+alpha, 3 RGB or 4 RGBA channels) as a PNG,
/// atomically (see [`crate::write_atomic`]). The name must end in `.png`, so that no file carries
/// an extension that lies about its format.
pub fn write_png8(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    data: &[u8],
) -> Result<()> {
    if ext_lower(path) != "png" {
        return Err(IoError::unsupported(
            path,
            "unsupported: this output is written as PNG; name it .png",
        ));
    }
    let ct = match channels {
        1 => image::ExtendedColorType::L8,
        2 => image::ExtendedColorType::La8,
        3 => image::ExtendedColorType::Rgb8,
        4 => image::ExtendedColorType::Rgba8,
        c => {
            return Err(IoError::encode(
                path,
                format!("PNG holds 1 to 4 channels, not {c}"),
            ))
        }
    };
    png_write(path, width, height, ct, channels, data)
}

fn png_write(
    path: &Path,
    width: usize,
    height: usize,
    ct: image::ExtendedColorType,
    channels: usize,
    bytes: &[u8],
) -> Result<()> {
    let bytes_per_value = if ct.bits_per_pixel() as usize / channels > 8 {
        2
    } else {
        1
    };
    if bytes.len() != width * height * channels * bytes_per_value {
        return Err(IoError::encode(
            path,
            format!(
                "{} bytes given for a {width}x{height}x{channels} image",
                bytes.len() / bytes_per_value
            ),
        ));
    }
    let (w, h) = dims_u32(path, width, height)?;
    write_atomic_with(path, |out| {
        let enc = image::codecs::png::PngEncoder::new_with_quality(
            out,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Adaptive,
        );
        enc.write_image(bytes, w, h, ct).map_err(|e| match e {
            ImageError::IoError(io) => IoError::io(path, io),
            other => IoError::encode(path, other.to_string()),
        })
    })
}

pub(crate) fn dims_u32(path: &Path, width: usize, height: usize) -> Result<(u32, u32)> {
    match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(IoError::encode(
            path,
            format!("cannot store a {width}x{height} image"),
        )),
    }
}

/// Writes camera codes as PNG (`.png`) or TIFF (`.tif`/`.tiff`), chosen by extension, atomically.
///
/// Codes are stored as they are: in 8-bit samples when `bits <= 8`, else in 16-bit samples (a
/// 12-bit image keeps values `0..4096`, it is not rescaled). PNG takes 1 to 4 channels, TIFF 1, 3
/// or 4. Other extensions are [`IoError::Unsupported`].
pub fn write_codes(path: &Path, img: &CodeImage) -> Result<()> {
    let ext = ext_lower(path);
    let (w, h, c) = (img.width(), img.height(), img.channels());
    let wide = img.bits() > 8;
    match ext.as_str() {
        "png" => {
            use image::ExtendedColorType as E;
            let ct = match (c, wide) {
                (1, false) => E::L8,
                (2, false) => E::La8,
                (3, false) => E::Rgb8,
                (4, false) => E::Rgba8,
                (1, true) => E::L16,
                (2, true) => E::La16,
                (3, true) => E::Rgb16,
                (4, true) => E::Rgba16,
                _ => {
                    return Err(IoError::encode(
                        path,
                        format!("PNG holds 1 to 4 channels, not {c}"),
                    ))
                }
            };
            if wide {
                let bytes: Vec<u8> = (0..img.data().len())
                    .flat_map(|i| img.data().get(i).to_ne_bytes())
                    .collect();
                png_write(path, w, h, ct, c, &bytes)
            } else {
                let bytes: Vec<u8> = match img.data() {
                    CodeData::U8(v) => v.clone(),
                    // bits <= 8 in 16-bit storage: every value fits in a byte.
                    CodeData::U16(v) => v.iter().map(|&x| x as u8).collect(),
                };
                png_write(path, w, h, ct, c, &bytes)
            }
        }
        "tif" | "tiff" => {
            let bytes = encode_tiff_codes(path, img)?;
            write_atomic_with(path, |out| {
                out.write_all(&bytes).map_err(|e| IoError::io(path, e))
            })
        }
        _ => Err(IoError::unsupported(
            path,
            format!("unsupported output format {ext:?} for camera codes (use .png, .tif or .tiff)"),
        )),
    }
}

fn encode_tiff_codes(path: &Path, img: &CodeImage) -> Result<Vec<u8>> {
    use tiff::encoder::{colortype, TiffEncoder};
    let (w, h) = dims_u32(path, img.width(), img.height())?;
    let mut cur = Cursor::new(Vec::new());
    let err = |e: tiff::TiffError| IoError::encode(path, e.to_string());
    let mut enc = TiffEncoder::new(&mut cur).map_err(err)?;
    let c = img.channels();
    if img.bits() > 8 {
        let v: Vec<u16> = (0..img.data().len()).map(|i| img.data().get(i)).collect();
        match c {
            1 => enc.write_image::<colortype::Gray16>(w, h, &v),
            3 => enc.write_image::<colortype::RGB16>(w, h, &v),
            4 => enc.write_image::<colortype::RGBA16>(w, h, &v),
            _ => {
                return Err(IoError::encode(
                    path,
                    format!("TIFF output holds 1, 3 or 4 channels, not {c}"),
                ))
            }
        }
    } else {
        let v: Vec<u8> = (0..img.data().len())
            .map(|i| img.data().get(i) as u8)
            .collect();
        match c {
            1 => enc.write_image::<colortype::Gray8>(w, h, &v),
            3 => enc.write_image::<colortype::RGB8>(w, h, &v),
            4 => enc.write_image::<colortype::RGBA8>(w, h, &v),
            _ => {
                return Err(IoError::encode(
                    path,
                    format!("TIFF output holds 1, 3 or 4 channels, not {c}"),
                ))
            }
        }
    }
    .map_err(err)?;
    Ok(cur.into_inner())
}
