//! Debevec's own radiance map of his Memorial Church stack as the reference
//! (../shared/data/debevec_memorial, figure as ../shared/peers/memorial_reference.py computes it).

mod common;

use hdrkit::calibrate::{calibrate_debevec, DebevecParams};
use hdrkit::core::{testdata, ExposureStack, Radiance, Response};
use hdrkit::merge::{merge_debevec, MergeParams};

/// OpenCV 5.1's CalibrateDebevec + MergeDebevec on the same 16 files, measured with
/// `python3 ../shared/peers/memorial_reference.py` (median |log2| = 0.18640661).
const OPENCV_FIGURE: f64 = 0.1864;

/// The 16 exposures, Debevec's map (decoded as the peer script decodes it, so the figures are the
/// script's) and hdrkit's default calibration; `None` when the data is absent.
fn memorial() -> Option<(ExposureStack, Radiance, Response)> {
    let dir = testdata::dir("debevec_memorial")?;
    let list = hdrkit::io::read_exposure_list(&dir.join("exposures.txt")).unwrap();
    let stack = hdrkit::io::load_stack(&list).unwrap();
    let reference =
        common::rgbe_centred(&hdrkit::io::read_radiance(&dir.join("memorial.hdr")).unwrap());
    let (response, _) = calibrate_debevec(&stack, &DebevecParams::default()).unwrap();
    Some((stack, reference, response))
}

#[test]
fn our_pipeline_is_no_worse_than_opencv_on_memorial() {
    let Some((stack, reference, response)) = memorial() else {
        return;
    };
    let (map, _) = merge_debevec(
        &stack,
        &response,
        &MergeParams::default(),
        &hdrkit::core::no_progress,
    )
    .unwrap();
    let ours = common::memorial_figure(&map, &reference, &stack);
    eprintln!("memorial median |log2| error: hdrkit {ours:.4}, OpenCV {OPENCV_FIGURE}");
    assert!(
        ours <= OPENCV_FIGURE,
        "hdrkit {ours} vs OpenCV {OPENCV_FIGURE}"
    );
}

/// The linear-domain merges on the same calibration: far below OpenCV's figure.
#[test]
fn linear_merges_beat_opencv_by_far_on_memorial() {
    let Some((stack, reference, response)) = memorial() else {
        return;
    };
    let none = &hdrkit::core::no_progress;
    let robertson = hdrkit::merge::merge_robertson(&stack, &response, &Default::default(), none)
        .unwrap()
        .0;
    let noise =
        hdrkit::merge::merge_noise_optimal(&stack, &response, &Default::default(), None, none)
            .unwrap()
            .radiance;
    let (r, n) = (
        common::memorial_figure(&robertson, &reference, &stack),
        common::memorial_figure(&noise, &reference, &stack),
    );
    eprintln!("memorial median |log2|: Robertson merge {r:.4}, noise-optimal {n:.4}, OpenCV {OPENCV_FIGURE}");
    assert!(
        r < 0.5 * OPENCV_FIGURE && n < 0.5 * OPENCV_FIGURE,
        "{r} {n}"
    );
}
