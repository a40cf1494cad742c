//! A labelled matrix as a heat map: one coloured cell per value with the value printed in it,
//! row and column names, the best cell outlined and a colour bar. Used for the exposure-pair
//! study (seed 002 Fig. 4.6: a score for every (short, long) pair).

use crate::colormap::{cie_lightness, ColourMap};
use crate::error::{Result, VizError};
use crate::raster::{text_width, title_text, Canvas, Rect, Rgb};
use image::RgbImage;

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatMap {
    /// Title above the map.
    pub title: String,
    /// Label of the rows (drawn upwards at the left).
    pub row_label: String,
    /// Label of the columns (below the map).
    pub col_label: String,
    /// One name per row, top to bottom.
    pub row_names: Vec<String>,
    /// One name per column, left to right.
    pub col_names: Vec<String>,
    /// `values[row][col]`; `None` (or NaN) cells are drawn empty (e.g. pairs that do not exist).
    pub values: Vec<Vec<Option<f64>>>,
    /// Colour map; low values at 0, high at 1.
    pub colour_map: ColourMap,
    /// Digits after the decimal point in the cells and on the bar.
    pub decimals: usize,
    /// Outline the highest value (true) or the lowest (false, for error measures).
    pub best_is_high: bool,
}

const CELL: i64 = 64;
const SCALE: usize = 2;
const LIGHT: Rgb = [235, 235, 235];
const INK: Rgb = [20, 20, 20];

/// Draws `map`. Fails when the names do not match the shape of `values` or no value is finite.
pub fn plot_heatmap(map: &HeatMap) -> Result<RgbImage> {
    let rows = map.values.len();
    let cols = map.col_names.len();
    if rows == 0 || cols == 0 || rows != map.row_names.len() {
        return Err(VizError::Parameter(format!(
            "heat map with {rows} rows of values, {} row names and {cols} column names",
            map.row_names.len()
        )));
    }
    if let Some(r) = map.values.iter().position(|r| r.len() != cols) {
        return Err(VizError::Parameter(format!(
            "heat map row {r} has {} values for {cols} columns",
            map.values[r].len()
        )));
    }
    let finite = |v: &Option<f64>| v.filter(|v| v.is_finite());
    let all: Vec<f64> = map.values.iter().flatten().filter_map(finite).collect();
    if all.is_empty() {
        return Err(VizError::Parameter(
            "heat map without a finite value".into(),
        ));
    }
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let norm = |v: f64| (v - lo) / span;

    let name_w = map
        .row_names
        .iter()
        .map(|n| text_width(n, SCALE))
        .max()
        .unwrap_or(0) as i64;
    let glyph_h = 9 * SCALE as i64;
    let left = 20 + glyph_h + 12 + name_w + 10;
    let top = 20 + glyph_h + 20;
    let (map_w, map_h) = (cols as i64 * CELL, rows as i64 * CELL);
    let bar_x = left + map_w + 30;
    let bar_label_w = [lo, hi]
        .iter()
        .map(|v| text_width(&format!("{v:.*}", map.decimals), SCALE))
        .max()
        .unwrap_or(0) as i64;
    let width = (bar_x + 24 + 10 + bar_label_w + 20)
        .max(left + text_width(&title_text(&map.title), SCALE) as i64 + 20);
    let height = top + map_h + 12 + glyph_h + 12 + glyph_h + 20;
    let mut c = Canvas::new(width as usize, height as usize, [255, 255, 255]);

    c.text(left, 20, &title_text(&map.title), SCALE, INK);
    let best = map
        .values
        .iter()
        .enumerate()
        .flat_map(|(r, row)| row.iter().enumerate().map(move |(k, v)| (r, k, *v)))
        .filter_map(|(r, k, v)| finite(&v).map(|v| (r, k, v)))
        .max_by(|a, b| {
            let o = a.2.total_cmp(&b.2);
            if map.best_is_high {
                o
            } else {
                o.reverse()
            }
        });
    for (r, row) in map.values.iter().enumerate() {
        for (k, v) in row.iter().enumerate() {
            let cell = Rect {
                x0: left + k as i64 * CELL,
                y0: top + r as i64 * CELL,
                x1: left + (k as i64 + 1) * CELL,
                y1: top + (r as i64 + 1) * CELL,
            };
            match finite(v) {
                Some(v) => {
                    let colour = map.colour_map.at(norm(v));
                    c.fill_rect(cell, colour, 1.0);
                    let text = format!("{v:.*}", map.decimals);
                    let ink = if cie_lightness(colour) > 55.0 {
                        INK
                    } else {
                        [255, 255, 255]
                    };
                    let tw = text_width(&text, 1) as i64;
                    c.text(
                        cell.x0 + (CELL - tw) / 2,
                        cell.y0 + (CELL - 9) / 2,
                        &text,
                        1,
                        ink,
                    );
                }
                None => c.fill_rect(cell, LIGHT, 1.0),
            }
        }
    }
    if let Some((r, k, _)) = best {
        for inset in 0..3 {
            c.stroke_rect(
                Rect {
                    x0: left + k as i64 * CELL + inset,
                    y0: top + r as i64 * CELL + inset,
                    x1: left + (k as i64 + 1) * CELL - inset,
                    y1: top + (r as i64 + 1) * CELL - inset,
                },
                [230, 30, 30],
            );
        }
    }
    for (r, name) in map.row_names.iter().enumerate() {
        let tw = text_width(name, SCALE) as i64;
        c.text(
            left - 10 - tw,
            top + r as i64 * CELL + (CELL - glyph_h) / 2,
            name,
            SCALE,
            INK,
        );
    }
    for (k, name) in map.col_names.iter().enumerate() {
        let tw = text_width(name, 1) as i64;
        c.text(
            left + k as i64 * CELL + (CELL - tw) / 2,
            top + map_h + 12,
            name,
            1,
            INK,
        );
    }
    let lw = text_width(&map.col_label, SCALE) as i64;
    c.text(
        left + (map_w - lw) / 2,
        top + map_h + 12 + glyph_h + 6,
        &map.col_label,
        SCALE,
        INK,
    );
    let rw = text_width(&map.row_label, SCALE) as i64;
    c.text_up(20, top + (map_h + rw) / 2, &map.row_label, SCALE, INK);

    // Colour bar, high at the top.
    for y in 0..map_h {
        let t = 1.0 - y as f64 / (map_h - 1).max(1) as f64;
        let row = Rect {
            x0: bar_x,
            y0: top + y,
            x1: bar_x + 24,
            y1: top + y + 1,
        };
        c.fill_rect(row, map.colour_map.at(t), 1.0);
    }
    c.stroke_rect(
        Rect {
            x0: bar_x,
            y0: top,
            x1: bar_x + 24,
            y1: top + map_h,
        },
        INK,
    );
    c.text(
        bar_x + 34,
        top,
        &format!("{hi:.*}", map.decimals),
        SCALE,
        INK,
    );
    c.text(
        bar_x + 34,
        top + map_h - glyph_h,
        &format!("{lo:.*}", map.decimals),
        SCALE,
        INK,
    );
    Ok(c.into_image())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> HeatMap {
        HeatMap {
            title: "score".into(),
            row_label: "short".into(),
            col_label: "long".into(),
            row_names: vec!["t1".into(), "t2".into()],
            col_names: vec!["t2".into(), "t3".into()],
            values: vec![vec![Some(0.5), Some(0.9)], vec![None, Some(0.7)]],
            colour_map: ColourMap::Viridis,
            decimals: 2,
            best_is_high: true,
        }
    }

    #[test]
    fn cells_take_their_colours_and_the_best_is_outlined() {
        let m = map();
        let img = plot_heatmap(&m).unwrap();
        let glyph_h = 18;
        let name_w = text_width("t1", SCALE) as u32;
        let left = 20 + glyph_h + 12 + name_w + 10;
        let top = 20 + glyph_h + 20;
        // A corner pixel of each cell, away from the printed value and the outline.
        let at = |r: u32, k: u32| img.get_pixel(left + k * 64 + 6, top + r * 64 + 6).0;
        assert_eq!(at(0, 0), ColourMap::Viridis.at(0.0), "lowest value");
        assert_eq!(at(1, 1), ColourMap::Viridis.at(0.5));
        assert_eq!(at(1, 0), LIGHT, "missing pair");
        assert_eq!(
            img.get_pixel(left + 64 + 1, top + 1).0,
            [230, 30, 30],
            "best cell outlined"
        );
        assert_eq!(at(0, 1), ColourMap::Viridis.at(1.0));
    }

    #[test]
    fn shape_errors_are_reported() {
        let mut m = map();
        m.values[1].pop();
        assert!(plot_heatmap(&m).is_err());
        let mut m = map();
        m.values = vec![vec![None, Some(f64::NAN)], vec![None, None]];
        assert!(plot_heatmap(&m).is_err());
    }
}
