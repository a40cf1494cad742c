//! Issue 7 acceptance on synthetic truth: the layered virtual scene (known depth, HDR textures
//! from the real radiance maps in ../shared/data, a moving object, two viewpoints) through a
//! virtual 8-bit sRGB camera with noise at the seed's 4:1 exposures (a linear 8-bit camera leaves
//! most of this scene in its bottom few codes, where no method can be judged).

use hdrkit_core::{CodeImage, Image, Radiance, Response};
use hdrkit_metrics::{pu21_ssim, LinearHdrDisplay, Pu21Variant};
use hdrkit_simulate::{Camera, Curve};
use hdrkit_stereo::spatial::{spatial_hdr, SpatialHdr, SpatialParams};
use hdrkit_video::{LayeredScene, View};

/// The seed's exposure times (§4: 6.71 ms and four times that).
const SHORT: f64 = 6.71e-3;
const LONG: f64 = 4.0 * SHORT;
const W: usize = 640;
const H: usize = 480;

/// Textures from the real radiance maps, `None` (with a message) when the data is absent.
fn real_textures() -> Option<Vec<Radiance>> {
    let files = [
        ("debevec_memorial", "memorial.hdr"),
        ("opencv_hdr_testdata", "tonemap/image.hdr"),
        (
            "colour_hdri_tests_datasets",
            "colour_hdri/recovery/IMG_2601_Blend.exr",
        ),
    ];
    files
        .iter()
        .map(|(dir, file)| {
            let d = hdrkit_core::testdata::dir(dir)?;
            Some(hdrkit_io::read_radiance(&d.join(file)).expect("shared radiance map reads"))
        })
        .collect()
}

/// The camera, its true inverse response, and the factor from scene radiance to the units a
/// merge through that response gives (the response is normalised so the middle code maps to 1).
fn camera() -> (Camera, Response, f32) {
    let camera = Camera {
        curve: Curve::Srgb,
        ..Camera::default()
    };
    let response = camera.inverse_response(3).unwrap();
    // A scene exposure of 1 is the top code, so f⁻¹(255) is the factor.
    let gauge = response.channel(0)[255] as f32;
    (camera, response, gauge)
}

fn scaled(img: &Radiance, k: f32) -> Radiance {
    let data = img.data().iter().map(|v| v * k).collect();
    Radiance::from_vec(img.width(), img.height(), img.channels(), data).unwrap()
}

/// PU21-SSIM of `test` against `truth` through the seed's HDR display (§4.2.1).
fn pu_ssim(truth: &Radiance, test: &Radiance) -> f64 {
    let (r, t) = LinearHdrDisplay::default()
        .apply_pair_srgb(truth, test)
        .unwrap();
    pu21_ssim(&r, &t, Pu21Variant::BandingGlare).unwrap()
}

/// Mean |d − d_true| and the fraction within 1 px over the pixels where `select` holds.
fn disparity_error(
    est: &Image<f32>,
    truth: &Image<f32>,
    select: impl Fn(usize) -> bool,
) -> (f64, f64, usize) {
    let (mut sum, mut within, mut n) = (0.0, 0usize, 0usize);
    for (i, (e, t)) in est.data().iter().zip(truth.data()).enumerate() {
        if select(i) {
            let d = (e - t).abs() as f64;
            sum += d;
            within += (d <= 1.0) as usize;
            n += 1;
        }
    }
    (sum / n.max(1) as f64, within as f64 / n.max(1) as f64, n)
}

/// Median |log2(test/truth)| of the luminance over the pixels where `select` holds.
fn log_error(truth: &Radiance, test: &Radiance, select: impl Fn(usize) -> bool) -> f64 {
    let lum = |p: &[f32]| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    let mut e: Vec<f64> = truth
        .data()
        .chunks_exact(3)
        .zip(test.data().chunks_exact(3))
        .enumerate()
        .filter(|(i, _)| select(*i))
        .map(|(_, (a, b))| ((lum(b).max(1e-9) / lum(a).max(1e-9)) as f64).log2().abs())
        .collect();
    e.sort_by(f64::total_cmp);
    e.get(e.len() / 2).copied().unwrap_or(f64::NAN)
}

struct SpatialCase {
    truth: [hdrkit_video::ViewTruth; 2],
    left: CodeImage,
    right: CodeImage,
    response: Response,
    gauge: f32,
}

fn spatial_case(textures: &[Radiance]) -> SpatialCase {
    let scene = LayeredScene::demo(W, H, textures).unwrap();
    let (camera, response, gauge) = camera();
    let truth = [View::Left, View::Right].map(|v| scene.render(v, 0.0).unwrap());
    // The seed's rig: the left camera long, the right short, at the same instant.
    let left = camera.expose(&truth[0].radiance, LONG, 0).unwrap();
    let right = camera.expose(&truth[1].radiance, SHORT, 0).unwrap();
    SpatialCase {
        truth,
        left,
        right,
        response,
        gauge,
    }
}

/// View `k` (0 left, 1 right) of a result: radiance, disparity, classes.
fn view(h: &SpatialHdr, k: usize) -> (&Radiance, &Image<f32>, &Image<u8>) {
    if k == 0 {
        (&h.left, &h.left_disparity, &h.left_classes)
    } else {
        (&h.right, &h.right_disparity, &h.right_classes)
    }
}

fn run(case: &SpatialCase, params: &SpatialParams) -> SpatialHdr {
    spatial_hdr(&case.left, LONG, &case.right, SHORT, &case.response, params).unwrap()
}

#[test]
fn spatial_mode_beats_the_naive_matcher_and_idp_helps_clipped_regions() {
    let Some(textures) = real_textures() else {
        return;
    };
    let case = spatial_case(&textures);
    let full = run(&case, &SpatialParams::default());
    let naive = run(&case, &SpatialParams::naive());
    let no_consensus = run(
        &case,
        &SpatialParams {
            consensus: None,
            ..SpatialParams::default()
        },
    );
    let no_idp = run(
        &case,
        &SpatialParams {
            propagate: false,
            ..SpatialParams::default()
        },
    );
    for (k, name) in ["left (long)", "right (short)"].into_iter().enumerate() {
        let (hdr, d_full, classes) = view(&full, k);
        let (naive_hdr, d_naive, _) = view(&naive, k);
        let (no_idp_hdr, d_no_idp, _) = view(&no_idp, k);
        let truth = scaled(&case.truth[k].radiance, case.gauge);
        let (ours, base) = (pu_ssim(&truth, hdr), pu_ssim(&truth, naive_hdr));
        let t = &case.truth[k].disparity;
        let class = |c: u8| move |i: usize| classes.data()[i] == c;
        let matchable = disparity_error(d_full, t, class(3));
        let matchable_naive = disparity_error(d_naive, t, class(3));
        let matchable_wta = disparity_error(view(&no_consensus, k).1, t, class(3));
        assert!(
            matchable.0 < matchable_wta.0,
            "{name}: the neighbour consensus lowers the matched error: {:.2} vs {:.2} px",
            matchable.0,
            matchable_wta.0
        );
        eprintln!(
            "{name}: matchable without the consensus {:.2} px, {:.1}% within 1 px",
            matchable_wta.0,
            100.0 * matchable_wta.1
        );
        let clipped = disparity_error(d_full, t, class(2));
        let clipped_no_idp = disparity_error(d_no_idp, t, class(2));
        let clipped_naive = disparity_error(d_naive, t, class(2));
        let rad = [hdr, no_idp_hdr, naive_hdr].map(|h| log_error(&truth, h, class(2)));
        eprintln!(
            "{name}: PU21-SSIM {ours:.4} (naive {base:.4}); disparity error, matchable {} px: \
             mean {:.2} px, {:.1}% within 1 px (naive {:.2} px, {:.1}%); clipped here {} px: \
             IDP {:.2} px, {:.1}% within 1 px; without IDP {:.2} px, {:.1}%; naive {:.2} px; \
             radiance there, median |log2|: IDP {:.3}, without {:.3}, naive {:.3}",
            matchable.2,
            matchable.0,
            100.0 * matchable.1,
            matchable_naive.0,
            100.0 * matchable_naive.1,
            clipped.2,
            clipped.0,
            100.0 * clipped.1,
            clipped_no_idp.0,
            100.0 * clipped_no_idp.1,
            clipped_naive.0,
            rad[0],
            rad[1],
            rad[2],
        );
        assert!(
            ours > base,
            "{name}: PU21-SSIM {ours} does not beat the naive matcher's {base}"
        );
        assert!(
            matchable.2 > 0 && clipped.2 > 0,
            "{name}: the scene has both classes"
        );
        assert!(
            matchable.1 > 0.8,
            "{name}: matchable regions {:.3} within 1 px",
            matchable.1
        );
        // IDP gives clipped regions their neighbours' disparity: closer to the truth than a
        // match on no texture, and a better radiance there. (Where a clipped object is nearer
        // than everything around it, as the demo's lamp is, that disparity stays too small: the
        // seed's own caveat for IDP, §3.4.3.1.)
        assert!(
            clipped.0 < 0.9 * clipped_no_idp.0,
            "{name}: IDP {:.2} px vs {:.2} px without",
            clipped.0,
            clipped_no_idp.0
        );
        // In the long view the clipped regions are highlights, and the short view holds them:
        // the better disparity gives better radiance. In the short view they are shadows so
        // dark that even a perfectly aligned long exposure is noise there (median |log2| 0.70
        // on this scene), so only the disparity is judged.
        if k == 0 {
            assert!(
                rad[0] < rad[1],
                "{name}: radiance in clipped regions {} vs {} without IDP",
                rad[0],
                rad[1]
            );
        }
    }
}

#[test]
fn exposure_pair_study_scores_every_pair_in_both_modes() {
    use hdrkit_stereo::{pair_study, PairStudy, Series};
    let Some(textures) = real_textures() else {
        return;
    };
    let scene = LayeredScene::demo(320, 240, &textures).unwrap();
    let (camera, response, gauge) = camera();
    let truth = [View::Left, View::Right].map(|v| scene.render(v, 0.0).unwrap().radiance);
    // Six exposures a stop apart around the seed's pair.
    let times: Vec<f64> = (0..6).map(|k| SHORT / 2.0 * 2f64.powi(k)).collect();
    let shoot = |r: &Radiance| -> Vec<CodeImage> {
        times
            .iter()
            .enumerate()
            .map(|(k, &t)| camera.expose(r, t, k as u64).unwrap())
            .collect()
    };
    let (left, right) = (shoot(&truth[0]), shoot(&truth[1]));
    let reference = scaled(&truth[1], gauge);
    let score = |r: &Radiance, t: &Radiance| Ok(pu_ssim(r, t));
    let study = pair_study(
        &Series {
            left: &left,
            right: &right,
            times: &times,
        },
        &response,
        &SpatialParams::default(),
        &reference,
        &score,
        &|_, _| {},
    )
    .unwrap();
    for (name, table) in [("temporal", &study.temporal), ("spatial", &study.spatial)] {
        let filled = table.iter().flatten().filter(|v| v.is_some()).count();
        assert_eq!(filled, 15, "{name}: one score per pair");
        assert!(table
            .iter()
            .enumerate()
            .all(|(i, row)| row[..=i].iter().all(Option::is_none)));
    }
    let (ti, tj, ts) = PairStudy::best(&study.temporal, true).unwrap();
    let (si, sj, ss) = PairStudy::best(&study.spatial, true).unwrap();
    eprintln!(
        "best temporal pair {:.2}/{:.2} ms: {ts:.4}; best spatial pair {:.2}/{:.2} ms: {ss:.4}",
        1e3 * times[ti],
        1e3 * times[tj],
        1e3 * times[si],
        1e3 * times[sj]
    );
    // On a still scene the temporal pair is aligned by construction: it cannot lose (§4.2.3).
    assert!(ts >= ss, "temporal {ts} vs spatial {ss}");
    // Both exposures matter: the widest pair beats the narrowest one at the dark end.
    let (wide, narrow) = (study.temporal[0][5].unwrap(), study.temporal[0][1].unwrap());
    assert!(wide > narrow, "pair (0,5) {wide} vs (0,1) {narrow}");
    let bad = Series {
        left: &left[..3],
        right: &right,
        times: &times,
    };
    assert!(pair_study(
        &bad,
        &response,
        &SpatialParams::default(),
        &reference,
        &score,
        &|_, _| {}
    )
    .is_err());
}

#[test]
fn temporal_mode_with_motion_compensation_beats_without_in_the_moving_region() {
    use hdrkit_stereo::{temporal_hdr, MotionParams, TemporalParams};
    let Some(textures) = real_textures() else {
        return;
    };
    let scene = LayeredScene::demo(W, H, &textures).unwrap();
    let (camera, response, gauge) = camera();
    // The right camera alternating short and long exposures at 30 frames per second.
    let n = 8;
    let starts: Vec<f64> = (0..n).map(|f| f as f64 / 30.0).collect();
    let times: Vec<f64> = (0..n).map(|f| [SHORT, LONG][f % 2]).collect();
    let truth: Vec<_> = starts
        .iter()
        .map(|&t| scene.render(View::Right, t).unwrap())
        .collect();
    let frames: Vec<CodeImage> = (0..n)
        .map(|f| {
            camera
                .expose(&truth[f].radiance, times[f], f as u64)
                .unwrap()
        })
        .collect();
    let run = |compensate: bool| {
        let params = TemporalParams {
            motion: MotionParams {
                compensate,
                ..MotionParams::default()
            },
            ..TemporalParams::default()
        };
        temporal_hdr(&frames, &times, 2, &response, &params).unwrap()
    };
    let (with, without) = (run(true), run(false));
    assert_eq!(with.len(), n, "one HDR frame per input frame");
    assert!(
        with.iter().enumerate().all(|(f, h)| h.index == f),
        "in input order"
    );
    let (mut moving_with, mut moving_without) = (0.0, 0.0);
    let (mut still, mut still_without) = (0.0, 0.0);
    for f in 0..n {
        let t = scaled(&truth[f].radiance, gauge);
        let moving = |i: usize| truth[f].moving.data()[i];
        moving_with += log_error(&t, &with[f].radiance, moving) / n as f64;
        moving_without += log_error(&t, &without[f].radiance, moving) / n as f64;
        still += log_error(&t, &with[f].radiance, |i| !moving(i)) / n as f64;
        still_without += log_error(&t, &without[f].radiance, |i| !moving(i)) / n as f64;
    }
    eprintln!(
        "temporal mode, {n} frames of the right view: moving object median |log2| {moving_with:.4} \
         with motion compensation, {moving_without:.4} without; still background {still:.4} \
         ({still_without:.4} without)"
    );
    assert!(moving_with < 0.5 * moving_without);
    // The still background (mostly dark at these exposures of a linear 8-bit camera, hence
    // its error) is merged as it is: compensation must not disturb it.
    assert!(
        (still - still_without).abs() < 0.01,
        "still regions: {still} with compensation, {still_without} without"
    );
}
