//! Robertson calibration on OpenCV's 16-image memorial stack (484×714, 8-bit; from
//! `../shared/data/opencv_hdr_testdata`, or a virtual-camera stack of the same size when absent),
//! and on the same stack widened to 16 bits (×257), at the rayon pool's thread count (set
//! RAYON_NUM_THREADS to compare with `opencv_run.py --threads N`).
//!
//! `cargo bench -p hdrkit-calibrate --bench robertson` runs criterion. With `HDRKIT_TIMING=R` it
//! instead times every case R times after one warm-up and prints the median and minimum in ms,
//! like `../shared/peers/opencv_run.py --repeat R`.

use criterion::Criterion;
use hdrkit_calibrate::robertson::{calibrate_robertson, RobertsonParams};
use hdrkit_core::{no_progress, CodeData, CodeImage, ExposureStack, Frame};
use std::time::Instant;

fn memorial() -> ExposureStack {
    if let Some(dir) = hdrkit_core::testdata::dir("opencv_hdr_testdata") {
        let list = std::fs::read_to_string(dir.join("exposures/list.txt")).unwrap();
        let files: Vec<_> = list
            .lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace();
                let (name, inv) = (it.next()?, it.next()?.parse::<f64>().ok()?);
                Some((dir.join("exposures").join(name), 1.0 / inv))
            })
            .collect();
        return hdrkit_io::load_stack(&files).unwrap();
    }
    let truth = hdrkit_simulate::Scene::Window.render(484, 714, 3).unwrap();
    let times: Vec<f64> = (0..16).map(|i| 2f64.powi(i - 10)).collect();
    hdrkit_simulate::Camera::default()
        .stack(&truth, &times)
        .unwrap()
}

fn widen_to_16(stack: &ExposureStack) -> ExposureStack {
    let frames = stack
        .frames()
        .iter()
        .map(|f| {
            let im = &f.image;
            let data = (0..im.data().len())
                .map(|i| im.data().get(i) * 257)
                .collect();
            let image = CodeImage::new(
                im.width(),
                im.height(),
                im.channels(),
                16,
                CodeData::U16(data),
            )
            .unwrap();
            Frame {
                image,
                time: f.time,
                name: f.name.clone(),
            }
        })
        .collect();
    ExposureStack::new(frames).unwrap()
}

fn cases() -> Vec<(String, ExposureStack, RobertsonParams)> {
    let s8 = memorial();
    let s16 = widen_to_16(&s8);
    vec![
        (
            "robertson_default_memorial_8bit".into(),
            s8.clone(),
            RobertsonParams::default(),
        ),
        (
            "robertson_opencv_settings_memorial_8bit".into(),
            s8.clone(),
            RobertsonParams::opencv(),
        ),
        (
            "robertson_opencv_criterion_accelerated_memorial_8bit".into(),
            s8,
            RobertsonParams {
                anderson_memory: 4,
                ..RobertsonParams::opencv()
            },
        ),
        (
            "robertson_default_memorial_16bit".into(),
            s16,
            RobertsonParams::default(),
        ),
    ]
}

fn main() {
    if let Some(repeat) = std::env::var("HDRKIT_TIMING")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        // HDRKIT_CASE=substring picks the cases to time.
        let pick = std::env::var("HDRKIT_CASE").unwrap_or_default();
        for (name, stack, p) in cases().into_iter().filter(|c| c.0.contains(&pick)) {
            let (_, rep) = calibrate_robertson(&stack, &p, &no_progress).unwrap();
            let mut ms: Vec<f64> = (0..repeat.max(1))
                .map(|_| {
                    let t = Instant::now();
                    calibrate_robertson(&stack, &p, &no_progress).unwrap();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            println!(
                "{name}: median {:.1} ms, min {:.1} ms, {} iterations, threads {}",
                ms[ms.len() / 2],
                ms[0],
                rep.iterations,
                rayon::current_num_threads()
            );
        }
        return;
    }
    let mut c = Criterion::default().sample_size(10).configure_from_args();
    for (name, stack, p) in cases() {
        c.bench_function(&name, |b| {
            b.iter(|| calibrate_robertson(&stack, &p, &no_progress).unwrap())
        });
    }
    c.final_summary();
}
