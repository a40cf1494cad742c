//! Generic line plots: several series, linear or logarithmic axes, ticks, titles and a legend.

use crate::error::{Result, VizError};
use crate::raster::{cap_height, line_height, text_width, title_text, Canvas, Rect, Rgb};
use image::RgbImage;

/// How a series' line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// A continuous line.
    #[default]
    Solid,
    /// Dashes about 5 line widths long.
    Dashed,
    /// Round dots.
    Dotted,
    /// Alternating dashes and dots.
    DashDot,
    /// No line: a filled disc at each point (measurements), 4 line widths across.
    Markers,
}

impl LineStyle {
    /// Alternating on/off lengths in pixels for a line `width` pixels wide (empty: solid).
    fn pattern(&self, width: f64) -> Vec<f64> {
        let w = width.max(1.0);
        match self {
            LineStyle::Solid => Vec::new(),
            LineStyle::Dashed => vec![4.0 * w + 2.0, 2.5 * w + 2.0],
            LineStyle::Dotted => vec![0.01, 2.2 * w + 1.0],
            LineStyle::DashDot => vec![4.0 * w + 2.0, 2.0 * w + 1.0, 0.01, 2.0 * w + 1.0],
            LineStyle::Markers => Vec::new(),
        }
    }
}

/// One line of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; empty keeps the series out of the legend. Consecutive series with the same
    /// label share one legend entry that shows each of their colours (e.g. the R, G and B
    /// channels of one response curve).
    pub label: String,
    /// Data points in data units, in drawing order. A non-finite point (or a non-positive one on
    /// a log axis) breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub color: Rgb,
    /// Line style.
    pub style: LineStyle,
    /// Line width in pixels. Default: 2.
    pub width: f64,
}

impl Series {
    /// A solid line 2 pixels wide.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Series {
        Series {
            label: label.into(),
            points,
            color,
            style: LineStyle::Solid,
            width: 2.0,
        }
    }
    /// The same series drawn in `style`.
    pub fn with_style(mut self, style: LineStyle) -> Series {
        self.style = style;
        self
    }
    /// The same series drawn `width` pixels wide.
    pub fn with_width(mut self, width: f64) -> Series {
        self.width = width;
        self
    }
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear, ticks at 1, 2, 2.5 or 5 × 10ᵏ steps.
    #[default]
    Linear,
    /// Base-10 logarithmic, labelled decades (or 1-2-5 values over narrow ranges) with minor
    /// ticks at 2..9 × 10ᵏ. Only positive values are drawn.
    Log,
}

/// One axis of a plot.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Axis {
    /// Axis title (empty for none).
    pub label: String,
    /// Scale.
    pub scale: Scale,
    /// Fixed range (low, high); `None` fits the data, widened to round tick values.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// An axis with a title and a scale, fitted to the data.
    pub fn new(label: impl Into<String>, scale: Scale) -> Axis {
        Axis {
            label: label.into(),
            scale,
            range: None,
        }
    }
    /// The same axis with a fixed range.
    pub fn with_range(mut self, low: f64, high: f64) -> Axis {
        self.range = Some((low, high));
        self
    }
}

/// Where the legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// No legend.
    None,
    /// The inside corner that hides the fewest line pixels.
    #[default]
    Auto,
    /// Inside, top left.
    TopLeft,
    /// Inside, top right.
    TopRight,
    /// Inside, bottom left.
    BottomLeft,
    /// Inside, bottom right.
    BottomRight,
}

/// Size, titles and axes of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Image width in pixels (160..=8192). Default: 900.
    pub width: u32,
    /// Image height in pixels (120..=8192). Default: 600.
    pub height: u32,
    /// Title above the plot (empty for none).
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Legend position. Default: automatic.
    pub legend: LegendPos,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            width: 900,
            height: 600,
            title: String::new(),
            x: Axis::default(),
            y: Axis::default(),
            legend: LegendPos::Auto,
        }
    }
}

const BG: Rgb = [255, 255, 255];
const INK: Rgb = [33, 33, 33];
const AXIS: Rgb = [85, 85, 85];
const GRID: Rgb = [224, 224, 224];
const GRID_MINOR: Rgb = [241, 241, 241];

/// Tick layout of one axis.
struct Ticks {
    lo: f64,
    hi: f64,
    major: Vec<(f64, String)>,
    minor: Vec<f64>,
}

/// A placed axis: data → pixel.
struct Mapper {
    scale: Scale,
    t0: f64,
    t1: f64,
    p0: f64,
    p1: f64,
}

impl Mapper {
    fn new(scale: Scale, lo: f64, hi: f64, p0: f64, p1: f64) -> Mapper {
        Mapper {
            scale,
            t0: tr(scale, lo),
            t1: tr(scale, hi),
            p0,
            p1,
        }
    }
    fn map(&self, v: f64) -> f64 {
        self.p0 + (tr(self.scale, v) - self.t0) / (self.t1 - self.t0) * (self.p1 - self.p0)
    }
}

fn tr(scale: Scale, v: f64) -> f64 {
    match scale {
        Scale::Linear => v,
        Scale::Log => v.log10(),
    }
}

fn usable(scale: Scale, v: f64) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

/// A filled, anti-aliased disc of radius `r` pixels at `(x, y)`, inside `clip`.
fn disc(c: &mut Canvas, x: f64, y: f64, r: f64, color: Rgb, clip: Rect) {
    let (x0, x1) = ((x - r - 1.0).floor() as i64, (x + r + 1.0).ceil() as i64);
    let (y0, y1) = ((y - r - 1.0).floor() as i64, (y + r + 1.0).ceil() as i64);
    for py in y0..=y1 {
        for px in x0..=x1 {
            let (fx, fy) = (px as f64 + 0.5, py as f64 + 0.5);
            if !clip.contains(fx, fy) {
                continue;
            }
            let d = ((fx - x).powi(2) + (fy - y).powi(2)).sqrt();
            // Coverage falls from 1 to 0 over the pixel on the rim.
            let a = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
            c.blend(px, py, color, a);
        }
    }
}

/// Draws `series` as lines on one set of axes. Series are drawn in order (later on top) and
/// listed in the legend in the same order.
pub fn plot_lines(series: &[Series], opts: &PlotOptions) -> Result<RgbImage> {
    let order: Vec<usize> = (0..series.len()).collect();
    plot_lines_with_legend_order(series, opts, &order)
}

/// [`plot_lines`] with the legend listing `series[order[0]], series[order[1]], …`.
pub(crate) fn plot_lines_with_legend_order(
    series: &[Series],
    opts: &PlotOptions,
    order: &[usize],
) -> Result<RgbImage> {
    let (w, h) = (opts.width as usize, opts.height as usize);
    if !(160..=8192).contains(&w) || !(120..=8192).contains(&h) {
        return Err(VizError::Parameter(format!(
            "plot size {w}x{h} is outside 160x120 .. 8192x8192"
        )));
    }
    for (name, ax) in [("x", &opts.x), ("y", &opts.y)] {
        if let Some((lo, hi)) = ax.range {
            if !(usable(ax.scale, lo) && usable(ax.scale, hi) && hi > lo) {
                return Err(VizError::Parameter(format!(
                    "{name} axis range {lo}..{hi} is not a valid range"
                )));
            }
        }
    }
    let s = if w.min(h) >= 400 { 2 } else { 1 };
    let ts = if h >= 300 { s + 1 } else { s };
    let pad = 8 * s;
    let tick = 3 * s as i64;
    let gap = 4 * s;

    let top = pad
        + if opts.title.is_empty() {
            0
        } else {
            cap_height(ts) + 2 * pad
        };
    let bottom = pad
        + tick as usize
        + gap
        + cap_height(s)
        + if opts.x.label.is_empty() {
            0
        } else {
            gap * 2 + line_height(s)
        };
    let plot_h = h.saturating_sub(top + bottom).max(20);

    let xdata = extent(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.0)),
        opts.x.scale,
    );
    let ydata = extent(
        series.iter().flat_map(|s| s.points.iter().map(|p| p.1)),
        opts.y.scale,
    );

    let y_ticks = ticks(&opts.y, ydata, plot_h as f64, |_| {
        3.0 * cap_height(s) as f64
    });
    let ylab_w = y_ticks
        .major
        .iter()
        .map(|(_, l)| text_width(l, s))
        .max()
        .unwrap_or(0);
    let left =
        pad + if opts.y.label.is_empty() {
            0
        } else {
            line_height(s) + 2 * gap
        } + ylab_w
            + gap
            + tick as usize;
    let char_w = text_width("0", s) as f64;
    let x_need = |labels: &[(f64, String)]| {
        labels
            .iter()
            .map(|(_, l)| text_width(l, s))
            .max()
            .unwrap_or(0) as f64
            + 2.0 * char_w
    };
    let mut right = 3 * pad;
    let mut x_ticks = ticks(
        &opts.x,
        xdata,
        w.saturating_sub(left + right).max(20) as f64,
        x_need,
    );
    if let Some((_, l)) = x_ticks.major.last() {
        right = right.max(text_width(l, s) / 2 + pad);
        x_ticks = ticks(
            &opts.x,
            xdata,
            w.saturating_sub(left + right).max(20) as f64,
            x_need,
        );
    }
    let plot = Rect {
        x0: left as i64,
        y0: top as i64,
        x1: (w - right) as i64,
        y1: (top + plot_h) as i64,
    };
    let mx = Mapper::new(
        opts.x.scale,
        x_ticks.lo,
        x_ticks.hi,
        plot.x0 as f64,
        plot.x1 as f64,
    );
    let my = Mapper::new(
        opts.y.scale,
        y_ticks.lo,
        y_ticks.hi,
        plot.y1 as f64,
        plot.y0 as f64,
    );

    let mut c = Canvas::new(w, h, BG);
    // Grid.
    let xpix = |v: f64| (mx.map(v).floor() as i64).clamp(plot.x0, plot.x1 - 1);
    let ypix = |v: f64| (my.map(v).floor() as i64).clamp(plot.y0, plot.y1 - 1);
    // Minor grid lines only on log axes (where they show the scale); linear axes get tick marks.
    if opts.x.scale == Scale::Log {
        for &v in &x_ticks.minor {
            let x = xpix(v);
            c.fill_rect(
                Rect {
                    x0: x,
                    x1: x + 1,
                    ..plot
                },
                GRID_MINOR,
                1.0,
            );
        }
    }
    if opts.y.scale == Scale::Log {
        for &v in &y_ticks.minor {
            let y = ypix(v);
            c.fill_rect(
                Rect {
                    y0: y,
                    y1: y + 1,
                    ..plot
                },
                GRID_MINOR,
                1.0,
            );
        }
    }
    for (v, _) in &x_ticks.major {
        let x = xpix(*v);
        c.fill_rect(
            Rect {
                x0: x,
                x1: x + 1,
                ..plot
            },
            GRID,
            1.0,
        );
    }
    for (v, _) in &y_ticks.major {
        let y = ypix(*v);
        c.fill_rect(
            Rect {
                y0: y,
                y1: y + 1,
                ..plot
            },
            GRID,
            1.0,
        );
    }

    // Lines, in pixel space, split where a point cannot be drawn.
    let runs: Vec<Vec<Vec<(f64, f64)>>> = series
        .iter()
        .map(|sr| {
            let mut out = vec![Vec::new()];
            for &(x, y) in &sr.points {
                if usable(opts.x.scale, x) && usable(opts.y.scale, y) {
                    out.last_mut()
                        .expect("non-empty")
                        .push((mx.map(x), my.map(y)));
                } else if !out.last().expect("non-empty").is_empty() {
                    out.push(Vec::new());
                }
            }
            out.retain(|r| !r.is_empty());
            out
        })
        .collect();
    for (sr, rs) in series.iter().zip(&runs) {
        let pattern = sr.style.pattern(sr.width);
        for r in rs {
            if sr.style == LineStyle::Markers {
                for &(x, y) in r {
                    disc(&mut c, x, y, 2.0 * sr.width.max(1.6), sr.color, plot);
                }
            } else {
                c.polyline(r, sr.width, sr.color, &pattern, plot);
            }
        }
    }

    // Frame, ticks and tick labels.
    c.stroke_rect(
        Rect {
            x0: plot.x0 - 1,
            y0: plot.y0 - 1,
            x1: plot.x1 + 1,
            y1: plot.y1 + 1,
        },
        AXIS,
    );
    for &v in &x_ticks.minor {
        let x = xpix(v);
        c.fill_rect(
            Rect {
                x0: x,
                x1: x + 1,
                y0: plot.y1,
                y1: plot.y1 + tick / 2 + 1,
            },
            AXIS,
            1.0,
        );
    }
    for &v in &y_ticks.minor {
        let y = ypix(v);
        c.fill_rect(
            Rect {
                x0: plot.x0 - tick / 2 - 1,
                x1: plot.x0,
                y0: y,
                y1: y + 1,
            },
            AXIS,
            1.0,
        );
    }
    let label_y = plot.y1 + tick + gap as i64;
    for (v, l) in &x_ticks.major {
        let x = xpix(*v);
        c.fill_rect(
            Rect {
                x0: x,
                x1: x + 1,
                y0: plot.y1,
                y1: plot.y1 + tick + 1,
            },
            AXIS,
            1.0,
        );
        let tw = text_width(l, s) as i64;
        let tx = (x - tw / 2).clamp(0, w as i64 - tw);
        c.text(tx, label_y, l, s, INK);
    }
    for (v, l) in &y_ticks.major {
        let y = ypix(*v);
        c.fill_rect(
            Rect {
                x0: plot.x0 - tick - 1,
                x1: plot.x0,
                y0: y,
                y1: y + 1,
            },
            AXIS,
            1.0,
        );
        let tw = text_width(l, s) as i64;
        let ty = y - cap_height(s) as i64 / 2;
        c.text(plot.x0 - tick - gap as i64 - tw, ty, l, s, INK);
    }

    // Titles.
    let centre_x = (plot.x0 + plot.x1) / 2;
    if !opts.title.is_empty() {
        let title = title_text(&opts.title);
        let tw = text_width(&title, ts) as i64;
        c.text(
            (centre_x - tw / 2).max(pad as i64),
            pad as i64 + pad as i64 / 2,
            &title,
            ts,
            INK,
        );
    }
    // Axis titles shrink to the smaller font when they would overrun their side of the plot.
    let fit = |text: &str, room: i64| {
        if s > 1 && text_width(text, s) as i64 > room {
            s - 1
        } else {
            s
        }
    };
    if !opts.x.label.is_empty() {
        let ls = fit(&opts.x.label, plot.x1 - plot.x0);
        let tw = text_width(&opts.x.label, ls) as i64;
        c.text(
            (centre_x - tw / 2).max(0),
            label_y + cap_height(s) as i64 + 2 * gap as i64,
            &opts.x.label,
            ls,
            INK,
        );
    }
    if !opts.y.label.is_empty() {
        let ls = fit(&opts.y.label, plot.y1 - plot.y0 + pad as i64);
        let tw = text_width(&opts.y.label, ls) as i64;
        let cy = (plot.y0 + plot.y1) / 2;
        let x = pad as i64 + (line_height(s) - line_height(ls)) as i64;
        c.text_up(x, (cy + tw / 2).min(h as i64 - 1), &opts.y.label, ls, INK);
    }

    if opts.legend != LegendPos::None {
        let listed: Vec<&Series> = order.iter().filter_map(|&i| series.get(i)).collect();
        legend(&mut c, &listed, &runs, plot, opts.legend, s);
    }
    Ok(c.into_image())
}

/// Finite (and, for log, positive) data extent.
fn extent(values: impl Iterator<Item = f64>, scale: Scale) -> Option<(f64, f64)> {
    values
        .filter(|v| usable(scale, *v))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// Ticks of an axis `len` pixels long; `need(labels)` is the spacing in pixels labels need.
fn ticks(
    ax: &Axis,
    data: Option<(f64, f64)>,
    len: f64,
    need: impl Fn(&[(f64, String)]) -> f64,
) -> Ticks {
    let fixed = ax.range;
    let (lo, hi) = match (fixed, data, ax.scale) {
        (Some(r), _, _) => r,
        (None, Some((a, b)), Scale::Linear) if b > a => (a, b),
        (None, Some((a, _)), Scale::Linear) => {
            (a - a.abs().max(1.0) * 0.5, a + a.abs().max(1.0) * 0.5)
        }
        (None, Some((a, b)), Scale::Log) if b > a => (a, b),
        (None, Some((a, _)), Scale::Log) => (a / 10f64.sqrt(), a * 10f64.sqrt()),
        (None, None, Scale::Linear) => (0.0, 1.0),
        (None, None, Scale::Log) => (1.0, 10.0),
    };
    match ax.scale {
        Scale::Linear => linear_ticks(lo, hi, fixed.is_none(), len, need),
        Scale::Log => log_ticks(lo, hi, fixed.is_none(), len, need),
    }
}

fn linear_ticks(
    lo: f64,
    hi: f64,
    widen: bool,
    len: f64,
    need: impl Fn(&[(f64, String)]) -> f64,
) -> Ticks {
    // Auto ranges keep a 4 % margin so lines do not run along the frame (none below a zero
    // minimum, the usual start of counts and codes).
    let (a, b) = if widen {
        let pad = 0.04 * (hi - lo);
        (if lo == 0.0 { 0.0 } else { lo - pad }, hi + pad)
    } else {
        (lo, hi)
    };
    let mut step = nice_step((b - a) / 12.0);
    for _ in 0..40 {
        let first = (a / step - 1e-9).ceil() as i64;
        let last = (b / step + 1e-9).floor() as i64;
        let major: Vec<(f64, String)> = (first..=last)
            .map(|k| k as f64 * step)
            .map(|v| (v, fmt_linear(v, step)))
            .collect();
        let px = step / (b - a) * len;
        if px >= need(&major) || major.len() <= 2 {
            // Minor ticks: quarters of a 2-step, fifths otherwise, when there is room.
            let mantissa = step / 10f64.powf(step.log10().floor());
            let minor_step = step
                / if (mantissa - 2.0).abs() < 1e-9 {
                    4.0
                } else {
                    5.0
                };
            let minor = if px / 5.0 >= 8.0 {
                let f = (a / minor_step - 1e-9).ceil() as i64;
                let l = (b / minor_step + 1e-9).floor() as i64;
                (f..=l)
                    .map(|k| k as f64 * minor_step)
                    .filter(|v| major.iter().all(|(m, _)| (m - v).abs() > 1e-9 * step))
                    .collect()
            } else {
                Vec::new()
            };
            return Ticks {
                lo: a,
                hi: b,
                major,
                minor,
            };
        }
        step = next_nice(step);
    }
    Ticks {
        lo: a,
        hi: b,
        major: Vec::new(),
        minor: Vec::new(),
    }
}

fn log_ticks(
    lo: f64,
    hi: f64,
    widen: bool,
    len: f64,
    need: impl Fn(&[(f64, String)]) -> f64,
) -> Ticks {
    let (klo, khi) = (lo.log10(), hi.log10());
    let decades = khi - klo;
    if decades >= 2.5 || !widen && decades >= 1.0 {
        let (a, b) = if widen {
            (10f64.powf(klo.floor()), 10f64.powf(khi.ceil()))
        } else {
            (lo, hi)
        };
        let (ka, kb) = (
            (a.log10() - 1e-9).ceil() as i64,
            (b.log10() + 1e-9).floor() as i64,
        );
        let per_decade = len / (b.log10() - a.log10());
        let mut stride = 1i64;
        let major = loop {
            let m: Vec<(f64, String)> = (ka..=kb)
                .filter(|k| k.rem_euclid(stride) == 0)
                .map(|k| (10f64.powi(k as i32), fmt_decade(k)))
                .collect();
            if per_decade * stride as f64 >= need(&m) || stride > 64 {
                break m;
            }
            stride += 1;
        };
        let mut minor = Vec::new();
        let start = (a.log10() - 1e-9).floor() as i64;
        for k in start..=kb {
            let d = 10f64.powi(k as i32);
            if stride > 1 {
                if k.rem_euclid(stride) != 0 {
                    minor.push(d);
                }
            } else if per_decade >= 40.0 {
                minor.extend((2..=9).map(|m| m as f64 * d));
            }
        }
        minor.retain(|&v| v >= a * (1.0 - 1e-9) && v <= b * (1.0 + 1e-9));
        return Ticks {
            lo: a,
            hi: b,
            major,
            minor,
        };
    }
    // Narrow range: 1-2-5 labels, other integers as minor ticks.
    let (a, b) = if widen {
        (step125(lo, false), step125(hi, true))
    } else {
        (lo, hi)
    };
    let mut major = Vec::new();
    let mut minor = Vec::new();
    for k in ((a.log10() - 1e-9).floor() as i64)..=((b.log10() + 1e-9).floor() as i64) {
        let d = 10f64.powi(k as i32);
        for m in 1..=9 {
            let v = m as f64 * d;
            if v < a * (1.0 - 1e-9) || v > b * (1.0 + 1e-9) {
                continue;
            }
            if matches!(m, 1 | 2 | 5) {
                major.push((v, fmt_log_value(m, k)));
            } else {
                minor.push(v);
            }
        }
    }
    let _ = need;
    Ticks {
        lo: a,
        hi: b,
        major,
        minor,
    }
}

/// The 1-2-5 value at or below (`up` = false) or at or above `v`.
fn step125(v: f64, up: bool) -> f64 {
    let k = v.log10().floor();
    let d = 10f64.powf(k);
    let cands = [1.0, 2.0, 5.0, 10.0];
    if up {
        cands
            .iter()
            .map(|m| m * d)
            .find(|&c| c >= v * (1.0 - 1e-12))
            .unwrap_or(10.0 * d)
    } else {
        cands
            .iter()
            .rev()
            .map(|m| m * d)
            .find(|&c| c <= v * (1.0 + 1e-12))
            .unwrap_or(d)
    }
}

/// The smallest of 1, 2, 2.5, 5 × 10ᵏ at or above `raw`.
fn nice_step(raw: f64) -> f64 {
    let raw = if raw > 0.0 && raw.is_finite() {
        raw
    } else {
        1.0
    };
    let d = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * d)
        .find(|&c| c >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * d)
}

fn next_nice(step: f64) -> f64 {
    nice_step(step * 1.0001)
}

fn fmt_linear(v: f64, step: f64) -> String {
    let mut decimals = 0usize;
    while decimals < 8 {
        let s = step * 10f64.powi(decimals as i32);
        if (s - s.round()).abs() < 1e-6 * s.max(1.0) {
            break;
        }
        decimals += 1;
    }
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    if v != 0.0 && (v.abs() >= 1e7 || v.abs() < 1e-4) {
        return fmt_exp(v);
    }
    format!("{v:.decimals$}")
}

fn fmt_exp(v: f64) -> String {
    format!("{v:e}")
}

fn fmt_decade(k: i64) -> String {
    fmt_log_value(1, k)
}

fn fmt_log_value(m: i64, k: i64) -> String {
    if (-4..=5).contains(&k) {
        let v = m as f64 * 10f64.powi(k as i32);
        let decimals = (-k).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{m}e{k}")
    }
}

/// One legend row.
struct Entry {
    label: String,
    lines: Vec<(Rgb, LineStyle, f64)>,
}

fn legend(
    c: &mut Canvas,
    series: &[&Series],
    runs: &[Vec<Vec<(f64, f64)>>],
    plot: Rect,
    pos: LegendPos,
    s: usize,
) {
    let mut entries: Vec<Entry> = Vec::new();
    for sr in series.iter().filter(|sr| !sr.label.is_empty()) {
        match entries.last_mut() {
            Some(e) if e.label == sr.label => {
                if !e.lines.iter().any(|l| l.0 == sr.color) {
                    e.lines.push((sr.color, sr.style, sr.width));
                }
            }
            _ => entries.push(Entry {
                label: sr.label.clone(),
                lines: vec![(sr.color, sr.style, sr.width)],
            }),
        }
    }
    if entries.is_empty() {
        return;
    }
    let pad = 6 * s as i64;
    let swatch = 18 * s as i64;
    let row_h = |e: &Entry| {
        let stack = e.lines.iter().map(|l| l.2 + 1.5).sum::<f64>() as i64;
        stack.max(line_height(s) as i64) + 3 * s as i64
    };
    let label_w = entries
        .iter()
        .map(|e| text_width(&e.label, s))
        .max()
        .unwrap_or(0) as i64;
    let bw = pad * 2 + swatch + pad + label_w;
    let bh = pad * 2 + entries.iter().map(row_h).sum::<i64>() - 3 * s as i64;
    let inset = 8 * s as i64;
    let corner = |p: LegendPos| match p {
        LegendPos::TopLeft => (plot.x0 + inset, plot.y0 + inset),
        LegendPos::TopRight => (plot.x1 - inset - bw, plot.y0 + inset),
        LegendPos::BottomLeft => (plot.x0 + inset, plot.y1 - inset - bh),
        _ => (plot.x1 - inset - bw, plot.y1 - inset - bh),
    };
    let (x0, y0) = if pos == LegendPos::Auto {
        // The corner that covers the least line length.
        let order = [
            LegendPos::TopLeft,
            LegendPos::BottomRight,
            LegendPos::TopRight,
            LegendPos::BottomLeft,
        ];
        let cost = |p: LegendPos| {
            let (x, y) = corner(p);
            let r = Rect {
                x0: x - 4,
                y0: y - 4,
                x1: x + bw + 4,
                y1: y + bh + 4,
            };
            let mut n = 0usize;
            for run in runs.iter().flatten() {
                for seg in run.windows(2) {
                    let (a, b) = (seg[0], seg[1]);
                    let steps = (((b.0 - a.0).abs() + (b.1 - a.1).abs()) / 2.0)
                        .ceil()
                        .max(1.0) as usize;
                    n += (0..steps)
                        .filter(|&i| {
                            let t = i as f64 / steps as f64;
                            r.contains(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
                        })
                        .count();
                }
                if run.len() == 1 && r.contains(run[0].0, run[0].1) {
                    n += 1;
                }
            }
            n
        };
        let best = order
            .iter()
            .copied()
            .min_by_key(|&p| cost(p))
            .unwrap_or(LegendPos::TopLeft);
        corner(best)
    } else {
        corner(pos)
    };
    let bx = Rect {
        x0,
        y0,
        x1: x0 + bw,
        y1: y0 + bh,
    };
    c.fill_rect(bx, [255, 255, 255], 0.92);
    c.stroke_rect(bx, [200, 200, 200]);
    let mut y = y0 + pad;
    let all = c.bounds();
    for e in &entries {
        let rh = row_h(e);
        let stack: f64 = e.lines.iter().map(|l| l.2 + 1.5).sum::<f64>() - 1.5;
        let cy = y as f64 + (rh - 3 * s as i64) as f64 / 2.0;
        let mut ly = cy - stack / 2.0;
        for &(color, style, width) in &e.lines {
            let yy = ly + width / 2.0;
            if style == LineStyle::Markers {
                let xm = (x0 + pad) as f64 + swatch as f64 / 2.0;
                disc(c, xm, yy, 2.0 * width.max(1.6), color, all);
            } else {
                let pts = [((x0 + pad) as f64, yy), ((x0 + pad + swatch) as f64, yy)];
                c.polyline(&pts, width, color, &style.pattern(width), all);
            }
            ly += width + 1.5;
        }
        let ty = cy as i64 - cap_height(s) as i64 / 2;
        c.text(x0 + pad * 2 + swatch, ty, &e.label, s, INK);
        y += rh;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_and_labels() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(21.3), 25.0);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(next_nice(2.0), 2.5);
        assert_eq!(fmt_linear(0.25, 0.05), "0.25");
        assert_eq!(fmt_linear(150.0, 50.0), "150");
        assert_eq!(fmt_linear(-0.0, 0.5), "0.0");
        assert_eq!(fmt_decade(-3), "0.001");
        assert_eq!(fmt_decade(4), "10000");
        assert_eq!(fmt_decade(-6), "1e-6");
        assert_eq!(fmt_log_value(5, -1), "0.5");
        assert_eq!(step125(3.1, true), 5.0);
        assert_eq!(step125(3.1, false), 2.0);
    }

    #[test]
    fn log_ticks_cover_the_range_in_decades() {
        let t = log_ticks(0.0014, 4.6, true, 400.0, |_| 40.0);
        assert_eq!((t.lo, t.hi), (0.001, 10.0));
        let labels: Vec<&str> = t.major.iter().map(|m| m.1.as_str()).collect();
        assert_eq!(labels, ["0.001", "0.01", "0.1", "1", "10"]);
        assert!(t.minor.contains(&0.002) && t.minor.contains(&9.0));
        // Many decades in little room: labels thin out.
        let t = log_ticks(1e-12, 1e12, true, 200.0, |_| 30.0);
        assert!(t.major.len() < 10, "{}", t.major.len());
    }

    #[test]
    fn linear_ticks_fit_the_code_axis() {
        let t = linear_ticks(0.0, 255.0, false, 700.0, |_| 60.0);
        assert_eq!((t.lo, t.hi), (0.0, 255.0));
        let labels: Vec<&str> = t.major.iter().map(|m| m.1.as_str()).collect();
        assert_eq!(
            labels,
            ["0", "25", "50", "75", "100", "125", "150", "175", "200", "225", "250"]
        );
    }

    #[test]
    fn markers_draw_discs_at_the_points_and_no_line_between() {
        let red = [220u8, 20, 20];
        let pts = vec![(1.0, 1.0), (9.0, 9.0)];
        let count = |style: LineStyle| {
            let img = plot_lines(
                &[Series::new("m", pts.clone(), red).with_style(style)],
                &PlotOptions::default(),
            )
            .unwrap();
            img.pixels()
                .filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90)
                .count()
        };
        let (markers, line) = (count(LineStyle::Markers), count(LineStyle::Solid));
        // Two discs of radius ≈ 3 px (plus the legend's): tens of pixels, not a diagonal line.
        assert!(markers > 40 && markers < 200, "markers {markers}");
        assert!(line > 3 * markers, "line {line} vs markers {markers}");
    }
}
