"""hdrkit.dask's speed-up on this machine: N simulated brackets merged by merge_many on a
LocalCluster of W worker processes, against the serial loop in one process (the library's own
threads on every core) and against the serial loop with one library thread.

    python crates/python/bench/dask_speedup.py [--brackets 16] [--workers 2] [--size 640x480]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]

SERIAL = """
import sys, time
from hdrkit.dask import brackets_in, merge_one
bs = brackets_in(sys.argv[1])
t = time.perf_counter()
for b in bs:
    assert merge_one(b, f"{sys.argv[2]}/{b.name}.exr", "debevec", "noise-optimal", True, {}).status == "done"
print(time.perf_counter() - t)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--brackets", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--hdrkit", default=str(REPO / "target/release/hdrkit"))
    a = ap.parse_args()
    w, h = a.size.split("x")
    from hdrkit.dask import brackets_in, local_client, merge_many

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k in range(a.brackets):
            subprocess.run([a.hdrkit, "simulate", "--out", tmp / "in" / f"b{k:03d}", "--width", w,
                            "--height", h, "--seed", str(k)], check=True, capture_output=True)
        serial = {}
        for threads in [None, "1"]:
            env = dict(os.environ)
            if threads:
                env["RAYON_NUM_THREADS"] = threads
            out = subprocess.run([sys.executable, "-c", SERIAL, str(tmp / "in"), str(tmp / "serial")],
                                 env=env, capture_output=True, text=True, check=True)
            serial[threads] = float(out.stdout)
        client = local_client(a.workers)
        try:
            brackets = brackets_in(tmp / "in")
            merge_many(brackets[:a.workers], tmp / "warm", client=client, progress=False)
            t = time.perf_counter()
            results = merge_many(brackets, tmp / "dask", client=client, progress=False)
            dask_s = time.perf_counter() - t
        finally:
            cluster = client.cluster
            client.close()
            cluster.close()
        assert all(r.status == "done" for r in results)
    print(f"{a.brackets} brackets of {a.size}, 7 frames: serial {serial[None]:.2f} s (library threads "
          f"on every core), {serial['1']:.2f} s (one thread); merge_many on {a.workers} workers "
          f"{dask_s:.2f} s: {serial[None] / dask_s:.2f}x and {serial['1'] / dask_s:.2f}x")


if __name__ == "__main__":
    main()
