//! Robertson calibration on OpenCV's 16-image memorial stack (484×714, 8-bit; from
//! `../shared/data/opencv_hdr_testdata`, or a virtual-camera stack of the same size when absent),
//! and on the same stack widened to 16 bits (×257), at the rayon pool's thread count (set
//! RAYON_NUM_THREADS to compare with `opencv_run.py --threads N`).
//!
//! `cargo bench -p hdrkit-calibrate --bench robertson` runs criterion. With `HDRKIT_TIMING=R` it
//! instead times every case R times after one warm-up and prints the median and minimum in ms,
//! like `../shared/peers/opencv_run.py --repeat R` (R = 0: one run, no timing, e.g. for peak
//! memory). `HDRKIT_CASE=substring` picks cases.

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

/// What a case runs on.
#[derive(Clone, Copy)]
enum Data {
    /// The memorial stack, 8-bit.
    Memorial8,
    /// The memorial stack widened to 16 bits (×257): 256 of the 65536 levels occur.
    Memorial16,
    /// A 16-bit virtual camera (484×714, 12 frames about a stop apart): every level occurs.
    Virtual16,
}

fn load(data: Data) -> ExposureStack {
    match data {
        Data::Memorial8 => memorial(),
        Data::Memorial16 => widen_to_16(&memorial()),
        Data::Virtual16 => {
            let truth = hdrkit_simulate::Scene::Window.render(484, 714, 3).unwrap();
            let camera = hdrkit_simulate::Camera {
                bits: 16,
                ..Default::default()
            };
            let times: Vec<f64> = (0..12).map(|i| 2f64.powf(i as f64 * 1.05 - 9.0)).collect();
            camera.stack(&truth, &times).unwrap()
        }
    }
}

/// The cases: name, data, parameters. Stacks are loaded one case at a time, so that a process
/// running one case (HDRKIT_CASE) holds only its stack, e.g. for `/usr/bin/time -v`.
fn cases() -> Vec<(&'static str, Data, RobertsonParams)> {
    vec![
        (
            "robertson_default_memorial_8bit",
            Data::Memorial8,
            RobertsonParams::default(),
        ),
        (
            "robertson_opencv_settings_memorial_8bit",
            Data::Memorial8,
            RobertsonParams::opencv(),
        ),
        (
            "robertson_opencv_criterion_accelerated_memorial_8bit",
            Data::Memorial8,
            RobertsonParams {
                anderson_memory: 4,
                ..RobertsonParams::opencv()
            },
        ),
        (
            "robertson_default_memorial_16bit",
            Data::Memorial16,
            RobertsonParams::default(),
        ),
        (
            "robertson_default_virtual_16bit",
            Data::Virtual16,
            RobertsonParams::default(),
        ),
    ]
}

fn main() {
    // HDRKIT_CASE=substring picks the cases.
    let pick = std::env::var("HDRKIT_CASE").unwrap_or_default();
    let cases: Vec<_> = cases()
        .into_iter()
        .filter(|c| c.0.contains(&pick))
        .collect();
    if let Some(repeat) = std::env::var("HDRKIT_TIMING")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
    {
        for (name, data, p) in cases {
            let stack = load(data);
            let (_, rep) = calibrate_robertson(&stack, &p, &no_progress).unwrap();
            let mut ms: Vec<f64> = (0..repeat)
                .map(|_| {
                    let t = Instant::now();
                    calibrate_robertson(&stack, &p, &no_progress).unwrap();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            ms.sort_by(f64::total_cmp);
            let timing = match ms.len() {
                0 => "not timed".to_string(),
                n => format!("median {:.1} ms, min {:.1} ms", ms[n / 2], ms[0]),
            };
            println!(
                "{name}: {timing}, {} iterations, threads {}, observed levels {:?}",
                rep.iterations,
                rayon::current_num_threads(),
                rep.observed_levels
            );
        }
        return;
    }
    let mut c = Criterion::default().sample_size(10).configure_from_args();
    for (name, data, p) in cases {
        let stack = load(data);
        c.bench_function(name, |b| {
            b.iter(|| calibrate_robertson(&stack, &p, &no_progress).unwrap())
        });
    }
    c.final_summary();
}
