//! Histograms of radiance in stops (log2 luminance), as data and as a plot.

use crate::error::{Result, VizError};
use crate::plot::{plot_lines, Axis, LegendPos, LineStyle, PlotOptions, Scale, Series};
use crate::response::channel_color;
use hdrkit_core::stats::{dynamic_range, percentile};
use hdrkit_core::Radiance;
use image::RgbImage;
use rayon::prelude::*;
use std::fmt::Write;

/// The luminance at 0 stops on the histogram's axis.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Reference {
    /// The median of the positive finite luminances (a scene's "middle", whatever its scale).
    #[default]
    Median,
    /// A fixed luminance, e.g. 1.0 so the axis reads log2 of the stored value.
    Value(f64),
}

/// What the histogram's vertical axis counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HistogramY {
    /// Fraction of all pixels (zeros and non-finite included in the denominator).
    #[default]
    Fraction,
    /// Pixel counts.
    Count,
}

/// Options of [`histogram_data`] and [`radiance_histogram`].
#[derive(Clone, Debug, PartialEq)]
pub struct HistogramOptions {
    /// Bins per stop (1..=64); bins are centred on multiples of `1/bins_per_stop` stops from the
    /// reference, so values exactly whole stops apart land in bin centres. Default: 4 (¼ stop).
    pub bins_per_stop: u32,
    /// Luminance at 0 stops. Default: the median.
    pub reference: Reference,
    /// Also histogram R, G and B (3-channel images). Default: false.
    pub per_channel: bool,
    /// Vertical axis quantity. Default: fraction of pixels.
    pub y: HistogramY,
    /// Logarithmic vertical axis (shows sparse highlight bins). Default: false.
    pub log_y: bool,
    /// Percentiles (0..=100) marked on the plot; the dynamic range in stops between them is
    /// written in the legend. Default: (0.1, 99.9).
    pub percentiles: (f64, f64),
    /// Horizontal range in stops from the reference; `None` fits the data.
    pub range: Option<(f64, f64)>,
    /// Plot width in pixels. Default: 900.
    pub width: u32,
    /// Plot height in pixels. Default: 600.
    pub height: u32,
    /// Title (empty for none).
    pub title: String,
}

impl Default for HistogramOptions {
    fn default() -> Self {
        HistogramOptions {
            bins_per_stop: 4,
            reference: Reference::Median,
            per_channel: false,
            y: HistogramY::Fraction,
            log_y: false,
            percentiles: (0.1, 99.9),
            range: None,
            width: 900,
            height: 600,
            title: String::new(),
        }
    }
}

/// Binned log2 luminance of an image.
#[derive(Clone, Debug, PartialEq)]
pub struct StopHistogram {
    /// Luminance at 0 stops.
    pub reference: f64,
    /// Bins per stop.
    pub bins_per_stop: u32,
    /// Index of the first bin: bin `first_bin + i` is centred at `(first_bin + i) / bins_per_stop`
    /// stops.
    pub first_bin: i64,
    /// Pixels per bin, by luminance (positive finite luminances only).
    pub luminance: Vec<u64>,
    /// Per channel (R, G, B) over the same bins, when asked for; empty otherwise.
    pub channels: Vec<Vec<u64>>,
    /// Pixels whose luminance is zero or negative (not in any bin).
    pub zeros: u64,
    /// Pixels whose luminance is NaN or infinite (not in any bin).
    pub non_finite: u64,
    /// All pixels.
    pub total: u64,
    /// The percentiles of [`HistogramOptions::percentiles`].
    pub percentiles: (f64, f64),
    /// [`hdrkit_core::stats::dynamic_range`] of the luminance at those percentiles:
    /// (low, high, stops); `None` without positive luminances.
    pub dynamic_range: Option<(f64, f64, f64)>,
}

impl StopHistogram {
    /// Centre of bin `i` (index into [`StopHistogram::luminance`]) in stops from the reference.
    pub fn bin_centre(&self, i: usize) -> f64 {
        (self.first_bin + i as i64) as f64 / f64::from(self.bins_per_stop)
    }

    /// Lower and upper edge of bin `i` in stops.
    pub fn bin_edges(&self, i: usize) -> (f64, f64) {
        let c = self.bin_centre(i);
        let half = 0.5 / f64::from(self.bins_per_stop);
        (c - half, c + half)
    }

    /// Stops from the reference of luminance `l`.
    pub fn stops(&self, l: f64) -> f64 {
        (l / self.reference).log2()
    }
}

/// Serialised as what a reader of the plot wants: the reference, one entry per bin (its centre
/// in stops, the luminance count and, when present, the r/g/b counts), the zero, non-finite and
/// total pixel counts, and the dynamic range with its percentiles (`null` without one).
#[cfg(feature = "serde")]
impl serde::Serialize for StopHistogram {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct Bin {
            stops: f64,
            luminance: u64,
            #[serde(skip_serializing_if = "Option::is_none")]
            r: Option<u64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            g: Option<u64>,
            #[serde(skip_serializing_if = "Option::is_none")]
            b: Option<u64>,
        }
        #[derive(serde::Serialize)]
        struct Range {
            low_percentile: f64,
            high_percentile: f64,
            low: f64,
            high: f64,
            stops: f64,
        }
        #[derive(serde::Serialize)]
        struct View {
            reference: f64,
            bins_per_stop: u32,
            bins: Vec<Bin>,
            zeros: u64,
            non_finite: u64,
            total: u64,
            dynamic_range: Option<Range>,
        }
        let channel = |c: usize, i: usize| self.channels.get(c).map(|ch| ch[i]);
        View {
            reference: self.reference,
            bins_per_stop: self.bins_per_stop,
            bins: (0..self.luminance.len())
                .map(|i| Bin {
                    stops: self.bin_centre(i),
                    luminance: self.luminance[i],
                    r: channel(0, i),
                    g: channel(1, i),
                    b: channel(2, i),
                })
                .collect(),
            zeros: self.zeros,
            non_finite: self.non_finite,
            total: self.total,
            dynamic_range: self.dynamic_range.map(|(low, high, stops)| Range {
                low_percentile: self.percentiles.0,
                high_percentile: self.percentiles.1,
                low,
                high,
                stops,
            }),
        }
        .serialize(s)
    }
}

/// Bins the log2 luminance (and optionally each channel) of `img`; rows are counted in parallel.
///
/// ```
/// use hdrkit_core::Radiance;
/// use hdrkit_viz::{histogram_data, HistogramOptions, Reference};
///
/// let img = Radiance::from_vec(4, 1, 1, vec![1.0, 2.0, 2.0, 0.0]).unwrap();
/// let opts = HistogramOptions { reference: Reference::Value(1.0), ..Default::default() };
/// let h = histogram_data(&img, &opts).unwrap();
/// assert_eq!((h.luminance[0], h.luminance[4], h.zeros), (1, 2, 1)); // 0 and 1 stop
/// ```
pub fn histogram_data(img: &Radiance, opts: &HistogramOptions) -> Result<StopHistogram> {
    let bps = opts.bins_per_stop;
    if !(1..=64).contains(&bps) {
        return Err(VizError::Parameter(format!(
            "{bps} bins per stop is outside 1..=64"
        )));
    }
    let (p0, p1) = opts.percentiles;
    if !(0.0..=100.0).contains(&p0) || !(0.0..=100.0).contains(&p1) || p0 >= p1 {
        return Err(VizError::Parameter(format!(
            "percentiles {p0}, {p1} are not increasing within 0..=100"
        )));
    }
    let lum = img.luminance();
    let positive: Vec<f32> = lum
        .par_iter()
        .copied()
        .filter(|l| l.is_finite() && *l > 0.0)
        .collect();
    let reference = match opts.reference {
        Reference::Value(v) if v.is_finite() && v > 0.0 => v,
        Reference::Value(v) => {
            return Err(VizError::Parameter(format!(
                "reference luminance {v} is not positive"
            )))
        }
        Reference::Median => percentile(&positive, 50.0).unwrap_or(1.0),
    };
    let non_finite = lum.par_iter().filter(|l| !l.is_finite()).count() as u64;
    let zeros = (lum.len() - positive.len()) as u64 - non_finite;
    let dynamic_range = dynamic_range(&positive, p0, p1);

    let per_channel = opts.per_channel && img.channels() == 3;
    let scale = f64::from(bps);
    let bin = move |v: f32| -> Option<i64> {
        (v.is_finite() && v > 0.0).then(|| ((v as f64 / reference).log2() * scale).round() as i64)
    };
    // Bin extent over everything that is counted.
    let values: &[f32] = if per_channel { img.data() } else { &[] };
    let extent = positive
        .par_iter()
        .chain(values.par_iter())
        .filter_map(|&v| bin(v))
        .fold(|| (i64::MAX, i64::MIN), |(a, b), k| (a.min(k), b.max(k)))
        .reduce(|| (i64::MAX, i64::MIN), |x, y| (x.0.min(y.0), x.1.max(y.1)));
    let (first_bin, n) = if extent.0 > extent.1 {
        (0, 0)
    } else {
        (extent.0, (extent.1 - extent.0 + 1) as usize)
    };
    let count = |vals: &[f32], stride: usize, offset: usize| -> Vec<u64> {
        let row = (img.width() * stride).max(1);
        vals.par_chunks(row)
            .fold(
                || vec![0u64; n],
                |mut acc, r| {
                    for v in r.iter().skip(offset).step_by(stride) {
                        if let Some(k) = bin(*v) {
                            acc[(k - first_bin) as usize] += 1;
                        }
                    }
                    acc
                },
            )
            .reduce(
                || vec![0u64; n],
                |mut a, b| {
                    a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                    a
                },
            )
    };
    let luminance = count(&lum, 1, 0);
    let channels = if per_channel {
        (0..3).map(|c| count(img.data(), 3, c)).collect()
    } else {
        Vec::new()
    };
    Ok(StopHistogram {
        reference,
        bins_per_stop: bps,
        first_bin,
        luminance,
        channels,
        zeros,
        non_finite,
        total: lum.len() as u64,
        percentiles: (p0, p1),
        dynamic_range,
    })
}

/// [`histogram_data`] drawn by [`plot_histogram`].
pub fn radiance_histogram(img: &Radiance, opts: &HistogramOptions) -> Result<RgbImage> {
    plot_histogram(&histogram_data(img, opts)?, opts)
}

/// Draws a histogram as step lines over stops: luminance in dark grey (R, G, B in their colours
/// underneath when present), the percentiles as dashed orange lines with the dynamic range between
/// them in the legend, the reference (0 stops) dotted, and the zero and non-finite pixel counts,
/// which have no bin, in the axis title.
pub fn plot_histogram(h: &StopHistogram, opts: &HistogramOptions) -> Result<RgbImage> {
    let norm = match opts.y {
        HistogramY::Fraction => 1.0 / h.total.max(1) as f64,
        HistogramY::Count => 1.0,
    };
    let all = h.luminance.iter().chain(h.channels.iter().flatten());
    let ymax = all.clone().copied().max().unwrap_or(0).max(1) as f64 * norm;
    let ymin_pos = all.filter(|&&n| n > 0).min().copied().unwrap_or(1) as f64 * norm;
    let (y0, y1, yscale) = if opts.log_y {
        (ymin_pos * 0.5, ymax * 2.0, Scale::Log)
    } else {
        (0.0, ymax * 1.1, Scale::Linear)
    };
    let steps = |counts: &[u64]| -> Vec<(f64, f64)> {
        let mut pts = Vec::with_capacity(2 * counts.len() + 2);
        if !counts.is_empty() {
            pts.push((h.bin_edges(0).0, 0.0));
        }
        for (i, &n) in counts.iter().enumerate() {
            let (a, b) = h.bin_edges(i);
            pts.push((a, n as f64 * norm));
            pts.push((b, n as f64 * norm));
        }
        if !counts.is_empty() {
            pts.push((h.bin_edges(counts.len() - 1).1, 0.0));
        }
        pts
    };
    let mut series = Vec::new();
    for (c, counts) in h.channels.iter().enumerate() {
        let label = ["R", "G", "B"][c];
        series.push(Series::new(label, steps(counts), channel_color(c, 3)).with_width(1.5));
    }
    series.push(Series::new("luminance", steps(&h.luminance), [40, 40, 40]));
    let vline = |x: f64| vec![(x, y0), (x, y1)];
    if let Some((lo, hi, stops)) = h.dynamic_range {
        let label = format!(
            "p{} / p{}: {stops:.1} stops",
            fmt_pct(h.percentiles.0),
            fmt_pct(h.percentiles.1)
        );
        // Orange, not red: the R channel's line is red.
        let marker = [230, 115, 0];
        for v in [lo, hi] {
            series.push(
                Series::new(label.clone(), vline(h.stops(v)), marker).with_style(LineStyle::Dashed),
            );
        }
    }
    let ref_label = match opts.reference {
        Reference::Median => format!("median {}", fmt_sig(h.reference)),
        Reference::Value(v) => format!("reference {}", fmt_sig(v)),
    };
    series.push(Series::new(ref_label, vline(0.0), [110, 110, 110]).with_style(LineStyle::Dotted));

    let mut xlabel = format!(
        "stops from the {} (bins 1/{} stop)",
        match opts.reference {
            Reference::Median => "median",
            Reference::Value(_) => "reference",
        },
        h.bins_per_stop
    );
    if h.zeros + h.non_finite > 0 {
        let _ = write!(
            xlabel,
            "; not shown: {} zero, {} NaN/inf",
            h.zeros, h.non_finite
        );
    }
    let mut x = Axis::new(xlabel, Scale::Linear);
    if let Some((a, b)) = opts.range {
        x = x.with_range(a, b);
    }
    let y = Axis::new(
        match opts.y {
            HistogramY::Fraction => "fraction of pixels",
            HistogramY::Count => "pixels",
        },
        yscale,
    )
    .with_range(y0, y1);
    plot_lines(
        &series,
        &PlotOptions {
            width: opts.width,
            height: opts.height,
            title: opts.title.clone(),
            x,
            y,
            legend: LegendPos::Auto,
        },
    )
}

/// A percentile without trailing zeros: `0.1`, `99.9`, `5`.
fn fmt_pct(p: f64) -> String {
    let s = format!("{p:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Three significant digits, exponent form outside 1e-3..1e4.
fn fmt_sig(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e4).contains(&v.abs()) {
        format!("{v:.2e}")
    } else {
        let decimals = (2 - v.abs().log10().floor() as i64).clamp(0, 6) as usize;
        format!("{v:.decimals$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 100 pixels at 0.5, 200 at 1, 50 at 2, plus 7 zeros and 3 NaN.
    fn three_levels() -> Radiance {
        let mut v = Vec::new();
        v.extend(vec![0.5f32; 100]);
        v.extend(vec![1.0f32; 200]);
        v.extend(vec![2.0f32; 50]);
        v.extend(vec![0.0f32; 7]);
        v.extend(vec![f32::NAN; 3]);
        // Grey in three equal channels: luminance equals the value (weights sum to 1).
        let rgb: Vec<f32> = v.iter().flat_map(|&x| [x, x, x]).collect();
        Radiance::from_vec(36, 10, 3, rgb).unwrap()
    }

    #[test]
    fn three_values_one_stop_apart_fill_three_bins() {
        let img = three_levels();
        let h = histogram_data(&img, &HistogramOptions::default()).unwrap();
        // The median of the positive values is 1: bins at -1, 0, +1 stop, 4 bins per stop.
        assert_eq!(h.reference, 1.0);
        assert_eq!(h.first_bin, -4);
        assert_eq!(h.luminance.len(), 9);
        let nonzero: Vec<(f64, u64)> = (0..h.luminance.len())
            .filter(|&i| h.luminance[i] > 0)
            .map(|i| (h.bin_centre(i), h.luminance[i]))
            .collect();
        assert_eq!(nonzero, [(-1.0, 100), (0.0, 200), (1.0, 50)]);
        assert_eq!((h.zeros, h.non_finite, h.total), (7, 3, 360));
        let (lo, hi, stops) = h.dynamic_range.unwrap();
        assert_eq!((lo, hi), (0.5, 2.0));
        assert_eq!(stops, 2.0);

        // A fixed reference moves the bins, and one bin per stop merges nothing here.
        let opts = HistogramOptions {
            reference: Reference::Value(0.25),
            bins_per_stop: 1,
            per_channel: true,
            ..Default::default()
        };
        let h = histogram_data(&img, &opts).unwrap();
        assert_eq!((h.first_bin, h.luminance.clone()), (1, vec![100, 200, 50]));
        assert_eq!(h.channels, vec![vec![100, 200, 50]; 3]);
    }

    #[test]
    fn bins_are_centred_on_whole_stops() {
        // Bin k holds (k - 1/2, k + 1/2) quarter stops: 1 and 2^-0.124 go to bin 0, 2^0.24 and
        // 2^0.26 (either side of the quarter stop) to bin 1.
        let v = [1.0f32, 2f32.powf(0.24), 2f32.powf(0.26), 2f32.powf(-0.124)];
        let img = Radiance::from_vec(4, 1, 1, v.to_vec()).unwrap();
        let opts = HistogramOptions {
            reference: Reference::Value(1.0),
            bins_per_stop: 4,
            ..Default::default()
        };
        let h = histogram_data(&img, &opts).unwrap();
        assert_eq!(h.first_bin, 0);
        assert_eq!(h.luminance, [2, 2]);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn json_lists_bins_and_counts() {
        let h = histogram_data(&three_levels(), &HistogramOptions::default()).unwrap();
        let j = serde_json::to_string(&h).unwrap();
        assert!(
            j.starts_with(
                "{\"reference\":1.0,\"bins_per_stop\":4,\"bins\":[{\"stops\":-1.0,\"luminance\":100}"
            ),
            "{j}"
        );
        assert!(
            j.contains("\"zeros\":7,\"non_finite\":3,\"total\":360"),
            "{j}"
        );
        assert!(
            j.ends_with("\"low\":0.5,\"high\":2.0,\"stops\":2.0}}"),
            "{j}"
        );
    }

    #[test]
    fn plots_at_the_asked_size_and_rejects_bad_options() {
        let img = three_levels();
        for log_y in [false, true] {
            let opts = HistogramOptions {
                log_y,
                per_channel: true,
                width: 640,
                height: 400,
                y: HistogramY::Count,
                ..Default::default()
            };
            assert_eq!(
                radiance_histogram(&img, &opts).unwrap().dimensions(),
                (640, 400)
            );
        }
        for bad in [
            HistogramOptions {
                bins_per_stop: 0,
                ..Default::default()
            },
            HistogramOptions {
                percentiles: (50.0, 10.0),
                ..Default::default()
            },
            HistogramOptions {
                reference: Reference::Value(0.0),
                ..Default::default()
            },
        ] {
            assert!(histogram_data(&img, &bad).is_err());
        }
        assert_eq!(fmt_pct(0.1), "0.1");
        assert_eq!(fmt_pct(99.9), "99.9");
        assert_eq!(fmt_pct(5.0), "5");
        assert_eq!(fmt_sig(0.0153), "0.0153");
        assert_eq!(fmt_sig(274.0), "274");
    }
}
