"""A folder of brackets → calibrated radiance maps → tone-mapped previews and a CSV of their
dynamic ranges, with the hdrkit Python package (``pip install "./crates/python[dask]"``).

    python examples/python/brackets_to_previews.py FOLDER OUT      # every FOLDER/**/exposures.txt
    python examples/python/brackets_to_previews.py --simulate 4 OUT   # brackets from `hdrkit simulate`

Each bracket is calibrated (Debevec & Malik) and merged (noise-optimal) on a Dask LocalCluster
into OUT/<name>.exr; then every map is tone-mapped (Reinhard's local operator) into
OUT/<name>.png and measured into OUT/dynamic_ranges.csv (stops and decibels between the 1st and
99th luminance percentiles). With --shared, the Memorial Church stack of ../shared/data is added.
"""

import argparse
import csv
import subprocess
import sys
from pathlib import Path

import hdrkit
from hdrkit.dask import Bracket, brackets_in, merge_many

REPO = Path(__file__).resolve().parents[2]


def simulated(n: int, folder: Path, cli: str) -> list:
    """n brackets of the virtual camera (different seeds and scenes) under `folder`."""
    scenes = ["window", "ramp", "chart"]
    for k in range(n):
        subprocess.run([cli, "simulate", "--out", str(folder / f"sim{k}"), "--scene", scenes[k % 3],
                        "--seed", str(k), "--width", "320", "--height", "240"],
                       check=True, capture_output=True)
    return brackets_in(folder)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", help="folder of brackets (each with an exposures.txt)")
    ap.add_argument("out", help="output folder")
    ap.add_argument("--simulate", type=int, metavar="N", help="use N simulated brackets instead")
    ap.add_argument("--shared", action="store_true", help="add ../shared/data's Memorial Church stack")
    ap.add_argument("--workers", type=int, help="Dask workers (default: one per core)")
    ap.add_argument("--hdrkit", default=str(REPO / "target/release/hdrkit"), help="the CLI, for --simulate")
    a = ap.parse_args()
    out = Path(a.out)
    if a.simulate:
        brackets = simulated(a.simulate, out / "brackets", a.hdrkit)
    elif a.folder:
        brackets = brackets_in(a.folder)
    else:
        ap.error("give a FOLDER or --simulate N")
    memorial = REPO.parent / "shared/data/debevec_memorial/exposures.txt"
    if a.shared and memorial.is_file():
        brackets.append(Bracket.from_list(str(memorial), "memorial"))
    results = merge_many(brackets, out, workers=a.workers)
    rows = []
    for r in results:
        if r.status == "failed":
            print(f"{r.name}: {r.error}", file=sys.stderr)
            continue
        radiance = hdrkit.read(r.output)
        hdrkit.write(str(out / f"{r.name}.png"), hdrkit.tonemap(radiance, "reinhard-local").picture)
        dr = hdrkit.dynamic_range(radiance)
        rows.append({"bracket": r.name, "stops": f"{dr.stops:.3f}", "decibels": f"{dr.decibels:.2f}",
                     "low": f"{dr.low:.6g}", "high": f"{dr.high:.6g}", "map": r.output})
    with open(out / "dynamic_ranges.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["bracket", "stops", "decibels", "low", "high", "map"])
        w.writeheader()
        w.writerows(rows)
    print(f"{len(rows)} maps, previews and {out / 'dynamic_ranges.csv'}")
    return 0 if len(rows) == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
