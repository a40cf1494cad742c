//! No transition artefacts and no unphysical responses: around every frame's clip contour the
//! default merge is no noisier in chroma than the Debevec merge (frobisher's JPEGs, synthetic JPEG
//! stacks), and every calibration method's response is positive and non-decreasing.

use hdrkit_calibrate::{calibrate, calibrate_auto, validity, AutoParams, Method};
use hdrkit_core::ExposureStack;
use hdrkit_fidelity::artefacts::transition_chroma_noise;
use hdrkit_fidelity::synthetic::{grid, render, GridSize};
use hdrkit_merge::{merge, MergeMethod, MergeParams};

fn frobisher() -> Option<ExposureStack> {
    let dir = hdrkit_core::testdata::dir("colour_hdri_tests_datasets/frobisher_001")?;
    let rows: Vec<_> = [
        ("IMG_2600.jpg", 0.125),
        ("IMG_2601.jpg", 1.0),
        ("IMG_2602.jpg", 8.0),
    ]
    .iter()
    .map(|(f, t)| (dir.join(f), *t))
    .collect();
    Some(hdrkit_io::load_stack(&rows).unwrap())
}

/// (default merge, Debevec merge) chroma noise in the clip band, both through the default
/// (automatic) calibration.
fn noise_pair(stack: &ExposureStack) -> (f64, f64) {
    let none = &hdrkit_core::no_progress;
    let auto = calibrate_auto(stack, &AutoParams::default(), none).unwrap();
    let r = &auto.calibration.response;
    let default = merge(stack, r, &MergeMethod::default(), None, none).unwrap();
    let debevec = merge(
        stack,
        r,
        &MergeMethod::Debevec(MergeParams::default()),
        None,
        none,
    )
    .unwrap();
    (
        transition_chroma_noise(stack, &default.radiance).unwrap(),
        transition_chroma_noise(stack, &debevec.radiance).unwrap(),
    )
}

#[test]
fn frobisher_has_no_speckle_where_the_long_exposure_clips() {
    let Some(stack) = frobisher() else { return };
    let (d, b) = noise_pair(&stack);
    println!("frobisher chroma noise in the clip band: default {d:.5}, debevec merge {b:.5}");
    assert!(d <= b, "default {d} vs debevec {b}");
}

#[test]
fn synthetic_jpeg_stacks_have_no_speckle_at_clip_contours() {
    let cases: Vec<_> = grid(GridSize::Quick)
        .into_iter()
        .filter(|c| c.jpeg.is_some())
        .collect();
    assert!(cases.len() >= 4);
    for c in &cases {
        let r = render(c).unwrap();
        let (d, b) = noise_pair(&r.stack);
        println!("{}: default {d:.5}, debevec merge {b:.5}", c.describe());
        assert!(d <= b, "{}: default {d} vs debevec {b}", c.describe());
    }
}

#[test]
fn every_method_gives_a_physically_valid_response() {
    let mut stacks: Vec<ExposureStack> = frobisher().into_iter().collect();
    if let Some(dir) = hdrkit_core::testdata::dir("opencv_hdr_testdata/exposures") {
        let rows = hdrkit_io::read_exposure_list(&dir.join("exposures.txt")).unwrap();
        stacks.push(hdrkit_io::load_stack(&rows).unwrap());
    }
    stacks.extend(
        grid(GridSize::Quick)
            .iter()
            .take(6)
            .map(|c| render(c).unwrap().stack),
    );
    let methods = [
        Method::Debevec(Default::default()),
        Method::opencv_debevec(),
        Method::Robertson(Default::default()),
        Method::Mitsunaga(Default::default()),
    ];
    for s in &stacks {
        for m in &methods {
            let cal = calibrate(s, m, &hdrkit_core::no_progress).unwrap();
            let problems = validity::check(&cal.response, s).unwrap();
            assert!(problems.is_empty(), "{}: {problems:?}", m.label());
        }
    }
}
