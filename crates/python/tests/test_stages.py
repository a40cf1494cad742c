"""The package against what it must equal: the CLI's bytes on the same inputs, OpenCV-Python on the
same arrays, and clear exceptions for arrays it cannot take."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import hdrkit


def run(cli, *args):
    done = subprocess.run([cli, "--threads", "2", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


@pytest.fixture(scope="module")
def simulated(cli, tmp_path_factory):
    """A virtual camera's stack (hdrkit simulate) as (folder, images, times)."""
    d = tmp_path_factory.mktemp("sim")
    run(cli, "simulate", "--out", d)
    rows = [l.split() for l in (d / "exposures.txt").read_text().splitlines() if l and not l.startswith("#")]
    images = [hdrkit.read(d / f) for f, _ in rows]
    return d, images, [float(t) for _, t in rows]


def test_calibrate_merge_tonemap_equal_the_cli_bytes(cli, simulated, tmp_path):
    d, images, times = simulated
    csv = tmp_path / "response.csv"
    run(cli, "calibrate", "--calibration", "debevec", "--exposures", d / "exposures.txt", "-o", csv)
    cal = hdrkit.calibrate(images, times, method="debevec")
    from_cli = np.loadtxt(csv, delimiter=",", skiprows=1)[:, 1:]
    assert cal.response.shape == (256, 3) and cal.response.dtype == np.float64
    assert np.array_equal(cal.response, from_cli)
    assert cal.method == "debevec" and cal.report["samples"] > 0

    for method in ["noise-optimal", "debevec", "robertson"]:
        pfm = tmp_path / f"cli_{method}.pfm"
        run(cli, "merge", "--method", method, "--response", csv, "--exposures", d / "exposures.txt", "-o", pfm)
        merged = hdrkit.merge(images, times, response=cal.response, method=method)
        assert merged.radiance.dtype == np.float32 and merged.radiance.shape == images[0].shape
        assert (merged.uncertainty is not None) == (method == "noise-optimal")
        ours = tmp_path / f"py_{method}.pfm"
        hdrkit.write(ours, merged.radiance)
        assert ours.read_bytes() == pfm.read_bytes(), method

    png = tmp_path / "cli.png"
    run(cli, "tonemap", "--operator", "reinhard-local", tmp_path / "cli_noise-optimal.pfm", "-o", png)
    picture = hdrkit.tonemap(hdrkit.read(tmp_path / "cli_noise-optimal.pfm"), "reinhard-local").picture
    assert picture.dtype == np.uint8
    assert np.array_equal(picture, hdrkit.read(png))

    # The dynamic range `hdrkit info` reports (1st..99th luminance percentile).
    info = json.loads(run(cli, "--json", "info", tmp_path / "cli_noise-optimal.pfm").stdout)
    dr = hdrkit.dynamic_range(hdrkit.read(tmp_path / "cli_noise-optimal.pfm"))
    assert dr.stops == info["dynamic_range_stops"] and dr.pixels > 0


def test_simulate_equals_the_cli(cli, simulated, tmp_path):
    d, images, times = simulated
    sim = hdrkit.simulate()
    assert len(sim.images) == len(images)
    for ours, theirs in zip(sim.images, images):
        assert np.array_equal(ours, theirs)
    assert sim.times == times
    assert np.array_equal(sim.radiance, hdrkit.read(d / "truth.exr"))
    assert np.array_equal(sim.response, hdrkit.read_response(d / "response_true.csv"))
    small = hdrkit.simulate(scene="chart", width=64, height=48, frames=3, bits=12, seed=3)
    assert small.images[0].shape == (48, 64, 3) and small.images[0].dtype == np.uint16
    assert len(small.times) == 3 and small.response.shape == (4096, 3)
    with pytest.raises(ValueError, match="do not apply to a given radiance map"):
        hdrkit.simulate(sim.radiance, width=10)
    with pytest.raises(ValueError, match="frames does not apply with times"):
        hdrkit.simulate(frames=3, times=[0.1, 1.0])


def test_channel_order_is_the_callers(simulated):
    _, images, times = simulated
    bgr = [np.ascontiguousarray(i[..., ::-1]) for i in images]
    rgb = hdrkit.calibrate(images, times)
    swapped = hdrkit.calibrate(bgr, times, channel_order="bgr")
    assert np.array_equal(rgb.response, swapped.response[:, ::-1])
    m_rgb = hdrkit.merge(images, times, response=rgb.response, method="debevec")
    m_bgr = hdrkit.merge(bgr, times, response=swapped.response, method="debevec", channel_order="bgr")
    assert np.array_equal(m_rgb.radiance, m_bgr.radiance[..., ::-1])


def opencv_stack(shared_data):
    cv2 = pytest.importorskip("cv2", reason="SKIPPED: OpenCV-Python is not installed")
    d = shared_data / "opencv_hdr_testdata" / "exposures"
    if not d.is_dir():
        pytest.skip(f"SKIPPED: {d} is absent")
    rows = [l.split() for l in (d / "list.txt").read_text().splitlines() if l.strip()]
    images = [cv2.imread(str(d / name)) for name, _ in rows]
    times = np.array([1.0 / float(inv) for _, inv in rows], dtype=np.float32)
    return cv2, images, times


def test_calibrate_debevec_matches_opencv_on_the_same_arrays(shared_data):
    # OpenCV's own regression criterion (Photo_CalibrateDebevec): max |ours − theirs| / ours < 0.25
    # over every code and channel, with its settings (70 grid samples, λ 10, the hat weight).
    cv2, images, times = opencv_stack(shared_data)
    theirs = cv2.createCalibrateDebevec(70, 10.0, False).process(images, times)[:, 0, :]
    ours = hdrkit.calibrate(images, times, method="debevec", samples=70, lambda_=10.0,
                            sampling="grid", weight="hat", channel_order="bgr").response
    worst = np.max(np.abs(ours - theirs) / ours)
    print(f"max relative difference to cv2.CalibrateDebevec: {worst:.4f}")
    assert worst < 0.25


def test_merge_debevec_matches_opencv_on_the_same_arrays(shared_data):
    # With OpenCV's response and its weight shared over a pixel's channels, the maps agree to
    # rounding wherever no frame has the channel black or clipped. Where one does, hdrkit leaves
    # that sample out (its weight is 0) while OpenCV still counts it with the pixel's mean weight:
    # a deliberate difference (docs/RESULTS.md), so those values are not compared.
    cv2, images, times = opencv_stack(shared_data)
    response = cv2.createCalibrateDebevec().process(images, times)
    theirs = cv2.createMergeDebevec().process(images, times, response)
    ours = hdrkit.merge(images, times, response=response[:, 0, :].astype(np.float64),
                        method="debevec", weight="hat", shared_weight=True, channel_order="bgr")
    stack = np.stack(images)
    seen = ~((stack == 0) | (stack == 255)).any(axis=0)
    rel = np.abs(ours.radiance - theirs) / theirs
    print(f"cv2.MergeDebevec: {seen.mean():.1%} of values never black or clipped, max relative "
          f"difference there {rel[seen].max():.2e}; median over all {np.median(rel):.2e}")
    assert seen.mean() > 0.5
    assert rel[seen].max() < 1e-4


def test_fuse_mertens_matches_opencv_on_the_same_arrays(shared_data):
    # OpenCV's pyramid, borders and weights: what is left is float rounding (the Rust parity test
    # measured max 1.6e-5 on this stack).
    cv2, images, _ = opencv_stack(shared_data)
    for c, s, e in [(1, 1, 0), (1, 1, 1)]:
        theirs = cv2.createMergeMertens(c, s, e).process(images)
        ours = hdrkit.fuse_mertens(images, opencv=True, exposure=e, channel_order="bgr")
        d = np.abs(ours - theirs)
        print(f"cv2.MergeMertens({c}, {s}, {e}): max |difference| {d.max():.2e}")
        assert ours.dtype == np.float32 and d.max() < 1e-4


def test_clahe_equals_opencv_on_8_and_16_bits(shared_data):
    cv2, images, _ = opencv_stack(shared_data)
    grey = cv2.cvtColor(images[8], cv2.COLOR_BGR2GRAY)
    for image in [grey, (grey.astype(np.uint16) * 257)]:
        for clip, tiles in [(40.0, (8, 8)), (2.0, (4, 6))]:
            theirs = cv2.createCLAHE(clip, tiles).apply(image)
            ours = hdrkit.clahe(image, clip, tiles)
            assert ours.dtype == image.dtype
            assert np.array_equal(ours[..., 0], theirs), (image.dtype, clip, tiles)
    with pytest.raises(ValueError, match="one channel"):
        hdrkit.clahe(images[0])


def test_psnr_and_ssim_match_scikit_image(shared_data):
    skm = pytest.importorskip("skimage.metrics", reason="SKIPPED: scikit-image is not installed")
    _, images, _ = opencv_stack(shared_data)
    ref = images[8]
    rng = np.random.default_rng(0)
    noisy = np.clip(ref + rng.normal(0, 6, ref.shape), 0, 255).astype(np.uint8)
    for test in [noisy, (ref // 16 * 16).astype(np.uint8)]:
        a, b = ref.astype(np.float64), test.astype(np.float64)
        p = skm.peak_signal_noise_ratio(a, b, data_range=255)
        s = skm.structural_similarity(a, b, gaussian_weights=True, sigma=1.5,
                                      use_sample_covariance=False, data_range=255, channel_axis=2)
        print(f"PSNR {hdrkit.psnr(ref, test):.6f} vs {p:.6f}, SSIM {hdrkit.ssim(ref, test):.6f} vs {s:.6f}")
        assert abs(hdrkit.psnr(ref, test) - p) < 1e-3
        assert abs(hdrkit.ssim(ref, test) - s) < 1e-3
    assert hdrkit.ms_ssim(ref, ref) == pytest.approx(1.0)
    assert 0.0 < hdrkit.ms_ssim(ref, noisy) < 1.0
    with pytest.raises(hdrkit.HdrkitError):
        hdrkit.psnr(ref, ref[:100])


def test_polar_stokes_matches_polanalyser(shared_data):
    # polanalyser's Stokes on the planes sampled at its documented cell sites ((0,0) 90°, (0,1)
    # 45°, (1,0) 135°, (1,1) 0°), against ours on the super-pixel split, inside the one-cell
    # frame OpenCV's border handling touches.
    pa = pytest.importorskip("polanalyser", reason="SKIPPED: polanalyser is not installed")
    path = shared_data / "polanalyser" / "polarizer_IMX250MZR.png"
    if not path.is_file():
        pytest.skip(f"SKIPPED: {path} is absent")
    raw = hdrkit.read(path)[..., 0]
    planes = pa.demosaicing(raw, pa.COLOR_PolarMono)
    sites = [(1, 1), (0, 1), (0, 0), (1, 0)]
    sp = [p[r::2, c::2] for p, (r, c) in zip(planes, sites)]
    st = pa.calcStokes(sp, np.deg2rad([0, 45, 90, 135]))
    ours = hdrkit.polar_stokes(raw)
    inner = (slice(1, -1), slice(1, -1))
    for k, name in enumerate(["s0", "s1", "s2"]):
        d = np.abs(getattr(ours, name)[inner] - st[..., k][inner]).max()
        assert d <= 1e-4, (name, d)
    with np.errstate(all="ignore"):
        dolp = pa.cvtStokesToDoLP(st)
    usable = (ours.flags[inner] == 0) & np.isfinite(dolp[inner])
    assert usable.mean() > 0.5
    assert np.abs(ours.dop[inner][usable] - dolp[inner][usable]).max() <= 1e-5
    assert ours.report["valid"] == int((ours.flags & 3 == 0).sum())
    with pytest.raises(hdrkit.HdrkitError, match="even"):
        hdrkit.polar_stokes(raw[:, :-1].copy())


def test_bad_arrays_and_options_are_clear_exceptions(simulated, tmp_path):
    _, images, times = simulated
    with pytest.raises(TypeError, match=r"images\[0\]: expected a uint8 or uint16 numpy array, got an array of float64"):
        hdrkit.merge([i.astype(np.float64) for i in images], times)
    with pytest.raises(TypeError, match="expected a uint8 or uint16 numpy array, got a"):
        hdrkit.calibrate([[1, 2], [3, 4]], [1.0, 2.0])
    with pytest.raises(ValueError, match="not C-contiguous"):
        hdrkit.merge([i[:, ::2] for i in images], times)
    with pytest.raises(ValueError, match="expected an H×W or H×W×C array, got 4 dimensions"):
        hdrkit.merge([i[None] for i in images], times)
    with pytest.raises(ValueError, match="7 images with 6 exposure times"):
        hdrkit.merge(images, times[:6])
    with pytest.raises(TypeError, match="unexpected keyword argument lambda"):
        hdrkit.calibrate(images, times, **{"lambda": 3.0})
    with pytest.raises(hdrkit.HdrkitError, match="weight does not apply to the noise-optimal merge"):
        hdrkit.merge(images, times, weight="hat")
    with pytest.raises(hdrkit.HdrkitError, match="phi does not apply to the reinhard operator"):
        hdrkit.tonemap(np.ones((4, 4, 3), np.float32), "reinhard", phi=3.0)
    with pytest.raises(TypeError, match="expected a float32 numpy array"):
        hdrkit.tonemap(np.ones((4, 4, 3)), "reinhard")
    with pytest.raises(ValueError, match="channel_order"):
        hdrkit.read(tmp_path / "x.png", channel_order="rgba")
    with pytest.raises(hdrkit.HdrkitError, match="x.png"):
        hdrkit.read(tmp_path / "x.png")
    with pytest.raises(ValueError, match="power of two"):
        hdrkit.merge(images, times, response=np.ones((100, 3)), method="debevec")
