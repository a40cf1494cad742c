"""hdrkit.photometric against `hdrkit photometric` on the same synthetic inputs: the calibration
file's bytes (fit, and calibrate from radiance maps, raw code frames and an exposure stack), the
fit's --json numbers and the decoded maps (.pfm), compared exactly; the calibration's round trip
through its file; and the errors bad inputs and options give."""

import dataclasses
import json
import subprocess

import numpy as np
import pytest

import hdrkit
from hdrkit import photometric as ph


def run(cli, *args):
    out = subprocess.run([cli, *map(str, args)], check=True, capture_output=True, text=True)
    return out.stdout


def same_file(cal: ph.Calibration, path) -> None:
    """`cal` written is the CLI's file byte for byte, but for the time it was created."""
    text = path.read_text()
    theirs = json.loads(text)["created"]
    assert dataclasses.replace(cal, created=theirs).to_json() == text


def log_sensor(luminance):
    """A logarithmic 10-bit sensor (the log10 encoding's range: codes 341..1023)."""
    return np.clip(np.round(83.5 * np.log10(luminance) + 343.0), 341, 1023).astype(np.uint16)


@pytest.fixture()
def points(tmp_path):
    rng = np.random.default_rng(3)
    lum = 10 ** rng.uniform(0.2, 4.0, 24)
    code = 83.5 * np.log10(lum) + 343.0 + rng.normal(0, 1.5, lum.size)
    path = tmp_path / "points.csv"
    path.write_text("code,luminance\n" + "".join(f"{float(c)!r},{float(v)!r}\n" for c, v in zip(code, lum)))
    return path, np.stack([code, lum], axis=1)


@pytest.mark.parametrize("model", ["log", "linear", "gamma"])
def test_fit_equals_the_cli(cli, points, tmp_path, model):
    path, table = points
    out = json.loads(run(cli, "--json", "photometric", "fit", "--model", model, "--points", path,
                         "-o", tmp_path / "cal.json"))
    f = ph.fit(str(path), model)
    for k in ("model", "formula", "a", "b", "g", "points", "mean_relative_error", "max_relative_error",
              "rms_code", "predictions"):
        assert getattr(f, k) == out[k], k
    assert list(f.luminance_range) == out["luminance_range"]
    same_file(f.calibration, tmp_path / "cal.json")
    g = ph.fit(table, model)
    assert (g.a, g.b, g.g, g.mean_relative_error) == (f.a, f.b, f.g, f.mean_relative_error)
    if model == "log":
        assert abs(f.a - 83.5) < 2 and f.calibration.encoding == "log10"
        assert f.mean_relative_error < 0.1


@pytest.fixture()
def chart():
    """A 48×64 RGB radiance map of 12 flat 16×16 patches (relative units) and patch rows whose
    luminance is 150 cd/m² per unit of Rec. 709 luminance, with 2% meter noise."""
    rng = np.random.default_rng(5)
    rad = np.zeros((48, 64, 3), np.float32)
    rows = []
    for k in range(12):
        y, x = 16 * (k // 4), 16 * (k % 4)
        c = (10 ** rng.uniform(-2, 1)) * rng.uniform(0.6, 1.4, 3)
        rad[y:y + 16, x:x + 16] = c
        lum = 150.0 * float(np.dot([0.2126, 0.7152, 0.0722], c.astype(np.float32))) * (1 + rng.normal(0, 0.02))
        rows.append(("lab", x + 2, y + 2, 12, 12, lum))
    return rad, rows


def write_patches(path, rows):
    path.write_text("condition,x,y,w,h,luminance\n" + "".join(f"{c},{x},{y},{w},{h},{v!r}\n"
                                                              for c, x, y, w, h, v in rows))
    return path


def test_calibrate_radiance_equals_the_cli(cli, chart, tmp_path):
    rad, rows = chart
    patches = write_patches(tmp_path / "patches.csv", rows)
    hdrkit.write(tmp_path / "scene.pfm", rad)
    out = json.loads(run(cli, "--json", "photometric", "calibrate", "--patches", patches, "--radiance",
                         tmp_path / "scene.pfm", "--range", "1,1000", "-o", tmp_path / "cal.json"))
    c = ph.calibrate(str(patches), radiance=rad, range=(1, 1000))
    same_file(c.calibration, tmp_path / "cal.json")
    assert c.scale == out["scale"] and abs(c.scale / 150 - 1) < 0.03
    assert c.errors["patches"] == out["patches"]
    assert c.errors["patches_in_range"] == out["patches_in_range"] > 0
    assert c.calibration.kind == "response" and c.calibration.response is None
    # The same patches as rows, the map under its condition's name: the same scale.
    d = ph.calibrate([dict(zip(("condition", "x", "y", "w", "h", "luminance"), r)) for r in rows],
                     radiance={"lab": rad}, range=(1, 1000))
    assert d.scale == c.scale and d.calibration.luminance_range == c.calibration.luminance_range


def test_calibrate_codes_with_a_fit_equals_the_cli_and_decodes_as_it(cli, tmp_path):
    rng = np.random.default_rng(8)
    rows, frames = [], {}
    for cond, base in (("dim", 1.0), ("bright", 100.0)):
        lum = np.ones((32, 48))
        for k in range(6):
            y, x = 16 * (k // 3), 16 * (k % 3)
            lum[y:y + 16, x:x + 16] = base * 10 ** rng.uniform(0, 2)
            rows.append((cond, x + 3, y + 3, 10, 10, float(lum[y + 8, x + 8])))
        frames[cond] = log_sensor(lum)[..., None]
        hdrkit.write(tmp_path / f"{cond}.png", frames[cond])
    patches = write_patches(tmp_path / "patches.csv", rows)
    run(cli, "photometric", "calibrate", "--patches", patches, "--codes", f"dim={tmp_path / 'dim.png'}",
        "--codes", f"bright={tmp_path / 'bright.png'}", "--encoding", "log10", "--model", "log",
        "-o", tmp_path / "cal.json")
    c = ph.calibrate(str(patches), codes=frames, encoding="log10", model="log")
    same_file(c.calibration, tmp_path / "cal.json")
    assert c.calibration.kind == "fit" and abs(c.calibration.fit["a"] - 83.5) < 1 and c.scale is None
    # Decoding a frame to cd/m² with the file or the object, as the CLI's decode.
    run(cli, "photometric", "decode", "--encoding", "log10", "--calibration", tmp_path / "cal.json",
        tmp_path / "bright.png", "-o", tmp_path / "cdm2.pfm")
    ref = hdrkit.read(tmp_path / "cdm2.pfm")
    for cal in (tmp_path / "cal.json", str(tmp_path / "cal.json"), c.calibration, ph.load(tmp_path / "cal.json")):
        d = ph.decode(frames["bright"], "log10", calibration=cal)
        assert np.array_equal(d.values, ref)
    assert np.array_equal(ph.decode(frames["bright"], calibration=c.calibration).values, ref)
    run(cli, "photometric", "decode", "--encoding", "log10", "--calibration", tmp_path / "cal.json",
        "--exposure", "nd=10", tmp_path / "bright.png", "-o", tmp_path / "nd.pfm")
    nd = ph.decode(frames["bright"], calibration=c.calibration, exposure="nd=10")
    assert np.array_equal(nd.values, hdrkit.read(tmp_path / "nd.pfm")) and nd.exposure == pytest.approx(0.1)


def test_calibrate_a_stack_equals_the_cli(cli, tmp_path):
    sim = hdrkit.simulate(width=48, height=32, frames=4, seed=2)
    paths = []
    for i, img in enumerate(sim.images):
        paths.append(tmp_path / f"f{i}.png")
        hdrkit.write(paths[-1], img)
    y = sim.radiance @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    rows = [("", x, yy, 8, 8, 80.0 * float(y[yy:yy + 8, x:x + 8].mean()))
            for yy in (4, 20) for x in (4, 20, 36)]
    patches = write_patches(tmp_path / "patches.csv", rows)
    run(cli, "photometric", "calibrate", "--patches", patches, *paths, "--times",
        ",".join(repr(t) for t in sim.times), "-o", tmp_path / "cal.json")
    c = ph.calibrate(str(patches), images=sim.images, times=sim.times)
    same_file(c.calibration, tmp_path / "cal.json")
    assert c.calibration.response.shape == (256, 3)
    assert any("Robertson merge of 4 exposures" == n for n in c.calibration.notes)


def test_decode_words_equals_the_cli(cli, tmp_path):
    rng = np.random.default_rng(1)
    e = rng.integers(0, 8, (24, 32))
    m = rng.integers(0, 4096, (24, 32))
    words = ((e << 12) | m).astype(np.uint16)[..., None]
    hdrkit.write(tmp_path / "words.png", words)
    out = json.loads(run(cli, "--json", "photometric", "decode", "--encoding", "mantissa-exponent",
                         tmp_path / "words.png", "-o", tmp_path / "lin.pfm"))
    d = ph.decode(words, "mantissa-exponent")
    assert np.array_equal(d.values, hdrkit.read(tmp_path / "lin.pfm"))
    assert np.array_equal(d.values[..., 0], (m * 2.0 ** e).astype(np.float32))
    assert d.report == out["report"] and d.exposure == out["exposure"] == 1


def test_a_calibration_round_trips_through_its_file(points, tmp_path):
    f = ph.fit(str(points[0]), "log")
    f.calibration.save(tmp_path / "a.json")
    text = (tmp_path / "a.json").read_text()
    assert text == f.calibration.to_json()
    back = ph.load(tmp_path / "a.json")
    back.save(tmp_path / "b.json")
    assert (tmp_path / "b.json").read_text() == text
    assert back.fit == f.calibration.fit and back.notes == f.calibration.notes


def test_bad_inputs_and_options_are_clear_exceptions(chart, points, tmp_path):
    rad, rows = chart
    with pytest.raises(ValueError, match="encoding"):
        ph.decode(np.zeros((4, 4, 1), np.uint16), "sqrt12")
    with pytest.raises(ValueError, match="decode needs encoding="):
        ph.decode(np.zeros((4, 4, 1), np.uint16))
    with pytest.raises(TypeError, match="codes: expected a uint8 or uint16 numpy array"):
        ph.decode(np.zeros((4, 4, 1), np.float32), "linear16")
    with pytest.raises(hdrkit.HdrkitError, match="do not fit the log10 encoding"):
        ph.decode(np.full((4, 4, 1), 1500, np.uint16), "log10")
    with pytest.raises(ValueError, match="exactly one input"):
        ph.calibrate(rows, radiance=rad, codes=np.zeros((4, 4), np.uint16))
    with pytest.raises(ValueError, match="model fits codes"):
        ph.calibrate(rows, radiance=rad, model="log")
    with pytest.raises(ValueError, match="model"):
        ph.fit(points[1], "cubic")
    with pytest.raises(TypeError, match="radiance\\[\"\"\\]: expected a float32 numpy array"):
        ph.calibrate(rows, radiance=rad.astype(np.float64))
    with pytest.raises(hdrkit.HdrkitError, match="no image was given for this condition"):
        ph.calibrate(rows, radiance={"other": rad})
    with pytest.raises(hdrkit.HdrkitError, match="luminance"):
        ph.calibrate([("lab", 0, 0, 4, 4, -1.0)], radiance=rad)
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        ph.calibrate(rows, radiance=rad, scale=3.0)
    cal = ph.fit(points[1], "log").calibration
    with pytest.raises(hdrkit.HdrkitError, match="the calibration is for the log10 encoding, not linear16"):
        ph.decode(np.zeros((4, 4, 1), np.uint16), "linear16", calibration=cal)
    with pytest.raises(hdrkit.HdrkitError, match="scale"):
        dataclasses.replace(cal, scale=-1.0).to_json()
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(hdrkit.HdrkitError, match="bad.json"):
        ph.load(tmp_path / "bad.json")
