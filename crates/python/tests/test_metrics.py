"""The comparison protocol (PU21, ColorVideoVDP and the rest) against `hdrkit --json compare` on
the same files: every number equal; plus the errors for what it cannot take."""

import json
import math
import subprocess

import numpy as np
import pytest

import hdrkit


def run(cli, *args):
    done = subprocess.run([cli, "--threads", "2", *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done


def cli_compare(cli, ref, test, *args):
    """The CLI's report, less what names the files."""
    r = json.loads(run(cli, "--json", "compare", *args, ref, test).stdout)
    for k in ("command", "reference", "test", "reference_kind", "test_kind"):
        r.pop(k)
    return r


# The SSIM family's means are parallel reductions (hdrkit-metrics' ssim.rs: rayon `reduce` of
# per-row f64 sums), whose order rayon's work stealing changes from run to run: the last bit of
# PU21-SSIM differs between runs of the same binary (measured: 3 in 30 on IMG_2601, and between
# `--threads 2` and `--threads 4`). Those compare to 1e-12; every other number exactly.
SSIM_FAMILY = {"ssim", "ms_ssim", "pu21_ssim", "pu21_ms_ssim"}


def same(ours, theirs, ssim=False):
    """Whether two reports are equal: exactly, but for the SSIM family's last bits."""
    if isinstance(ours, dict):
        return isinstance(theirs, dict) and ours.keys() == theirs.keys() and all(
            same(ours[k], theirs[k], ssim or k in SSIM_FAMILY) for k in ours)
    if isinstance(ours, list):
        return isinstance(theirs, list) and len(ours) == len(theirs) and all(
            same(o, t, ssim) for o, t in zip(ours, theirs))
    if ssim and isinstance(ours, float):
        return ours == pytest.approx(theirs, rel=1e-12, abs=0)
    return ours == theirs and type(ours) is type(theirs)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A virtual camera's true radiance (the reference), a noisy merge of its stack (the test,
    off by the camera's exposure scale) and a tone-mapped picture of it, as arrays and as files
    (lossless: PFM and PNG read back bit for bit)."""
    sim = hdrkit.simulate(scene="window", width=200, height=176, frames=5, seed=3)
    merged = hdrkit.merge(sim.images, sim.times, sim.response).radiance
    picture = hdrkit.tonemap(merged, "reinhard").picture
    d = tmp_path_factory.mktemp("pair")
    files = {"ref": d / "ref.pfm", "test": d / "test.pfm", "picture": d / "picture.png"}
    hdrkit.write(files["ref"], sim.radiance)
    hdrkit.write(files["test"], 0.5 * merged)
    hdrkit.write(files["picture"], picture)
    arrays = {k: hdrkit.read(p) for k, p in files.items()}
    assert np.array_equal(arrays["ref"], sim.radiance) and np.array_equal(arrays["picture"], picture)
    return files, arrays


@pytest.mark.parametrize("args,kwargs", [
    ([], {}),
    (["--fit-scale"], {"fit_scale": True}),
    (["--peak-luminance", "1000"], {"peak_luminance": 1000.0}),
    (["--absolute"], {"absolute": True}),
    (["--seed-display"], {"seed_display": True}),
])
def test_pu21_of_radiance_equals_the_cli(cli, pair, args, kwargs):
    files, a = pair
    theirs = cli_compare(cli, files["ref"], files["test"], "--metric", "pu-psnr,pu-ssim,pu-ms-ssim", *args)
    ours = hdrkit.pu21(a["ref"], a["test"], ms_ssim=True, **kwargs)
    m = theirs["metrics"]
    assert ours.psnr == m["pu21_psnr"]["value"]
    assert same(ours.ssim, m["pu21_ssim"]["value"], ssim=True)
    assert same(ours.ms_ssim, m["pu21_ms_ssim"]["value"], ssim=True)
    assert ours.absolute_scale == theirs["absolute_scale"]
    assert ours.fitted_scale == theirs["fitted_scale"]
    assert 0 < ours.ssim < 1 and 10 < ours.psnr < 100


def test_pu21_of_a_picture_against_radiance_equals_the_cli(cli, pair):
    files, a = pair
    theirs = cli_compare(cli, files["ref"], files["picture"], "--metric", "pu-psnr,pu-ssim",
                         "--display-peak", "200", "--fit-scale")
    ours = hdrkit.pu21(a["ref"], a["picture"], display_peak=200.0, fit_scale=True)
    assert ours.psnr == theirs["metrics"]["pu21_psnr"]["value"]
    assert same(ours.ssim, theirs["metrics"]["pu21_ssim"]["value"], ssim=True)
    assert ours.ms_ssim is None and ours.fitted_scale == theirs["fitted_scale"]
    # Identical luminance: +inf dB (null in the JSON), SSIM 1.
    identical = hdrkit.pu21(a["ref"], a["ref"])
    assert identical.psnr == math.inf and identical.ssim == pytest.approx(1.0)


def test_compare_reports_what_the_cli_reports(cli, pair):
    files, a = pair
    # The radiance defaults (PU21, log and relative errors, dynamic range).
    assert same(hdrkit.compare(a["ref"], a["test"]), cli_compare(cli, files["ref"], files["test"]))
    assert hdrkit.compare(a["ref"], a["test"], ["log", "dr"], range_percentiles=(5.0, 95.0)) == \
        cli_compare(cli, files["ref"], files["test"], "--metric", "log,dr", "--range-percentiles", "5,95")
    # Two pictures: PSNR, SSIM, MS-SSIM on the codes.
    other = np.ascontiguousarray(a["picture"][::-1])
    hdrkit.write(files["picture"].with_name("flipped.png"), other)
    assert same(hdrkit.compare(a["picture"], other),
                cli_compare(cli, files["picture"], files["picture"].with_name("flipped.png")))


def test_cvvdp_equals_the_cli(cli, pair):
    files, a = pair
    theirs = cli_compare(cli, files["ref"], files["test"], "--metric", "cvvdp", "--fit-scale")
    jod = hdrkit.cvvdp(a["ref"], a["test"], fit_scale=True)
    assert jod == theirs["metrics"]["cvvdp"]["jod"]
    assert 0 < jod < 10
    theirs = cli_compare(cli, files["ref"], files["picture"], "--metric", "cvvdp", "--vdp-display", "standard_4k")
    assert hdrkit.cvvdp(a["ref"], a["picture"], vdp_display="standard_4k") == theirs["metrics"]["cvvdp"]["jod"]
    # No difference at all: the top of the scale.
    assert hdrkit.cvvdp(a["ref"], a["ref"]) == pytest.approx(10.0, abs=1e-3)


def test_comparison_errors(pair):
    _, a = pair
    ref, test = a["ref"], a["test"]
    with pytest.raises(TypeError, match="unexpected keyword argument fit"):
        hdrkit.pu21(ref, test, fit=True)
    with pytest.raises(hdrkit.HdrkitError, match="peak"):
        hdrkit.pu21(ref, test, peak=2.0)  # the PSNR peak: PU21's is fixed
    with pytest.raises(hdrkit.HdrkitError, match="vdp_display"):
        hdrkit.pu21(ref, test, vdp_display="standard_4k")
    with pytest.raises(hdrkit.HdrkitError):
        hdrkit.pu21(ref, test, absolute=True, seed_display=True)
    with pytest.raises(hdrkit.HdrkitError, match="positive"):
        hdrkit.cvvdp(ref, test, peak_luminance=-1.0)
    with pytest.raises(ValueError, match="metric"):
        hdrkit.compare(ref, test, ["pu-psnr", "vmaf"])
    with pytest.raises(TypeError, match="reference: expected float32 radiance or a uint8/uint16 picture"):
        hdrkit.pu21(ref.astype(np.float64), test)
    with pytest.raises(TypeError, match="test: expected float32 radiance or a uint8/uint16 picture"):
        hdrkit.pu21(ref, test.astype(np.int32))
    with pytest.raises(ValueError, match="not C-contiguous"):
        hdrkit.pu21(ref, test[:, ::2])
    with pytest.raises(hdrkit.HdrkitError):
        hdrkit.pu21(ref, np.ascontiguousarray(test[:100]))


def test_pu21_and_cvvdp_of_real_radiance_maps_equal_the_cli(cli, shared_data):
    """colour-hdri's highlight-recovery references (IMG_2601 blended and LCHab-recovered, EXR,
    564 × 376): the same numbers as the CLI on the files."""
    d = shared_data / "colour_hdri_tests_datasets/colour_hdri/recovery"
    if not d.is_dir():
        pytest.skip(f"SKIPPED: {d} is absent")
    ref, test = d / "IMG_2601_Blend.exr", d / "IMG_2601_LCHab.exr"
    r, t = hdrkit.read(ref), hdrkit.read(test)
    theirs = cli_compare(cli, ref, test, "--metric", "pu-psnr,pu-ssim,cvvdp", "--peak-luminance", "1000")
    ours = hdrkit.pu21(r, t, peak_luminance=1000.0)
    assert (ours.psnr, ours.absolute_scale) == (theirs["metrics"]["pu21_psnr"]["value"], theirs["absolute_scale"])
    assert same(ours.ssim, theirs["metrics"]["pu21_ssim"]["value"], ssim=True)
    assert hdrkit.cvvdp(r, t, peak_luminance=1000.0) == theirs["metrics"]["cvvdp"]["jod"]
    # BGR arrays in, the same figures.
    bgr = hdrkit.pu21(np.ascontiguousarray(r[..., ::-1]), np.ascontiguousarray(t[..., ::-1]),
                      peak_luminance=1000.0, channel_order="bgr")
    assert bgr.psnr == ours.psnr and same(bgr.ssim, ours.ssim, ssim=True)
    assert same(hdrkit.compare(r, t), cli_compare(cli, ref, test))
