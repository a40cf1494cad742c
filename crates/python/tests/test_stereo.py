"""hdrkit.stereo against `hdrkit stereo` on the same virtual rig (`hdrkit capture --virtual`,
160×120): the HDR views' EXR files byte for byte, the disparity maps exactly, and the temporal
mode as a list, a stream over a generator and a native stream object; then the errors."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import hdrkit
from hdrkit import stereo

W, H = 160, 120


def run(cli, *args):
    return subprocess.run([cli, "--threads", "2", *map(str, args)], check=True, capture_output=True,
                          text=True)


def camera(folder):
    """A camera folder's frames (RGB arrays) and times, as hdrkit capture wrote them."""
    pairs = hdrkit.read_exposure_list(Path(folder) / "exposures.txt")
    return [hdrkit.read(p) for p, _ in pairs], [t for _, t in pairs]


@pytest.fixture(scope="module")
def spatial_rig(cli, tmp_path_factory):
    root = tmp_path_factory.mktemp("spatial")
    run(cli, "capture", "--virtual", "--mode", "spatial", "--width", W, "--height", H,
        "--frames", 3, "--seed", 2, "--out", root / "rig")
    return root


@pytest.fixture(scope="module")
def temporal_rig(cli, tmp_path_factory):
    root = tmp_path_factory.mktemp("temporal")
    run(cli, "capture", "--virtual", "--mode", "temporal", "--width", W, "--height", H,
        "--frames", 7, "--times", "1/300,1/75,1/19", "--seed", 3, "--out", root / "rig")
    return root


def same_file_as(tmp_path, expected: Path, array: np.ndarray) -> bool:
    """Whether hdrkit.write of ``array`` gives the bytes of the CLI's ``expected`` file."""
    mine = tmp_path / f"mine_{expected.parent.name}_{expected.name}"
    hdrkit.write(mine, array)
    return mine.read_bytes() == expected.read_bytes()


@pytest.mark.parametrize("options,flags", [
    ({}, []),
    ({"naive": True}, ["--naive"]),
    ({"cost": "ncc", "grid": 8, "no_consensus": True, "max_disparity": 30, "vertical": 1},
     ["--cost", "ncc", "--grid", 8, "--no-consensus", "--max-disparity", 30, "--vertical", 1]),
])
def test_spatial_equals_the_cli(cli, spatial_rig, tmp_path, options, flags):
    rig, out = spatial_rig / "rig", tmp_path / "cli"
    summary = json.loads(run(cli, "--json", "stereo", "spatial", "--left", rig / "left", "--right",
                             rig / "right", "--response", rig / "response_true.csv", "--disparity",
                             "--out", out, *flags).stdout)
    left, tl = camera(rig / "left")
    right, tr = camera(rig / "right")
    response = hdrkit.read_response(rig / "response_true.csv")
    views = stereo.spatial(left, right, tl, tr, response=response, **options)
    assert len(views) == 3
    totals = dict.fromkeys(["matchable", "clipped_here", "clipped_there", "unfilled"], 0)
    for i, v in enumerate(views):
        assert v.left.dtype == np.float32 and v.left.shape == (H, W, 3)
        assert v.left_disparity.dtype == np.float32 and v.left_disparity.shape == (H, W)
        assert set(np.unique(v.left_classes)) <= {1, 2, 3}
        assert same_file_as(tmp_path, out / "left" / f"frame_{i:05d}.exr", v.left)
        assert same_file_as(tmp_path, out / "right" / f"frame_{i:05d}.exr", v.right)
        for name, d in [("left", v.left_disparity), ("right", v.right_disparity)]:
            pfm = hdrkit.read(out / "disparity" / f"{name}_{i:05d}.pfm")[..., 0]
            assert np.array_equal(pfm, d, equal_nan=True)
        for side in ("left", "right"):
            for k in totals:
                totals[k] += v.report[side][k]
    assert totals == summary["regions"]


def test_spatial_on_one_pair_a_generator_and_bgr(spatial_rig):
    rig = spatial_rig / "rig"
    left, tl = camera(rig / "left")
    right, tr = camera(rig / "right")
    one = stereo.spatial(left[1], right[1], tl[1], tr[1])  # linear response, as the CLI's default
    assert isinstance(one, stereo.SpatialFrame)
    streamed = list(stereo.spatial_stream((f for f in left), iter(right), tl[0], tr))
    assert np.array_equal(streamed[1].left, one.left)
    assert np.array_equal(streamed[1].right_disparity, one.right_disparity, equal_nan=True)
    bgr = stereo.spatial_pair(np.ascontiguousarray(left[1][..., ::-1]),
                              np.ascontiguousarray(right[1][..., ::-1]), tl[1], tr[1],
                              channel_order="bgr")
    assert np.array_equal(bgr.left[..., ::-1], one.left)


def test_spatial_errors(spatial_rig):
    rig = spatial_rig / "rig"
    left, tl = camera(rig / "left")
    right, tr = camera(rig / "right")
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        stereo.spatial(left[0], right[0], tl[0], tr[0], max_disparty=3)
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        stereo.spatial_stream(left, right, tl, tr, blocks=3)  # refused before the first pair
    with pytest.raises(TypeError, match="uint8 or uint16"):
        stereo.spatial(left[0].astype(np.float32), right[0], tl[0], tr[0])
    with pytest.raises(ValueError, match="C-contiguous"):
        stereo.spatial(left[0][:, ::2], right[0][:, ::2], tl[0], tr[0])
    with pytest.raises(hdrkit.HdrkitError, match="naive"):
        stereo.spatial(left[0], right[0], tl[0], tr[0], naive=True, grid=8)
    with pytest.raises(hdrkit.HdrkitError, match="short and a long"):
        stereo.spatial(left[0], right[0], tl[0], tl[0])
    with pytest.raises(hdrkit.HdrkitError, match="160x120"):
        stereo.spatial(left[0], np.ascontiguousarray(right[0][:60]), tl[0], tr[0])
    with pytest.raises(ValueError, match="ran out of frames"):
        stereo.spatial(left, right[:2], tl, tr)
    with pytest.raises(ValueError, match="cost"):
        stereo.spatial(left[0], right[0], tl[0], tr[0], cost="ssd")


@pytest.mark.parametrize("options,flags", [
    ({}, []),
    ({"block": 8, "search": 5}, ["--block", 8, "--search", 5]),
    ({"no_motion": True}, ["--no-motion"]),
])
def test_temporal_equals_the_cli(cli, temporal_rig, tmp_path, options, flags):
    rig, out = temporal_rig / "rig", tmp_path / "cli"
    summary = json.loads(run(cli, "--json", "stereo", "temporal", "--left", rig / "left", "--right",
                             rig / "right", "--response", rig / "response_true.csv", "--out", out,
                             *flags).stdout)
    response = hdrkit.read_response(rig / "response_true.csv")
    for k, side in enumerate(["left", "right"]):
        frames, times = camera(rig / side)
        hdr = stereo.temporal(frames, times, response=response, **options)
        assert [h.index for h in hdr] == list(range(7))
        for i, h in enumerate(hdr):
            assert h.radiance.dtype == np.float32 and h.moving.shape == (H, W)
            assert h.report["window_len"] == 3 and len(h.report["motion"]) == 2
            assert h.report["moving_pixels"] == int(h.moving.sum())
            assert same_file_as(tmp_path, out / side / f"frame_{i:05d}.exr", h.radiance)
        assert sum(h.report["moving_pixels"] for h in hdr) == summary["moving_pixels"][k]


def test_temporal_streams_a_generator(temporal_rig):
    rig = temporal_rig / "rig"
    frames, times = camera(rig / "left")
    response = hdrkit.read_response(rig / "response_true.csv")
    listed = stereo.temporal(frames, times, response=response)
    handed = []

    def source():
        for f in frames:
            handed.append(1)
            yield f

    stream = stereo.temporal_stream(source(), times[:3], response=response)  # the cycle alone
    first = next(stream)
    # Frame 0 is out once frames 0..2 (its window) are in, before the rest is read.
    assert len(handed) == 3 and first.index == 0
    rest = list(stream)
    assert len(handed) == 7
    for a, b in zip([first] + rest, listed):
        assert a.index == b.index and np.array_equal(a.radiance, b.radiance)
        assert np.array_equal(a.moving, b.moving) and a.report == b.report
    assert stereo.exposure_cycle(times) == pytest.approx([1 / 300, 1 / 75, 1 / 19])


def test_temporal_errors(temporal_rig):
    rig = temporal_rig / "rig"
    frames, times = camera(rig / "left")
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        stereo.temporal_stream(iter(frames), times, serach=4)  # before any frame is read
    with pytest.raises(hdrkit.HdrkitError, match="no_motion"):
        stereo.temporal(frames, times, no_motion=True, block=8)
    with pytest.raises(TypeError, match="uint8 or uint16"):
        stereo.temporal([f.astype(np.float64) for f in frames], times)
    with pytest.raises(hdrkit.HdrkitError, match="breaks the exposure cycle"):
        stereo.temporal(frames, times[:4] + [times[0]] * 3, cycle=3)
    with pytest.raises(hdrkit.HdrkitError, match="do not repeat with a fixed cycle"):
        stereo.temporal(frames, [1 / 300, 1 / 75, 1 / 300, 1 / 19])
    with pytest.raises(hdrkit.HdrkitError, match="a cycle of two or more"):
        stereo.temporal(frames, [1 / 60])
    with pytest.raises(hdrkit.HdrkitError, match="2 frames for a cycle of 3"):
        stereo.temporal(frames[:2], times)
    with pytest.raises(hdrkit.HdrkitError, match="frame 3 is 80x120"):
        stereo.temporal(frames[:3] + [np.ascontiguousarray(frames[3][:, :80])] + frames[4:], times)
    with pytest.raises(ValueError, match="levels"):
        stereo.temporal(frames, times, response=np.zeros((100, 3)))


def test_sixteen_bit_rig_with_memorial_textures(cli, shared_data, tmp_path):
    """Real HDR textures (Debevec's memorial.hdr) on a 16-bit sRGB virtual rig: uint16 frames
    and the 65536-level response, equal to the CLI's files in both modes. (A 12-bit rig cannot
    be compared: `hdrkit stereo` reads `hdrkit capture`'s 12-bit PNGs as 16-bit codes and refuses
    the rig's own 4096-level response.)"""
    texture = shared_data / "debevec_memorial" / "memorial.hdr"
    if not texture.is_file():
        pytest.skip(f"SKIPPED: {texture} is absent")
    for mode in ("spatial", "temporal"):
        run(cli, "capture", "--virtual", "--mode", mode, "--width", W, "--height", H, "--frames", 4,
            "--bits", 16, "--texture", texture, "--seed", 7, "--out", tmp_path / mode)
        rig = tmp_path / mode
        run(cli, "stereo", mode, "--left", rig / "left", "--right", rig / "right", "--response",
            rig / "response_true.csv", "--out", tmp_path / f"{mode}_cli")
    response = hdrkit.read_response(tmp_path / "spatial" / "response_true.csv")
    assert response.shape == (65536, 3)
    left, tl = camera(tmp_path / "spatial" / "left")
    right, tr = camera(tmp_path / "spatial" / "right")
    assert left[0].dtype == np.uint16
    with pytest.raises(ValueError, match="12-bit range"):
        stereo.spatial(left[0], right[0], tl[0], tr[0], response=response, bits=12)
    for i, v in enumerate(stereo.spatial(left, right, tl, tr, response=response)):
        assert same_file_as(tmp_path, tmp_path / "spatial_cli" / "left" / f"frame_{i:05d}.exr", v.left)
        assert same_file_as(tmp_path, tmp_path / "spatial_cli" / "right" / f"frame_{i:05d}.exr", v.right)
    frames, times = camera(tmp_path / "temporal" / "right")
    response = hdrkit.read_response(tmp_path / "temporal" / "response_true.csv")
    for h in stereo.temporal(frames, times, response=response):
        assert same_file_as(tmp_path, tmp_path / "temporal_cli" / "right" / f"frame_{h.index:05d}.exr",
                            h.radiance)
