"""hdrkit.dask on a 2-worker LocalCluster (processes): the same bytes as the serial loop, a
failed bracket reported without stopping the others, and a re-run that skips what is done."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

import hdrkit

pytest.importorskip("distributed", reason="SKIPPED: dask[distributed] is not installed")
from hdrkit.dask import (  # noqa: E402
    Bracket, brackets_in, calibrate_many, calibrate_one, local_client, merge_many, merge_one)


@pytest.fixture(scope="module")
def brackets(cli, tmp_path_factory):
    """Eight small simulated brackets (different seeds, scenes and curves) under one folder."""
    root = tmp_path_factory.mktemp("shoots")
    scenes = ["window", "ramp", "chart", "window"]
    for k in range(8):
        subprocess.run([cli, "--threads", "2", "simulate", "--out", root / f"b{k}", "--width", "96",
                        "--height", "64", "--seed", str(k), "--scene", scenes[k % 4], "--frames", "5"],
                       check=True, capture_output=True)
    return root


def test_merge_many_equals_the_serial_loop_and_reports_failures(brackets, tmp_path):
    found = brackets_in(brackets)
    assert [b.name for b in found] == [f"b{k}" for k in range(8)]
    broken = Bracket("broken", (str(tmp_path / "missing.png"),) * 3, (0.01, 0.1, 1.0))
    serial = tmp_path / "serial"
    for b in found:
        assert merge_one(b, str(serial / f"{b.name}.exr"), "debevec", "noise-optimal", False, {}).status == "done"
    client = local_client(2)
    try:
        out = tmp_path / "dask"
        results = merge_many(found + [broken], out, client=client)
        assert [r.status for r in results] == ["done"] * 8 + ["failed"]
        assert "missing.png" in results[-1].error
        for b in found:
            assert (out / f"{b.name}.exr").read_bytes() == (serial / f"{b.name}.exr").read_bytes()
        again = merge_many(found, out, client=client)
        assert all(r.status == "skipped" for r in again)
        curves = tmp_path / "curves"
        cal = calibrate_many(found[:3], curves, client=client)
        assert [r.status for r in cal] == ["done"] * 3
        for b in found[:3]:
            calibrate_one(b, str(tmp_path / "serial_curves" / f"{b.name}.csv"), "debevec", False, {})
            assert np.array_equal(hdrkit.read_response(curves / f"{b.name}.csv"),
                                  hdrkit.read_response(tmp_path / "serial_curves" / f"{b.name}.csv"))
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert not list(out.glob("*.tmp*")), "no temporary files left"
