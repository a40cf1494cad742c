//! The default pipeline (automatic calibration + noise-optimal merge) against the oracle on a few
//! cameras of the fidelity grid: four response families, 8 and 12 bits, equal and uneven brackets.

use hdrkit_fidelity::synthetic::{grid, score_case, GridSize};
use hdrkit_fidelity::Pipeline;

#[test]
fn the_default_is_near_the_oracle_on_several_cameras() {
    let cases = grid(GridSize::Quick);
    let default = [Pipeline::default_pipeline()];
    for family in ["gamma 2.2", "gamma 2.6", "sigmoid long toe", "log sensor"] {
        for c in cases.iter().filter(|c| c.family == family) {
            let r = score_case(c, &default).unwrap();
            let e = r.errors[0].expect("the default pipeline runs");
            let ratio = e / r.oracle;
            println!(
                "{}: {:.3} % vs oracle {:.3} % ({ratio:.3}), chose {:?}",
                r.case,
                e * 100.0,
                r.oracle * 100.0,
                r.choice
            );
            assert!(ratio < 1.15, "{}: {ratio}", r.case);
            // Every choice is reported.
            assert!(r.choice.is_some());
        }
    }
}

#[test]
fn the_uncertainty_map_is_calibrated_on_several_cameras() {
    // The fraction of values whose true error lies within 1σ and 2σ of the default merge's
    // reported uncertainty: 68 % and 95 % for a Gaussian error. Required: within ±5 points on at
    // least four lossless cameras of the quick grid, 8-bit and 12-bit ones among them, and on no
    // camera a map so pessimistic that over 90 % of the errors lie within 1σ. (Where the recovered
    // response itself is off — the pedestal and steep-sigmoid cameras — coverage falls below 68 %:
    // the model-error term covers that systematic error only in part; docs/RESULTS.md.)
    let cases = grid(GridSize::Quick);
    let default = [Pipeline::default_pipeline()];
    let mut good = Vec::new();
    for c in cases.iter().filter(|c| c.jpeg.is_none()) {
        let r = score_case(c, &default).unwrap();
        let (one, two) = r
            .coverage
            .expect("the default merge reports its uncertainty");
        println!("{}: {one:.3} within 1σ, {two:.3} within 2σ", r.case);
        assert!(one <= 0.9, "{}: {one} {two}", r.case);
        if (one - 0.68).abs() <= 0.05 && (two - 0.95).abs() <= 0.05 {
            good.push(c.bits);
        }
    }
    println!("calibrated on {} cameras", good.len());
    assert!(
        good.len() >= 4 && good.contains(&8) && good.contains(&12),
        "{good:?}"
    );
}
