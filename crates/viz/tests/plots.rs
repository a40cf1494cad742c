use hdrkit_core::Response;
use hdrkit_viz::{
    channel_color, encode_png, plot_lines, plot_response, response_plot_png, Axis, LegendPos,
    LineStyle, PlotOptions, ResponsePlot, Scale, Series,
};
use image::RgbImage;

fn srgb_inv(y: f64) -> f64 {
    if y <= 0.04045 {
        y / 12.92
    } else {
        ((y + 0.055) / 1.055).powf(2.4)
    }
}

/// A response over `2^bits` codes from `f(normalised code, channel)`, in hdrkit's mid-code gauge.
fn response(bits: u8, channels: usize, f: impl Fn(f64, usize) -> f64) -> Response {
    let m = 1usize << bits;
    let top = (m - 1) as f64;
    let t = (0..channels)
        .map(|c| {
            let g = f((m / 2) as f64 / top, c);
            (0..m).map(|z| f(z as f64 / top, c) / g).collect()
        })
        .collect();
    Response::new(bits, t).unwrap()
}

fn count(img: &RgbImage, c: [u8; 3]) -> usize {
    img.pixels().filter(|p| p.0 == c).count()
}

fn distinct_colours(img: &RgbImage) -> usize {
    let mut v: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

#[test]
fn response_plot_has_the_size_and_the_channel_colours() {
    let r = response(8, 3, |y, c| srgb_inv(y).powf(1.0 + 0.1 * c as f64));
    let opts = ResponsePlot {
        width: 800,
        height: 500,
        ..ResponsePlot::default()
    };
    let img = plot_response(&[("estimate", &r)], &[], &opts).unwrap();
    assert_eq!(img.dimensions(), (800, 500));
    let white = count(&img, [255, 255, 255]);
    assert!(white < 800 * 500 * 95 / 100, "the plot is nearly blank");
    assert!(distinct_colours(&img) > 50);
    for c in 0..3 {
        let n = count(&img, channel_color(c, 3));
        assert!(n > 300, "channel {c}: only {n} pixels in its colour");
    }
    // One channel: one dark line, no R/G/B.
    let g = response(8, 1, |y, _| y.powf(2.2));
    let img = plot_response(&[("grey", &g)], &[], &opts).unwrap();
    assert!(count(&img, channel_color(0, 1)) > 300);
    assert_eq!(count(&img, channel_color(0, 3)), 0);
}

#[test]
fn a_reference_curve_changes_the_image() {
    let est = response(8, 3, |y, c| y.powf(2.0 + 0.1 * c as f64));
    let truth = response(8, 3, |y, _| srgb_inv(y));
    let opts = ResponsePlot::default();
    let alone = plot_response(&[("estimate", &est)], &[], &opts).unwrap();
    let with = plot_response(&[("estimate", &est)], &[("truth", &truth)], &opts).unwrap();
    assert_eq!(alone.dimensions(), with.dimensions());
    let changed = alone
        .pixels()
        .zip(with.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(changed > 1000, "only {changed} pixels changed");
    // The reference appears in lighter tones of the channel colours, which the estimate alone
    // lacks (an anti-aliased edge may hit that tone by chance in a few pixels). Its three channels
    // are equal, so blue, drawn last, is the one that shows.
    let lighter_blue = [121, 157, 222];
    let (n_alone, n_with) = (count(&alone, lighter_blue), count(&with, lighter_blue));
    assert!(
        n_with > 50 && n_with > 10 * n_alone,
        "{n_alone} -> {n_with}"
    );
    // The estimate is still drawn in full colour on top.
    assert!(count(&with, channel_color(0, 3)) > 200);
}

#[test]
fn plots_are_deterministic_and_encode_as_png() {
    let r = response(10, 3, |y, c| y.powf(1.0 + 0.3 * c as f64));
    let a = plot_response(&[("a", &r)], &[("b", &r)], &ResponsePlot::default()).unwrap();
    let b = plot_response(&[("a", &r)], &[("b", &r)], &ResponsePlot::default()).unwrap();
    assert_eq!(a, b);
    let png = encode_png(&a).unwrap();
    assert_eq!(png, encode_png(&b).unwrap());
    let back = image::load_from_memory(&png).unwrap().to_rgb8();
    assert_eq!(back, a);
    let cli = response_plot_png(&r, Some(&response(10, 1, |y, _| y))).unwrap();
    assert_eq!(image::load_from_memory(&cli).unwrap().width(), 900);
    if let Some(dir) = std::env::var_os("HDRKIT_PLOT_DIR") {
        std::fs::write(std::path::Path::new(&dir).join("response_plot.png"), &cli).unwrap();
    }
}

#[test]
fn sixteen_bit_and_mixed_depth_curves_plot() {
    let r16 = response(16, 3, |y, c| y.powf(1.0 + 0.2 * c as f64));
    let r8 = response(8, 1, |y, _| y);
    let img = plot_response(
        &[("raw", &r16)],
        &[("linear", &r8)],
        &ResponsePlot::default(),
    )
    .unwrap();
    assert!(count(&img, channel_color(2, 3)) > 300);
    assert!(plot_response(&[], &[], &ResponsePlot::default()).is_err());
    let lin = plot_response(
        &[("raw", &r16)],
        &[],
        &ResponsePlot {
            log_y: false,
            ..ResponsePlot::default()
        },
    )
    .unwrap();
    assert_ne!(
        lin,
        plot_response(&[("raw", &r16)], &[], &ResponsePlot::default()).unwrap()
    );
}

#[test]
fn plot_lines_handles_styles_scales_and_bad_points() {
    let pts: Vec<(f64, f64)> = (0..100)
        .map(|i| (i as f64, (i as f64 / 10.0).sin()))
        .collect();
    let red = [200, 30, 30];
    let series = vec![
        Series::new("solid", pts.clone(), red),
        Series::new(
            "dashed",
            pts.iter().map(|p| (p.0, p.1 + 0.5)).collect(),
            [30, 30, 200],
        )
        .with_style(LineStyle::Dashed),
        Series::new(
            "dotted",
            pts.iter().map(|p| (p.0, p.1 - 0.5)).collect(),
            [30, 150, 30],
        )
        .with_style(LineStyle::Dotted),
    ];
    let opts = PlotOptions {
        width: 640,
        height: 400,
        title: "lines".into(),
        x: Axis::new("x", Scale::Linear),
        y: Axis::new("y", Scale::Linear),
        ..PlotOptions::default()
    };
    let img = plot_lines(&series, &opts).unwrap();
    assert_eq!(img.dimensions(), (640, 400));
    let solid = count(&img, red);
    let dashed = count(&img, [30, 30, 200]);
    let dotted = count(&img, [30, 150, 30]);
    assert!(
        solid > dashed && dashed > dotted && dotted > 20,
        "{solid} {dashed} {dotted}"
    );

    // Log axis: negative, zero and NaN points break the line instead of failing.
    let mut odd = pts.iter().map(|p| (p.0 + 1.0, p.1)).collect::<Vec<_>>();
    odd[5].1 = f64::NAN;
    let img = plot_lines(
        &[Series::new("odd", odd, red)],
        &PlotOptions {
            x: Axis::new("x", Scale::Log),
            y: Axis::new("y", Scale::Log),
            ..opts.clone()
        },
    )
    .unwrap();
    assert!(count(&img, red) > 50);

    // No data: just the axes. Bad sizes and ranges are errors.
    let empty = plot_lines(
        &[],
        &PlotOptions {
            legend: LegendPos::None,
            ..opts.clone()
        },
    )
    .unwrap();
    assert!(count(&empty, [255, 255, 255]) > 640 * 400 / 2);
    assert!(plot_lines(
        &series,
        &PlotOptions {
            width: 10,
            ..opts.clone()
        }
    )
    .is_err());
    let bad = PlotOptions {
        y: Axis::new("y", Scale::Log).with_range(-1.0, 10.0),
        ..opts.clone()
    };
    assert!(plot_lines(&series, &bad).is_err());
    let fixed = PlotOptions {
        x: Axis::new("x", Scale::Linear).with_range(20.0, 40.0),
        ..opts
    };
    assert_ne!(
        plot_lines(&series, &fixed).unwrap(),
        plot_lines(
            &series,
            &PlotOptions {
                x: Axis::default(),
                ..fixed.clone()
            }
        )
        .unwrap()
    );
}
