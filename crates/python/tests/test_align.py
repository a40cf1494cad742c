"""Alignment, deghosting and stack checks against the CLI's bytes and numbers on the same files,
against the shifts a synthetic hand-held bracket was cut with, and against a moving object's known
positions; plus the errors for what they cannot take."""

import json
import re
import subprocess

import numpy as np
import pytest

import hdrkit

W, H = 256, 192
# Where each frame was cut from the larger scene: the camera moved by (5, -3) px for the first
# exposure and by (-4, 6) px for the last, so those frames need the opposite shifts.
CORNERS = [(25, 17), (20, 20), (20, 20), (20, 20), (16, 26)]
SHIFTS = [(5, -3), (0, 0), (0, 0), (0, 0), (-4, 6)]


def run(cli, *args):
    done = subprocess.run([cli, "--threads", "2", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


def write_stack(folder, images, times):
    """PNG files of the frames and the --times argument for them."""
    paths = []
    for i, img in enumerate(images):
        p = folder / f"frame_{i}.png"
        hdrkit.write(p, img)
        paths.append(p)
    return paths, ",".join(repr(float(t)) for t in times)


@pytest.fixture(scope="module")
def shifted(tmp_path_factory):
    """A hand-held bracket: five virtual-camera exposures cut at CORNERS, the camera's true
    response (read back from its CSV, so that the CLI and the package use the same numbers)."""
    sim = hdrkit.simulate(scene="window", width=300, height=240, frames=5, seed=1)
    images = [np.ascontiguousarray(img[y:y + H, x:x + W]) for img, (x, y) in zip(sim.images, CORNERS)]
    d = tmp_path_factory.mktemp("shifted")
    hdrkit.write_response(d / "response.csv", sim.response)
    return d, images, sim.times, hdrkit.read_response(d / "response.csv")


def test_align_recovers_the_shifts_and_equals_the_cli_aligned_merge(cli, shifted, tmp_path):
    d, images, times, response = shifted
    a = hdrkit.align(images, times, max_bits=5)
    assert a.shifts == SHIFTS
    assert a.reference == 2
    # Cropped to what every shifted frame covers: 4 + 5 px wide and 3 + 6 px high are lost.
    assert a.origin == (5, 6)
    assert all(img.shape == (H - 9, W - 9, 3) and img.dtype == np.uint8 for img in a.images)
    # The reference frame is only cropped.
    assert np.array_equal(a.images[2], images[2][6:H - 3, 5:W - 4])

    paths, ts = write_stack(tmp_path, images, times)
    pfm = tmp_path / "cli.pfm"
    done = run(cli, "merge", "--align", "mtb", "--align-bits", 5, "--response", d / "response.csv",
               "--times", ts, *paths, "-o", pfm)
    said = re.search(r"shifts ((?:\(-?\d+,-?\d+\) ?)+)", done.stderr).group(1)
    assert said.split() == [f"({x},{y})" for x, y in a.shifts]
    ours = tmp_path / "py.pfm"
    hdrkit.write(ours, hdrkit.merge(a.images, times, response).radiance)
    assert ours.read_bytes() == pfm.read_bytes()

    # Without cropping the size is kept and the CLI's --no-crop agrees too.
    full = hdrkit.align(images, times, max_bits=5, crop=False)
    assert full.origin == (0, 0) and full.images[0].shape == images[0].shape
    assert full.shifts == SHIFTS
    run(cli, "merge", "--align", "mtb", "--align-bits", 5, "--no-crop", "--response",
        d / "response.csv", "--times", ts, *paths, "-o", pfm)
    hdrkit.write(ours, hdrkit.merge(full.images, times, response).radiance)
    assert ours.read_bytes() == pfm.read_bytes()


def test_align_options_and_channel_order(shifted):
    _, images, times, _ = shifted
    # OpenCV's variant (decimated pyramid, medians, every frame to the reference): right where
    # the median is well exposed, wrong on the mostly clipped longest exposure (measured: (0, -12)),
    # as the library documents of Threshold::Median; each option alone changes that frame too.
    cv = hdrkit.align(images, times, max_bits=5, pyramid="decimate", threshold="median", chain=False)
    assert cv.shifts[:4] == SHIFTS[:4] and cv.shifts[4] != SHIFTS[4]
    for option in [{"threshold": "median"}, {"chain": False}]:
        assert hdrkit.align(images, times, max_bits=5, **option).shifts[4] != SHIFTS[4], option
    # Another reference: shifts are relative to it.
    a = hdrkit.align(images, times, max_bits=5, reference=0)
    assert a.reference == 0 and a.shifts[0] == (0, 0) and a.shifts[2] == (-5, 3)
    # Without times the frames are taken in the order given.
    assert hdrkit.align(images, max_bits=5).shifts == SHIFTS
    # BGR in, BGR out, same shifts.
    bgr = hdrkit.align([np.ascontiguousarray(i[..., ::-1]) for i in images], times, max_bits=5,
                       channel_order="bgr")
    rgb = hdrkit.align(images, times, max_bits=5)
    assert bgr.shifts == rgb.shifts
    assert all(np.array_equal(b[..., ::-1], r) for b, r in zip(bgr.images, rgb.images))


def test_align_errors(shifted):
    _, images, times, _ = shifted
    with pytest.raises(TypeError, match="uint8 or uint16"):
        hdrkit.align([i.astype(np.float32) for i in images], times)
    with pytest.raises(TypeError, match="unexpected keyword argument align_bits"):
        hdrkit.align(images, times, align_bits=5)
    with pytest.raises(ValueError, match="pyramid"):
        hdrkit.align(images, times, pyramid="gaussian")
    with pytest.raises(ValueError, match="threshold"):
        hdrkit.align(images, times, threshold="mean")
    with pytest.raises(ValueError, match="5 images with 4 exposure times"):
        hdrkit.align(images, times[:4])
    # 6 bits need frames of at least 128 px on each side... 7 need 256: these are 192 high.
    with pytest.raises(hdrkit.HdrkitError, match="max_bits"):
        hdrkit.align(images, times, max_bits=7)
    with pytest.raises(hdrkit.HdrkitError):
        hdrkit.align(images, times, reference=9)


# A moving object: a square of radiance OBJECT that moves 14 px right per exposure across a
# flat strip of radiance BACKGROUND (well exposed in every frame), on the virtual camera's chart.
OBJECT, BACKGROUND, SIDE, STEP, Y0, X0 = 0.43, 0.1, 16, 14, 40, 20
STRIP = slice(Y0 - 8, Y0 + SIDE + 8)


def square(i):
    """The rows and columns the object covers in exposure i."""
    return slice(Y0, Y0 + SIDE), slice(X0 + STEP * i, X0 + STEP * i + SIDE)


@pytest.fixture(scope="module")
def moving():
    """Five exposures one stop apart of a static scene with a moving square, each rendered by the
    virtual camera from its own radiance map; the camera's true response; each frame's truth."""
    base = hdrkit.simulate(scene="chart", width=128, height=96, seed=2,
                           times=[0.39 * 2.0 ** k for k in (-2, -1, 0, 1, 2)])
    scene = base.radiance.copy()
    scene[STRIP] = BACKGROUND
    images, truths = [], []
    for i, t in enumerate(base.times):
        r = scene.copy()
        r[square(i)] = OBJECT
        truths.append(r)
        images.append(hdrkit.simulate(r, times=[t], seed=10 + i).images[0])
    return images, base.times, base.response, truths


def test_deghost_finds_the_moving_object_and_merge_equals_the_cli(cli, moving, tmp_path):
    images, times, response, truths = moving
    g = hdrkit.deghost(images, times, response)
    ref = g.reference
    assert len(g.masks) == 5 and all(m.shape == (96, 128) and m.dtype == np.uint8 for m in g.masks)
    assert np.all(g.masks[ref] == 1) and g.rejected_pixels[ref] == 0
    assert [int((m == 0).sum()) for m in g.masks] == g.rejected_pixels
    assert all(i >= 0 for i in g.inconsistent_pixels)
    assert len(g.noise_scale) == 3 and all(s >= 1 for s in g.noise_scale)
    away = np.ones((96, 128), bool)
    away[STRIP] = False
    for j in set(range(5)) - {ref}:
        # Left out where the frame saw the object and the reference did not, and the other way
        # round (measured: all of it).
        for k in (j, ref):
            region = np.zeros((96, 128), bool)
            region[square(k)] = True
            other = np.zeros_like(region)
            other[square(ref if k == j else j)] = True
            region &= ~other
            left_out = (g.masks[j][region] == 0).mean()
            assert left_out > 0.9, (j, k, left_out)
        # Away from the strip the object moves in, nothing moved (measured: nothing left out).
        assert (g.masks[j][away] == 0).mean() < 0.02, j

    # merge(deghost=True) is hdrkit merge --deghost, and merge(masks=...) with the default masks.
    csv = tmp_path / "response.csv"
    hdrkit.write_response(csv, response)
    response = hdrkit.read_response(csv)
    paths, ts = write_stack(tmp_path, images, times)
    pfm = tmp_path / "cli.pfm"
    run(cli, "merge", "--deghost", "--response", csv, "--times", ts, *paths, "-o", pfm)
    merged = hdrkit.merge(images, times, response, deghost=True)
    ours = tmp_path / "py.pfm"
    hdrkit.write(ours, merged.radiance)
    assert ours.read_bytes() == pfm.read_bytes()
    g = hdrkit.deghost(images, times, response)
    by_masks = hdrkit.merge(images, times, response, masks=g.masks)
    assert np.array_equal(by_masks.radiance, merged.radiance)

    # The deghosted map shows the strip as the reference saw it (measured: 90th percentile of
    # |log2 error| 0.03); the plain merge a blend of every position (median 0.45).
    plain = hdrkit.merge(images, times, response).radiance
    band = (slice(Y0, Y0 + SIDE), slice(X0, X0 + STEP * 4 + SIDE))

    def log2_error(m):
        e = np.log2(m[STRIP] / truths[g.reference][STRIP])
        e -= np.median(e[:6])  # the merge's units: one scale, fitted on the static strip
        return np.abs(e[8:8 + SIDE, band[1]])

    assert np.percentile(log2_error(merged.radiance), 90) < 0.1
    assert np.median(log2_error(plain)) > 0.3


def test_deghost_and_masks_errors(moving):
    images, times, response, _ = moving
    with pytest.raises(hdrkit.HdrkitError, match="k "):
        hdrkit.deghost(images, times, response, k=-1.0)
    with pytest.raises(hdrkit.HdrkitError, match="min_neighbours"):
        hdrkit.deghost(images, times, response, min_neighbours=10)
    with pytest.raises(TypeError, match="unexpected keyword argument sigma"):
        hdrkit.deghost(images, times, response, sigma=2)
    with pytest.raises(TypeError, match="float64"):
        hdrkit.deghost(images, times, response.astype(np.float32))
    ones = [np.ones((96, 128), np.uint8)] * 5
    # BGR in: the same masks, the noise scales in BGR order.
    rgb = hdrkit.deghost(images, times, response, fit_noise=True)
    bgr = hdrkit.deghost([np.ascontiguousarray(i[..., ::-1]) for i in images], times,
                         np.ascontiguousarray(response[:, ::-1]), channel_order="bgr")
    assert all(np.array_equal(a, b) for a, b in zip(rgb.masks, bgr.masks))
    assert bgr.noise_scale == rgb.noise_scale[::-1] and bgr.reference == rgb.reference
    # Options reach the library: a wider tolerance leaves less out, another reference wins.
    wide = hdrkit.deghost(images, times, response, k=30.0)
    assert sum(wide.rejected_pixels) < sum(rgb.rejected_pixels)
    assert hdrkit.deghost(images, times, response, reference=0).reference == 0
    with pytest.raises(ValueError, match="exclude each other"):
        hdrkit.merge(images, times, response, deghost=True, masks=ones)
    with pytest.raises(TypeError, match=r"masks\[0\]: expected a uint8"):
        hdrkit.merge(images, times, response, masks=[m.astype(bool) for m in ones])
    with pytest.raises(ValueError, match=r"masks\[0\]: expected one H×W mask"):
        hdrkit.merge(images, times, response, masks=[np.ones((96, 128, 3), np.uint8)] * 5)
    with pytest.raises(hdrkit.HdrkitError, match="4 masks for 5 frames"):
        hdrkit.merge(images, times, response, masks=ones[:4])
    with pytest.raises(hdrkit.HdrkitError, match="mask 0 is 64x96x1"):
        hdrkit.merge(images, times, response, masks=[np.ones((96, 64), np.uint8)] * 5)
    # All-ones masks leave nothing out.
    assert np.array_equal(hdrkit.merge(images, times, response, masks=ones).radiance,
                          hdrkit.merge(images, times, response).radiance)


@pytest.fixture(scope="module")
def small_stack(tmp_path_factory):
    sim = hdrkit.simulate(scene="chart", width=96, height=64, seed=4,
                          times=[0.39 * 2.0 ** k for k in (-2, -1, 0, 1, 2)])
    d = tmp_path_factory.mktemp("check")
    paths, ts = write_stack(d, sim.images, sim.times)
    hdrkit.write_response(d / "response.csv", sim.response)
    return d, paths, ts, sim.images, sim.times, hdrkit.read_response(d / "response.csv")


@pytest.mark.parametrize("args,kwargs", [
    (["--response", "response.csv"], {"response": True}),
    (["--response", "response.csv", "--merge", "debevec", "--weight", "triangle"],
     {"response": True, "merge": "debevec", "weight": "triangle"}),
    (["--calibration", "debevec"], {"calibration": "debevec"}),
    (["--calibration", "debevec", "--merge", "debevec", "--weight", "gaussian", "--samples", "100"],
     {"calibration": "debevec", "merge": "debevec", "weight": "gaussian", "samples": 100}),
    (["--calibration", "robertson", "--merge", "robertson", "--max-iter", "5"],
     {"calibration": "robertson", "merge": "robertson", "max_iter": 5}),
    ([], {}),
])
def test_check_stack_equals_the_cli_json(cli, small_stack, args, kwargs):
    d, paths, ts, images, times, response = small_stack
    args = [d / a if a == "response.csv" else a for a in args]
    theirs = json.loads(run(cli, "--json", "check-stack", *args, "--times", ts, *paths).stdout)
    if kwargs.pop("response", False):
        kwargs["response"] = response
    ours = hdrkit.check_stack(images, times, **kwargs)
    assert ours.merge == theirs["merge"] and ours.calibration == theirs["calibration"]
    assert len(ours.frames) == len(theirs["frames"]) == 5
    for o, t in zip(ours.frames, theirs["frames"]):
        assert (o["frame"], o["time"], o["values"]) == (t["frame"], t["time"], t["values"])
        assert o["psnr_db"] == t["psnr_db"] and o["mean_abs_code_error"] == t["mean_abs_code_error"]
        assert o["name"] == f"images[{o['frame']}]"
    assert ours.mean_psnr_db == theirs["mean_psnr_db"]
    assert ours.mean_abs_code_error == theirs["mean_abs_code_error"]


def test_check_stack_is_near_perfect_with_the_true_response_and_refuses_what_does_not_apply(small_stack):
    _, _, _, images, times, response = small_stack
    c = hdrkit.check_stack(images, times, response)
    assert c.calibration == "given" and c.merge == "noise-optimal"
    # The true response and a noise-optimal merge predict the inner frames (one stop from a
    # neighbour on each side) within about a code (measured: 1.02..1.15 codes, 44.3..45.4 dB).
    assert all(f["mean_abs_code_error"] < 1.5 and f["psnr_db"] > 40 for f in c.frames[1:4]), c.frames
    narrow = hdrkit.check_stack(images, times, response, well_exposed=(0.2, 0.8))
    assert all(n["values"] < f["values"] for n, f in zip(narrow.frames, c.frames))
    with pytest.raises(TypeError, match="unexpected keyword argument calibration"):
        hdrkit.check_stack(images, times, response, calibration="debevec")
    with pytest.raises(TypeError, match="unexpected keyword argument method"):
        hdrkit.check_stack(images, times, method="debevec")
    with pytest.raises(hdrkit.HdrkitError, match="weight"):
        hdrkit.check_stack(images, times, response, weight="hat")  # noise-optimal takes none
    with pytest.raises(ValueError, match="calibration"):
        hdrkit.check_stack(images, times, calibration="nope")
    with pytest.raises(hdrkit.HdrkitError, match="at least 3 exposures"):
        hdrkit.check_stack(images[:2], times[:2], response)


def test_real_bracket_with_known_shifts_equals_the_cli(cli, shared_data, tmp_path):
    """Frobisher (colour-hdri's test bracket, 3 JPEGs on a tripod, 1/8, 1 and 8 s) cut as if the
    camera had moved: the shifts are recovered, and align + merge(deghost=True) with the stack's
    own automatic calibration is `hdrkit merge --align mtb --deghost` to the byte."""
    d = shared_data / "colour_hdri_tests_datasets/frobisher_001"
    if not d.is_dir():
        pytest.skip(f"SKIPPED: {d} is absent")
    full = [hdrkit.read(d / f"IMG_260{i}.jpg") for i in range(3)]
    times = [0.125, 1.0, 8.0]
    corners, w, h = [(24, 10), (20, 20), (12, 25)], 600, 390
    images = [np.ascontiguousarray(im[y:y + h, x:x + w]) for im, (x, y) in zip(full, corners)]
    a = hdrkit.align(images, times)
    assert a.shifts == [(4, -10), (0, 0), (-8, 5)] and a.reference == 1 and a.origin == (4, 5)
    paths, ts = write_stack(tmp_path, images, times)
    pfm = tmp_path / "cli.pfm"
    run(cli, "merge", "--align", "mtb", "--deghost", "--times", ts, *paths, "-o", pfm)
    ours = tmp_path / "py.pfm"
    hdrkit.write(ours, hdrkit.merge(a.images, times, deghost=True).radiance)
    assert ours.read_bytes() == pfm.read_bytes()


def test_check_stack_on_the_memorial_series_equals_the_cli(cli, shared_data, tmp_path):
    """Six of OpenCV's memorial exposures (1/8 .. 4 s), a 160 × 120 crop, each predicted from
    the others with a Debevec calibration of the other five and a Debevec merge."""
    d = shared_data / "opencv_hdr_testdata/exposures"
    if not d.is_dir():
        pytest.skip(f"SKIPPED: {d} is absent")
    images = [np.ascontiguousarray(hdrkit.read(d / f"memorial{i:02d}.png")[300:420, 160:320]) for i in range(3, 9)]
    times = [1 / 2.0 ** (i - 5) for i in range(3, 9)]  # list.txt holds 1/t
    paths, ts = write_stack(tmp_path, images[::-1], times[::-1])
    theirs = json.loads(run(cli, "--json", "check-stack", "--calibration", "debevec", "--merge", "debevec",
                            "--times", ts, *paths).stdout)
    ours = hdrkit.check_stack(images[::-1], times[::-1], calibration="debevec", merge="debevec")
    assert [(f["psnr_db"], f["mean_abs_code_error"], f["values"]) for f in ours.frames] == \
        [(f["psnr_db"], f["mean_abs_code_error"], f["values"]) for f in theirs["frames"]]
    assert (ours.mean_psnr_db, ours.mean_abs_code_error) == (theirs["mean_psnr_db"], theirs["mean_abs_code_error"])
    assert ours.mean_psnr_db > 25
