"""hdrkit.polar against `hdrkit polar` on the same inputs: single-shot HDR radiance (.pfm), DoP/AoP
maps (.pfm) and pictures (.png), angle planes (.png) and Table I (--json), compared exactly; and
the errors bad inputs and options give. (Stokes parity with polanalyser is in test_stages.py.)"""

import json
import subprocess

import numpy as np
import pytest

import hdrkit
from hdrkit import polar


def run(cli, *args):
    out = subprocess.run([cli, *map(str, args)], check=True, capture_output=True, text=True)
    return out.stdout


@pytest.fixture(scope="module")
def mosaic(shared_data):
    """A 128×192 crop of the IMX250MZR mosaic with about 19% saturated pixels (the fill works)."""
    path = shared_data / "polanalyser" / "polarizer_IMX250MZR.png"
    if not path.is_file():
        pytest.skip(f"SKIPPED: {path} is absent")
    return np.ascontiguousarray(hdrkit.read(path)[0:128, 448:640, 0])


@pytest.fixture(scope="module")
def colour_planes(shared_data):
    """Four 96×128 angle planes (0°, 45°, 90°, 135°) of the Xie 2023 colour polarization camera,
    still Bayer (BG, i.e. rggb), at 5.832 ms."""
    d = shared_data / "polarization_hdr_xie2023" / "window"
    paths = [d / f"5832_{a}.raw" for a in (0, 45, 90, 135)]
    if not all(p.is_file() for p in paths):
        pytest.skip(f"SKIPPED: {d} is absent")
    return [np.ascontiguousarray(np.fromfile(p, np.uint8).reshape(1024, 1224)[400:496, 500:628]) for p in paths]


def write_png(path, a):
    hdrkit.write(path, a if a.ndim == 3 else a[..., None])
    return path


@pytest.fixture(scope="module")
def gamma_response():
    z = np.arange(256, dtype=np.float64)
    return ((z + 1) / 256.0) ** 2.2 * 4.0


HDR_CASES = [
    ("eq16", {}, []),
    ("eq13", {"weighting": "noise", "full_well": 9000.0, "read_noise": 3.0},
     ["--weighting", "noise", "--full-well", 9000, "--read-noise", 3]),
    ("hybrid", {"sigma": 0.3, "well_exposed": (0.1, 0.9), "fill_sigma": 4.0, "fill_min_confidence": 0.2},
     ["--sigma", 0.3, "--well-exposed", "0.1,0.9", "--fill-sigma", 4, "--fill-min-confidence", 0.2]),
    ("eq16", {"weighting": "seed", "no_fill": True}, ["--weighting", "seed", "--no-fill"]),
]


@pytest.mark.parametrize("method,options,flags", HDR_CASES)
def test_hdr_equals_the_cli_on_a_mosaic(cli, mosaic, gamma_response, tmp_path, method, options, flags):
    src = write_png(tmp_path / "m.png", mosaic)
    hdrkit.write_response(tmp_path / "r.csv", gamma_response[:, None])
    out = run(cli, "--json", "polar", "hdr", src, "--t0", 0.01, "--response", tmp_path / "r.csv",
              "--method", method, *flags, "-o", tmp_path / "hdr.pfm", "--dop", tmp_path / "dop.png",
              "--aop", tmp_path / "aop.png", "--weight", tmp_path / "w.pfm", "--validity", tmp_path / "v.png")
    h = polar.hdr(mosaic, 0.01, response=gamma_response[:, None], method=method, **options)
    ref = hdrkit.read(tmp_path / "hdr.pfm")
    assert h.radiance.dtype == np.float32 and h.radiance.shape == (64, 96, 1)
    assert np.array_equal(h.radiance, ref, equal_nan=True)
    assert np.array_equal(h.weight, hdrkit.read(tmp_path / "w.pfm")[..., 0])
    assert np.array_equal(h.validity_picture, hdrkit.read(tmp_path / "v.png")[..., 0])
    assert np.array_equal(h.dop_picture(), hdrkit.read(tmp_path / "dop.png"))
    assert np.array_equal(h.aop_picture(), hdrkit.read(tmp_path / "aop.png"))
    report = json.loads(out)
    for k, v in h.report.items():
        assert report[k] == (list(v) if isinstance(v, tuple) else v), k
    assert h.report["method"] == method
    if not options:
        assert h.report["filled"] > 0  # the saturated units borrowed their polarization
    if options.get("no_fill"):
        assert h.report["filled"] == 0 and h.report["clipped_high"] > 0


def test_hdr_equals_the_cli_on_four_colour_planes(cli, colour_planes, tmp_path):
    paths = [write_png(tmp_path / f"a{i}.png", p) for i, p in enumerate(colour_planes)]
    run(cli, "polar", "hdr", *paths, "--colour", "rggb", "--t0", 0.005832, "-o", tmp_path / "hdr.pfm",
        "--dop", tmp_path / "dop.pfm")
    h = polar.hdr(colour_planes, 0.005832, colour="rggb")
    ref = hdrkit.read(tmp_path / "hdr.pfm")
    assert h.radiance.shape == (96, 128, 3)
    assert np.array_equal(h.radiance, ref)
    assert np.array_equal(h.shown_dop, hdrkit.read(tmp_path / "dop.pfm")[..., 0])
    bgr = polar.hdr(tuple(colour_planes), 0.005832, colour="cv:BG", channel_order="bgr")
    assert np.array_equal(bgr.radiance[..., ::-1], ref)


def test_stokes_maps_and_pictures_equal_the_cli(cli, mosaic, tmp_path):
    src = write_png(tmp_path / "m.png", mosaic)
    out = json.loads(run(cli, "--json", "polar", "stokes", src, "--dop", tmp_path / "dop.pfm",
                         "--aop", tmp_path / "aop.pfm"))
    s = polar.stokes(mosaic)
    assert np.array_equal(s.dop, hdrkit.read(tmp_path / "dop.pfm")[..., 0])
    assert np.array_equal(polar.aop(mosaic, degrees=True), hdrkit.read(tmp_path / "aop.pfm")[..., 0])
    assert np.array_equal(polar.dop(mosaic), s.dop) and np.array_equal(polar.aop(mosaic), s.aop)
    assert s.report["valid"] == out["valid"] and s.report["clipped"] == out["clipped"] > 0
    assert s.dynamic_range == out["dynamic_range"]
    assert hdrkit.polar_stokes(mosaic).report == s.report
    run(cli, "polar", "stokes", src, "--dop", tmp_path / "dop.png", "--aop", tmp_path / "aop.png",
        "--max-dop", 0.5)
    assert np.array_equal(polar.dop_picture(s.dop, s.flags, max_dop=0.5), hdrkit.read(tmp_path / "dop.png"))
    assert np.array_equal(polar.aop_picture(s.aop, s.dop, s.flags, max_dop=0.5), hdrkit.read(tmp_path / "aop.png"))
    # Options the CLI does not show still change the picture.
    assert not np.array_equal(polar.dop_picture(s.dop, s.flags, colour_map="turbo"), polar.dop_picture(s.dop, s.flags))


def test_bilinear_and_colour_stokes_equal_the_cli(cli, mosaic, colour_planes, tmp_path):
    src = write_png(tmp_path / "m.png", mosaic)
    run(cli, "polar", "stokes", src, "--demosaic", "bilinear", "--dop", tmp_path / "dop.pfm")
    s = polar.stokes(mosaic, demosaic="bilinear")
    assert s.dop.shape == mosaic.shape
    assert np.array_equal(s.dop, hdrkit.read(tmp_path / "dop.pfm")[..., 0])
    paths = [write_png(tmp_path / f"a{i}.png", p) for i, p in enumerate(colour_planes)]
    run(cli, "polar", "stokes", *paths, "--colour", "rggb", "--luminance", "--aop", tmp_path / "aop.pfm")
    c = polar.aop(colour_planes, colour="rggb", luminance=True, degrees=True)
    assert np.array_equal(c, hdrkit.read(tmp_path / "aop.pfm")[..., 0])
    per_channel = polar.stokes(colour_planes, colour="rggb")
    assert per_channel.s0.shape == (96, 128, 3) and per_channel.flags.shape == (96, 128, 3)


def test_stokes_of_linearised_planes_equal_the_cli(cli, mosaic, gamma_response, tmp_path):
    src = write_png(tmp_path / "m.png", mosaic)
    hdrkit.write_response(tmp_path / "r.csv", gamma_response[:, None])
    out = json.loads(run(cli, "--json", "polar", "stokes", src, "--response", tmp_path / "r.csv",
                         "--dop", tmp_path / "dop.pfm"))
    s = polar.stokes(mosaic, response=gamma_response[:, None])
    assert np.array_equal(s.dop, hdrkit.read(tmp_path / "dop.pfm")[..., 0])
    assert s.report["mean_s0"] == out["mean_s0"] and s.report["mean_s0"] < 4.0  # irradiance, not codes
    assert s.report["clipped"] == out["clipped"]


@pytest.mark.parametrize("demosaic", ["superpixel", "bilinear"])
def test_split_equals_the_cli(cli, mosaic, tmp_path, demosaic):
    src = write_png(tmp_path / "m.png", mosaic)
    run(cli, "polar", "split", src, "--demosaic", demosaic, "-o", tmp_path / "p")
    planes = polar.split(mosaic, demosaic=demosaic)
    for plane, deg in zip(planes, ("000", "045", "090", "135")):
        assert np.array_equal(plane, hdrkit.read(tmp_path / f"p_{deg}.png")[..., 0])


def test_dr_table_equals_the_cli_json(cli):
    ref = json.loads(run(cli, "--json", "polar", "dr-table"))
    t = polar.dr_table()
    assert (t.bits, t.base_db, t.rows) == (ref["bits"], ref["base_db"], ref["rows"])
    ref = json.loads(run(cli, "--json", "polar", "dr-table", "--dop", "0,0.35,0.9", "--bits", 12))
    t = polar.dr_table([0, 0.35, 0.9], bits=12)
    assert (t.bits, t.base_db, t.rows) == (ref["bits"], ref["base_db"], ref["rows"])
    assert t.rows[0]["gain_db"] == 0 and t.rows[2]["gain_db"] > t.rows[1]["gain_db"] > 0


def test_bad_inputs_and_options_are_clear_exceptions(mosaic):
    with pytest.raises(TypeError, match="mosaic: expected a uint8 or uint16 numpy array, got an array of float32"):
        polar.hdr(mosaic.astype(np.float32), 0.01)
    with pytest.raises(ValueError, match="four per-angle images .* not 3"):
        polar.stokes([mosaic] * 3)
    with pytest.raises(TypeError, match="layout applies to a mosaic"):
        polar.stokes([mosaic] * 4, "imx250mzr")
    with pytest.raises(hdrkit.HdrkitError, match="the 90° plane is"):
        polar.hdr([mosaic, mosaic, mosaic[:, :-2].copy(), mosaic], 0.01)
    with pytest.raises(TypeError, match="unexpected keyword argument fill"):
        polar.hdr(mosaic, 0.01, fill=True)
    with pytest.raises(TypeError, match="unexpected keyword argument max_dop"):
        polar.stokes(mosaic, max_dop=0.5)
    with pytest.raises(ValueError, match="method: .*one of eq13, eq16, hybrid"):
        polar.hdr(mosaic, 0.01, method="eq14")
    with pytest.raises(hdrkit.HdrkitError, match="full well and read noise apply to the noise weighting, not seed"):
        polar.hdr(mosaic, 0.01, weighting="seed", full_well=1000.0)
    with pytest.raises(hdrkit.HdrkitError, match="do not apply without the fill"):
        polar.hdr(mosaic, 0.01, no_fill=True, fill_sigma=3.0)
    with pytest.raises(hdrkit.HdrkitError, match="t0 = -1 is not a positive"):
        polar.hdr(mosaic, -1.0)
    with pytest.raises(hdrkit.HdrkitError, match="fill sigma 100 must be in"):
        polar.hdr(mosaic, 0.01, fill_sigma=100.0)
    with pytest.raises(ValueError, match="colour"):
        polar.hdr(mosaic, 0.01, colour="rgbw")
    with pytest.raises(ValueError, match="demosaic"):
        polar.split(mosaic, demosaic="nearest")
    with pytest.raises(hdrkit.HdrkitError, match="bilinear demosaicing needs one mosaic"):
        polar.split([mosaic] * 4, demosaic="bilinear")
    s = polar.stokes(mosaic)
    with pytest.raises(ValueError, match="dop: expected one H×W map"):
        polar.dop_picture(np.zeros((4, 4, 3), np.float32), s.flags)
    with pytest.raises(TypeError, match="flags: expected a uint8"):
        polar.dop_picture(s.dop, s.flags.astype(np.int32))
    with pytest.raises(hdrkit.HdrkitError, match="flags"):
        polar.dop_picture(s.dop, s.flags[:10].copy())
    with pytest.raises(ValueError, match=r"weight: unknown AoP weight .* \(value, saturation, none\)"):
        polar.aop_picture(s.aop, s.dop, s.flags, weight="hue")
    with pytest.raises(hdrkit.HdrkitError, match="outside \\[0, 1\\)"):
        polar.dr_table([1.5])
