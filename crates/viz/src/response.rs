//! Plots of inverse camera response curves.

use crate::error::{Result, VizError};
use crate::plot::{
    plot_lines_with_legend_order, Axis, LegendPos, LineStyle, PlotOptions, Scale, Series,
};
use crate::raster::Rgb;
use hdrkit_core::Response;
use image::RgbImage;

/// Line colour of channel `c` of a `channels`-channel response: red, green, blue for RGB (then a
/// few more distinct colours), near-black for a single channel.
pub fn channel_color(c: usize, channels: usize) -> Rgb {
    const RGB: [Rgb; 6] = [
        [214, 39, 40],
        [44, 160, 44],
        [31, 92, 200],
        [148, 103, 189],
        [255, 127, 14],
        [23, 190, 207],
    ];
    if channels == 1 {
        [40, 40, 40]
    } else {
        RGB[c % RGB.len()]
    }
}

/// `c` mixed with white: `amount` 0 keeps it, 1 is white.
fn lighten(c: Rgb, amount: f64) -> Rgb {
    c.map(|v| (f64::from(v) + (255.0 - f64::from(v)) * amount).round() as u8)
}

/// Options of [`plot_response`].
#[derive(Clone, Debug, PartialEq)]
pub struct ResponsePlot {
    /// Image width in pixels. Default: 900.
    pub width: u32,
    /// Image height in pixels. Default: 600.
    pub height: u32,
    /// Title. Default: "Camera response".
    pub title: String,
    /// Logarithmic exposure axis (the usual way to show f⁻¹). Default: true.
    pub log_y: bool,
    /// On a log axis, how many decades below the largest value are shown at most; smaller values
    /// (e.g. f⁻¹ of code 0) run off the bottom. Default: 6.
    pub max_decades: f64,
    /// Legend position. Default: automatic.
    pub legend: LegendPos,
}

impl Default for ResponsePlot {
    fn default() -> Self {
        ResponsePlot {
            width: 900,
            height: 600,
            title: "Camera response".into(),
            log_y: true,
            max_decades: 6.0,
            legend: LegendPos::Auto,
        }
    }
}

/// Plots inverse responses f⁻¹: code value on x (`0..levels − 1` of the first curve), relative
/// exposure on a log y axis, one line per channel in the channel's colour ([`channel_color`]).
///
/// `curves` are drawn solid (a second and third curve dash-dotted and dotted); `references`
/// (e.g. the true response of a simulated camera) are drawn dashed in lighter channel colours
/// underneath, grey when they have one channel. A curve of another bit depth is drawn over the
/// same normalised code range. Each `(label, response)` gets one legend entry.
pub fn plot_response(
    curves: &[(&str, &Response)],
    references: &[(&str, &Response)],
    opts: &ResponsePlot,
) -> Result<RgbImage> {
    let Some((_, first)) = curves.first().or(references.first()) else {
        return Err(VizError::Parameter("no response curve to plot".into()));
    };
    let top = (first.levels() - 1) as f64;
    let points = |r: &Response, c: usize| -> Vec<(f64, f64)> {
        let k = top / (r.levels() - 1) as f64;
        r.channel(c)
            .iter()
            .enumerate()
            .map(|(z, &v)| (z as f64 * k, v))
            .collect()
    };
    let main_channels = curves
        .first()
        .map_or(first.channels(), |(_, r)| r.channels());
    let mut series = Vec::new();
    for (label, r) in references {
        for c in 0..r.channels() {
            let color = if r.channels() == 1 && main_channels > 1 {
                [120, 120, 120]
            } else {
                lighten(channel_color(c, r.channels()), 0.4)
            };
            series.push(
                Series::new(*label, points(r, c), color)
                    .with_style(LineStyle::Dashed)
                    .with_width(2.0),
            );
        }
    }
    let n_refs = series.len();
    let styles = [LineStyle::Solid, LineStyle::DashDot, LineStyle::Dotted];
    for (i, (label, r)) in curves.iter().enumerate() {
        for c in 0..r.channels() {
            series.push(
                Series::new(*label, points(r, c), channel_color(c, r.channels()))
                    .with_style(styles[i % 3]),
            );
        }
    }
    let y_range = if opts.log_y {
        let values = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite() && *v > 0.0);
        let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let floor = hi * 10f64.powf(-opts.max_decades.max(0.5));
        if hi > 0.0 && lo < floor {
            Some((
                10f64.powf(floor.log10().floor()),
                10f64.powf(hi.log10().ceil()),
            ))
        } else {
            None
        }
    } else {
        None
    };
    let bits = first.bits();
    let po = PlotOptions {
        width: opts.width,
        height: opts.height,
        title: opts.title.clone(),
        x: Axis::new(format!("pixel value z ({bits}-bit code)"), Scale::Linear)
            .with_range(0.0, top),
        y: Axis {
            label: "relative exposure f⁻¹(z)".into(),
            scale: if opts.log_y {
                Scale::Log
            } else {
                Scale::Linear
            },
            range: y_range,
        },
        legend: opts.legend,
    };
    // Legend: the curves first, then the references.
    let order: Vec<usize> = (n_refs..series.len()).chain(0..n_refs).collect();
    plot_lines_with_legend_order(&series, &po, &order)
}

/// The plot the CLI writes next to a calibrated response: `response` labelled "estimated" and,
/// when given, `reference` labelled "reference", with the default [`ResponsePlot`], as PNG bytes.
pub fn response_plot_png(response: &Response, reference: Option<&Response>) -> Result<Vec<u8>> {
    let refs: Vec<(&str, &Response)> = reference.map(|r| ("reference", r)).into_iter().collect();
    let img = plot_response(&[("estimated", response)], &refs, &ResponsePlot::default())?;
    crate::encode_png(&img)
}
