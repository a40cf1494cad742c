//! Pictures for hdrkit: response-curve plots, a generic line plot, false-colour luminance maps,
//! radiance histograms and contact sheets, as `image::RgbImage`.
//!
//! - [`plot_response`]: inverse camera responses f⁻¹ per channel (R, G, B in their colours, or one
//!   grey line), on a log exposure axis, with optional dashed reference curves for comparison.
//! - [`plot_lines`]: any number of [`Series`] on linear or log axes, for histograms, error curves
//!   and the like.
//! - [`false_colour`]: luminance on a log scale through a [`ColourMap`] (viridis by default,
//!   turbo for blue-to-red figures), with a colour bar labelled in decades or stops; the range
//!   comes from robust percentiles (0.1 %/99.9 %) unless given; zero and NaN pixels are magenta;
//!   optional iso-luminance contours every n stops.
//! - [`radiance_histogram`]: log2 luminance in ¼-stop bins around the median (or a stated
//!   reference), with the percentiles and the dynamic range between them marked; the bins
//!   themselves from [`histogram_data`] (serialisable with the `serde` feature).
//! - [`contact_sheet`]: an exposure stack as labelled thumbnails ([`exposure_label`] writes
//!   `1/30 s`), downscaled by area averaging in linear light ([`box_resize`]), with the result
//!   beside them, larger.
//! - [`plot_heatmap`]: a labelled matrix of scores as coloured cells with the values printed,
//!   the best cell outlined and a colour bar (the exposure-pair study of seed 002 Fig. 4.6).
//! - [`dop_picture`], [`aop_picture`]: polarization maps as grey or a colour map (DoP) and a hue
//!   wheel weighted by the DoP (AoP), dark and clipped pixels marked from per-pixel flags.
//! - [`encode_png`]: the image as PNG bytes (the CLI writes files through hdrkit-io).
//!
//! # How it draws
//!
//! Plots are drawn by a small rasterizer in this crate (anti-aliased thick lines from exact
//! point-to-segment distances, dash patterns measured along the line) with a 5×7 bitmap font
//! (plus descenders) defined in this crate and scaled by whole pixels. This was chosen over
//! `plotters` with an embedded TrueType font: it needs no dependency beyond `image` (plotters, a
//! glyph rasterizer and a font crate would add a dozen crates and megabytes of font data to the
//! build), needs no system fonts, and gives bit-identical images on every platform, so plots can be
//! compared in tests. The price is pixel-style text, which stays crisp and legible at the sizes
//! plots are viewed at.
//!
//! ```
//! use hdrkit_core::Response;
//! use hdrkit_viz::{encode_png, plot_response, ResponsePlot};
//!
//! let r = Response::new(8, vec![(0..256).map(|z| (z as f64 / 128.0).powf(2.2)).collect()]).unwrap();
//! let img = plot_response(&[("gamma 2.2", &r)], &[], &ResponsePlot::default()).unwrap();
//! assert_eq!(img.dimensions(), (900, 600));
//! let png = encode_png(&img).unwrap();
//! assert_eq!(&png[1..4], b"PNG");
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod colormap;
mod contact;
mod error;
mod falsecolor;
mod font;
mod heatmap;
mod histogram;
mod plot;
mod polarization;
mod raster;
mod response;

pub use colormap::{cie_lightness, ColourMap};
pub use contact::{
    box_resize, contact_sheet, exposure_label, rgb8_of_codes, rgb8_of_unit, ContactOptions,
};
pub use error::{Result, VizError};
pub use falsecolor::{
    disparity_picture, disparity_scale, false_colour, false_colour_with_layout, BarTicks,
    FalseColourLayout, FalseColourOptions,
};
pub use heatmap::{plot_heatmap, HeatMap};
pub use histogram::{
    histogram_data, plot_histogram, radiance_histogram, HistogramOptions, HistogramY, Reference,
    StopHistogram,
};
/// The picture type every function here returns (re-exported so callers need not depend on
/// `image`).
pub use image::RgbImage;
pub use plot::{plot_lines, Axis, LegendPos, LineStyle, PlotOptions, Scale, Series};
pub use polarization::{
    aop_colour, aop_picture, dop_picture, hsv_to_rgb, AopPictureOptions, AopWeight,
    DopPictureOptions,
};
pub use raster::{Rgb, MAX_TITLE_CHARS};
pub use response::{channel_color, plot_response, response_plot_png, ResponsePlot};

/// Encodes `img` as a PNG (deterministic bytes for the same image).
pub fn encode_png(img: &image::RgbImage) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| VizError::Encode(e.to_string()))?;
    Ok(buf)
}
