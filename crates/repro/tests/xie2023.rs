//! The seed's Table II on real data: `polarization_hdr_xie2023/window`, a colour polarization
//! camera behind an extra linear polarizer, 10 labelled exposures × 4 angle files (headerless
//! 8-bit 1224×1024, each still Bayer BG).
//!
//! Settings (docs/RESULTS.md, "Polarization HDR on real data"): linear response (the measured
//! brightness ratios of consecutive frames match the labels within 2 % at codes 20–200); the
//! Bayer samples are treated as grey, merged and reconstructed per sample, and scored after 2×2
//! binning (one R, two G, one B per output pixel, 612×512); ground truth from the noise-optimal
//! merge of each angle over the kept frames, `I₀ = (HDR(L₁)+HDR(L₃) + HDR(L₂)+HDR(L₄))/2`.
//! The two frames whose labels are wrong (110199 µs = the 61222 µs picture, 357046 µs = the
//! 198359 µs one, SOURCE.md) must be found from the data and dropped.

use hdrkit_core::Response;
use hdrkit_io::read_raw;
use hdrkit_polar::AngleCodes;
use hdrkit_repro::{ground_truth, table_ii, SweepFrame, TableParams, TruthParams};
use std::time::Instant;

const LABELS_US: [u32; 10] = [
    1800, 3240, 5832, 10497, 18895, 34012, 61222, 110199, 198359, 357046,
];

fn load(dir: &std::path::Path) -> Vec<SweepFrame> {
    LABELS_US
        .iter()
        .map(|&us| {
            let planes = [0, 45, 90, 135].map(|a| {
                read_raw(&dir.join(format!("{us}_{a}.raw")), 1224, 1024, 8)
                    .unwrap_or_else(|e| panic!("{us}_{a}.raw: {e}"))
            });
            SweepFrame {
                time: us as f64 * 1e-6,
                angles: AngleCodes::new(planes).unwrap(),
                name: format!("{us} µs"),
            }
        })
        .collect()
}

#[test]
fn table_ii_on_the_window_sweep() {
    let Some(data) = hdrkit_core::testdata::dir("polarization_hdr_xie2023") else {
        return;
    };
    let start = Instant::now();
    let frames = load(&data.join("window"));
    let response = Response::linear(8, 1).unwrap();
    let truth = ground_truth(&frames, &response, &TruthParams::default()).unwrap();
    let t_truth = start.elapsed();

    // The clamped exposures are copies of the frame before them, found from the data.
    println!("frame check (measured vs labelled ratio to the previous kept frame):");
    for f in &truth.sweep.frames {
        println!(
            "  {:>10}  nominal {:>6}  measured {:>6}  samples {:>8}  {}",
            f.name,
            f.nominal_ratio.map_or("-".into(), |r| format!("{r:.3}")),
            f.measured_ratio.map_or("-".into(), |r| format!("{r:.3}")),
            f.samples,
            f.duplicate_of.map_or(String::new(), |i| format!(
                "copy of {}: dropped",
                frames[i].name
            ))
        );
    }
    let dropped: Vec<(u32, u32)> = truth
        .sweep
        .frames
        .iter()
        .filter_map(|f| f.duplicate_of.map(|d| (LABELS_US[f.index], LABELS_US[d])))
        .collect();
    assert_eq!(dropped, vec![(110199, 61222), (357046, 198359)]);
    assert_eq!(truth.sweep.kept.len(), 8);
    // The honest labels agree with the data (ratios measured over many values only: the short
    // frames are nearly black).
    for f in &truth.sweep.frames {
        if let (Some(m), Some(n), None) = (f.measured_ratio, f.nominal_ratio, f.duplicate_of) {
            if f.samples >= 200_000 {
                assert!((m / n - 1.0).abs() < 0.03, "{}: {m} vs {n}", f.name);
            }
        }
    }

    for (a, r) in truth.reports.iter().enumerate() {
        println!(
            "  merge {:>3}°: {} values, {} black in every kept frame, {} clipped in every one",
            hdrkit_polar::ANGLES_DEG[a],
            r.pixels,
            r.clipped_low,
            r.clipped_high
        );
    }

    // §III.A on real data: the two polarizer pairs see the same irradiance.
    let codes = truth.model.codes.clone().unwrap();
    let hdr = truth.model.hdr.clone().unwrap();
    println!(
        "model check, |(L1+L3) - (L2+L4)| / mean: per shot {} values median {:.4} p90 {:.4} mean \
         {:.4}; HDR pairs {} values median {:.4} p90 {:.4}",
        codes.samples, codes.median, codes.p90, codes.mean, hdr.samples, hdr.median, hdr.p90
    );
    // Median: the seed reports "less than 3 % on average" for its camera. The tail is the
    // instantaneous-field-of-view error: the four angle files sample the 2×2 polarizer cell at
    // four positions one pixel apart, so along high-contrast edges (branches against the sky)
    // the pairs see different scene points. A wrong pairing of the planes, e.g. (0°+45°) against
    // (90°+135°), differs by ≈ 50 % here (the extra polarizer makes d ≈ 1).
    assert!(codes.samples > 100_000 && codes.median < 0.05 && codes.p90 < 0.3);
    assert!(hdr.median < 0.05 && hdr.p90 < 0.35);

    let params = TableParams {
        bin: true,
        ..Default::default()
    };
    let t1 = Instant::now();
    let table = table_ii(&frames, &truth, &response, &params).unwrap();
    let t_table = t1.elapsed();

    println!("Table II (2x2-binned grey 612x512; baselines on their best channel by PSNR):");
    println!(
        "  {:>10} {:>8} {:>5} {:>8} {:>7} {:>8} {:>7} {:>9}",
        "exposure", "method", "ch", "PSNR", "SSIM", "PU-PSNR", "PU-SSIM", "scale"
    );
    let angle = ["0", "45", "90", "135"];
    for r in &table.rows {
        let o = &r.ours;
        println!(
            "  {:>10} {:>8} {:>5} {:>8.2} {:>7.4} {:>8.2} {:>7.4} {:>9.4}   ({:.1} % valid)",
            r.name,
            "ours",
            "all",
            o.psnr,
            o.ssim,
            o.pu_psnr,
            o.pu_ssim,
            o.scale,
            100.0 * r.ours_valid
        );
        for b in &r.baselines {
            let s = &b.scores;
            println!(
                "  {:>10} {:>8} {:>5} {:>8.2} {:>7.4} {:>8.2} {:>7.4} {:>9.3e}",
                "",
                b.method.name(),
                angle[b.channel],
                s.psnr,
                s.ssim,
                s.pu_psnr,
                s.pu_ssim,
                s.scale
            );
        }
    }
    println!("mean ± std over {} exposures:", table.rows.len());
    for s in &table.summary {
        println!(
            "  {:>8}  PSNR {:.2} ± {:.2}  SSIM {:.3} ± {:.3}  PU-PSNR {:.2} ± {:.2}  PU-SSIM {:.3} ± {:.3}",
            s.method,
            s.psnr.0,
            s.psnr.1,
            s.ssim.0,
            s.ssim.1,
            s.pu_psnr.0,
            s.pu_psnr.1,
            s.pu_ssim.0,
            s.pu_ssim.1
        );
    }
    println!(
        "time: ground truth {:.2} s, table {:.2} s",
        t_truth.as_secs_f64(),
        t_table.as_secs_f64()
    );

    assert_eq!(table.rows.len(), 8);
    // Our reconstruction is in the truth's units already (code/time through the same
    // response): the scale it needs is the radiometric model's error, a few per cent.
    for r in &table.rows {
        assert!(
            (r.ours.scale - 1.0).abs() < 0.2,
            "{}: scale {}",
            r.name,
            r.ours.scale
        );
    }
    // The acceptance: better than the best baseline on every metric at every exposure.
    let losses: Vec<String> = table
        .rows
        .iter()
        .filter(|r| !r.ours_wins())
        .map(|r| {
            format!(
                "{}: ours {:?}, best baselines {:?}",
                r.name,
                r.ours,
                r.best_baseline()
            )
        })
        .collect();
    assert!(losses.is_empty(), "{losses:#?}");
}
