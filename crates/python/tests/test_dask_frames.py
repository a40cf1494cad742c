"""hdrkit.dask.map_frames on a 2-worker LocalCluster (processes): the temporal mode in
overlapping chunks gives the serial run's (and the CLI's) files byte for byte, a re-run skips
what is there, a bad frame is reported on the frames it touched while the others go on."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hdrkit
from hdrkit import stereo

pytest.importorskip("distributed", reason="SKIPPED: dask[distributed] is not installed")
from hdrkit.dask import frames_in, local_client, map_frames  # noqa: E402

N_FRAMES = 10


def doubled(image, time):
    """A per-frame function for map_frames (a radiance frame times two, and its time)."""
    return (image * np.float32(2.0 * (time or 1.0))).astype(np.float32)


@pytest.fixture(scope="module")
def rig(cli, tmp_path_factory):
    """A virtual camera cycling through three exposures (96×64, ten frames), and the CLI's
    temporal HDR frames of it."""
    root = tmp_path_factory.mktemp("frames")
    subprocess.run([cli, "--threads", "2", "capture", "--virtual", "--mode", "temporal", "--width", "96",
                    "--height", "64", "--frames", str(N_FRAMES), "--times", "1/300,1/75,1/19",
                    "--seed", "5", "--out", root / "rig"], check=True, capture_output=True)
    r = root / "rig"
    subprocess.run([cli, "--threads", "2", "stereo", "temporal", "--left", r / "left", "--right",
                    r / "right", "--response", r / "response_true.csv", "--out", root / "cli"],
                   check=True, capture_output=True)
    return root


@pytest.fixture(scope="module")
def client():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # `doubled` travels by value
    c = local_client(2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


def test_temporal_chunks_equal_the_serial_run_and_the_cli(rig, client, tmp_path):
    left = rig / "rig" / "left"
    response = hdrkit.read_response(rig / "rig" / "response_true.csv")
    paths, times = frames_in(left)
    assert len(paths) == N_FRAMES and times[:3] == pytest.approx([1 / 300, 1 / 75, 1 / 19])
    serial = tmp_path / "serial"
    serial.mkdir()
    for h in stereo.temporal([hdrkit.read(p) for p in paths], times, response=response):
        hdrkit.write(serial / f"frame_{h.index:05d}.exr", h.radiance)
    out = tmp_path / "dask"
    # Chunks of 4: 0-3 reads frames 0-5, 4-7 reads 4-9, 8-9 reads 7-9 (the last window).
    results = map_frames("temporal", left, out, chunk_size=4, response=response, client=client)
    assert [r.status for r in results] == ["done"] * N_FRAMES
    assert [r.name for r in results] == [f"frame_{i:05d}" for i in range(N_FRAMES)]
    assert [r.report["window_start"] for r in results] == [0, 1, 2, 3, 4, 5, 6, 7, 7, 7]
    for i in range(N_FRAMES):
        name = f"frame_{i:05d}.exr"
        assert (out / name).read_bytes() == (serial / name).read_bytes()
        assert (out / name).read_bytes() == (rig / "cli" / "left" / name).read_bytes()
    again = map_frames("temporal", left, out, chunk_size=4, response=response, client=client)
    assert all(r.status == "skipped" for r in again)
    (out / "frame_00006.exr").unlink()
    redo = map_frames("temporal", left, out, chunk_size=4, response=response, client=client)
    assert [r.status for r in redo] == ["skipped"] * 6 + ["done"] + ["skipped"] * 3
    assert (out / "frame_00006.exr").read_bytes() == (serial / "frame_00006.exr").read_bytes()
    assert not list(out.glob("*.tmp*")), "no temporary files left"


def test_a_bad_frame_is_reported_on_its_frames(rig, client, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(rig / "rig" / "left", bad)
    (bad / "frame_00005.png").write_bytes(b"not a png")
    response = hdrkit.read_response(rig / "rig" / "response_true.csv")
    results = map_frames("temporal", bad, tmp_path / "out", chunk_size=4, response=response,
                         client=client)
    status = {i: r.status for i, r in enumerate(results)}
    # Frames 0-2 and 8-9 do not need frame 5; the chunks that read it fail from there on.
    assert [i for i, s in status.items() if s == "done"] == [0, 1, 2, 8, 9]
    assert all("frame_00005.png" in r.error for r in results if r.status == "failed")
    for i in (0, 1, 2, 8, 9):
        name = f"frame_{i:05d}.exr"
        assert (tmp_path / "out" / name).read_bytes() == (rig / "cli" / "left" / name).read_bytes()

    # Per-frame stages: only the bad frame fails.
    exrs = sorted(str(p) for p in (rig / "cli" / "left").glob("*.exr"))
    broken = tmp_path / "broken.exr"
    broken.write_bytes(b"not an exr")
    frames = exrs[:3] + [str(broken)] + exrs[3:6]
    pictures = map_frames("tonemap", frames, tmp_path / "png", chunk_size=2, operator="drago",
                          client=client)
    assert [r.status for r in pictures] == ["done"] * 3 + ["failed"] + ["done"] * 3
    assert "broken.exr" in pictures[3].error
    for p in exrs[:6]:
        mine = tmp_path / "serial.png"
        hdrkit.write(mine, hdrkit.tonemap(hdrkit.read(p), "drago").picture)
        assert (tmp_path / "png" / f"{Path(p).stem}.png").read_bytes() == mine.read_bytes()
    doubled_out = map_frames(doubled, exrs[:4], tmp_path / "x2", times=0.5, chunk_size=3,
                             client=client)
    assert [r.status for r in doubled_out] == ["done"] * 4
    for p in exrs[:4]:
        assert np.array_equal(hdrkit.read(tmp_path / "x2" / Path(p).name), hdrkit.read(p))


def test_map_frames_refuses_what_it_cannot_run(rig, tmp_path):
    left = rig / "rig" / "left"
    with pytest.raises(TypeError, match="unexpected keyword argument"):
        map_frames("temporal", left, tmp_path, serach=3)
    with pytest.raises(ValueError, match="not a stage"):
        map_frames("merge", left, tmp_path)
    with pytest.raises(ValueError, match="chunk_size"):
        map_frames("temporal", left, tmp_path, chunk_size=0)
    with pytest.raises(ValueError, match="needs exposure times"):
        map_frames("temporal", [str(p) for p in sorted(left.glob("*.png"))], tmp_path)
    with pytest.raises(TypeError, match="unexpected keyword"):
        map_frames(doubled, left, tmp_path, operator="drago")
