"""What the Python layer adds to a merge: hdrkit.merge on a 16-frame stack against the same merge
timed inside the Rust CLI (`hdrkit --json merge --repeat N`, the stage alone), same machine, same
run, same response. Run after `pip install ./crates/python`:

    python crates/python/bench/merge_overhead.py [--method noise-optimal] [--rounds 15] [--runs 5]

The two are timed in alternating rounds (the CLI's `--repeat`, then as many Python calls), so a
machine that speeds up or slows down during the run affects both alike. Prints both medians and
the overhead in percent (issue 15's target: at most 5 %).
"""

import os

# numpy's OpenBLAS threads wake and spin on the same two cores as the library's threads; one BLAS
# thread keeps them out of a comparison that is about the binding (numpy is not used in the loop).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import hdrkit  # noqa: E402

REPO = Path(__file__).resolve().parents[3]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="calls per round")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--hdrkit", default=str(REPO / "target/release/hdrkit"))
    ap.add_argument("--method", default="noise-optimal")
    args = ap.parse_args()
    d = REPO.parent / "shared/data/opencv_hdr_testdata/exposures"
    rows = [l.split() for l in (d / "list.txt").read_text().splitlines() if l.strip()]
    files = [d / name for name, _ in rows]
    times = [1.0 / float(inv) for _, inv in rows]
    images = [hdrkit.read(f) for f in files]
    response = hdrkit.calibrate(images, times).response
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        csv = tmp / "response.csv"
        np.savetxt(csv, np.column_stack([np.arange(len(response)), response]), delimiter=",",
                   header="code,r,g,b", comments="", fmt=["%d", "%.17g", "%.17g", "%.17g"])
        listing = tmp / "stack.txt"
        listing.write_text("".join(f"{f} {t!r}\n" for f, t in zip(files, times)))
        cli = [args.hdrkit, "--json", "--threads", "2", "merge", "--method", args.method, "--response",
               str(csv), "--exposures", str(listing), "--repeat", str(args.runs), "-o", str(tmp / "m.pfm")]
        rust, py = [], []
        for _ in range(args.rounds):
            out = subprocess.run(cli, capture_output=True, text=True, check=True)
            rust.append(json.loads(out.stdout)["timing_ms"]["merge"])
            calls = []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                hdrkit.merge(images, times, response=response, method=args.method)
                calls.append((time.perf_counter() - t0) * 1e3)
            py.append(statistics.median(calls))
    rust_ms, py_ms = statistics.median(rust), statistics.median(py)
    ratio = statistics.median(p / r for p, r in zip(py, rust))
    print(f"{len(images)} frames {images[0].shape}, {args.method}: Rust stage {rust_ms:.1f} ms, "
          f"Python call {py_ms:.1f} ms, overhead {100 * (ratio - 1):+.1f} % (median of {args.rounds} rounds; "
          f"per round: Rust {[round(r, 1) for r in rust]}, Python {[round(p, 1) for p in py]})")


if __name__ == "__main__":
    main()
