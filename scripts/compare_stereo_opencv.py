#!/usr/bin/env python3
"""Disparity from a differently exposed stereo pair: hdrkit's exposure-aware spatial mode beside
OpenCV's StereoSGBM and StereoBM on the same pair, scored against the true disparity.

The pair comes from hdrkit's virtual rig (`hdrkit capture --virtual --mode spatial --truth`: the
layered scene with known depth, left camera long, right camera short, 4:1, 8-bit sRGB with
noise), textured with the real radiance maps in ../shared/data when present. Scored on the left
view, over the pixels each method gives a disparity for (with that coverage), and over the
pixels every method covers:

  hdrkit          `hdrkit stereo spatial --disparity` (re-exposure, over-segmentation, region
                  classes, IDP); pixels of regions that keep their own data have none (NaN)
  hdrkit naive    `--naive`: the seed's 6x6 SAD without re-exposure
  sgbm / bm       OpenCV on the grey views as recorded (what a user would try first)
  sgbm-eq / bm-eq OpenCV after cv2.equalizeHist on each view (a common fix for unequal exposures)

Prints one JSON object; no timing claims (the tasks differ: hdrkit also merges both HDR views).
Needs `pip install numpy opencv-python-headless` and a built hdrkit (`cargo build --release`;
--hdrkit picks another binary).

Usage: scripts/compare_stereo_opencv.py [--width 640] [--height 480] [--hdrkit PATH]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
sys.path.insert(0, str(SHARED / "peers"))
from hdrio import read_pfm  # noqa: E402

TEXTURES = [
    "debevec_memorial/memorial.hdr",
    "opencv_hdr_testdata/tonemap/image.hdr",
    "colour_hdri_tests_datasets/colour_hdri/recovery/IMG_2601_Blend.exr",
]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed:\n{r.stderr}")
    return r


def covered(est, truth):
    return np.isfinite(est) & (est >= 0) & np.isfinite(truth)


def errors(est, truth, mask):
    err = np.abs(est[mask] - truth[mask])
    return {
        "mean_abs_error_px": round(float(err.mean()), 3) if err.size else None,
        "within_1px": round(float((err <= 1.0).mean()), 4) if err.size else None,
    }


def score(est, truth):
    """Mean |error| and share within 1 px over the pixels with a disparity, and that coverage."""
    mask = covered(est, truth)
    return dict(errors(est, truth, mask), coverage=round(float(mask.mean()), 4))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--hdrkit", default=None)
    ap.add_argument("--spatial-args", default="", help="extra options for hdrkit stereo spatial, e.g. '--cell 10'")
    a = ap.parse_args()
    import cv2

    exe = a.hdrkit or next(
        (str(p) for p in [ROOT / "target/release/hdrkit", ROOT / "target/debug/hdrkit"] if p.exists()),
        None,
    )
    if exe is None:
        sys.exit("build hdrkit first: cargo build --release")
    textures = []
    for t in TEXTURES:
        p = SHARED / "data" / t
        if p.exists():
            textures += ["--texture", str(p)]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rig = tmp / "rig"
        run([exe, "capture", "--virtual", "--mode", "spatial", "--times", "6.71e-3,26.84e-3",
             "--frames", "1", "--truth", "--width", str(a.width), "--height", str(a.height),
             "--out", str(rig)] + textures)
        truth = read_pfm(rig / "truth" / "left_00000_disparity.pfm")[..., 0]
        max_d = int(np.ceil(np.nanmax(truth)))
        results = {"size": [a.width, a.height], "max_true_disparity_px": max_d,
                   "real_textures": len(textures) // 2}
        maps = {}
        for name, extra in [("hdrkit", a.spatial_args.split()), ("hdrkit naive", ["--naive"])]:
            out = tmp / name.replace(" ", "_")
            run([exe, "stereo", "spatial", "--left", str(rig / "left"), "--right", str(rig / "right"),
                 "--response", str(rig / "response_true.csv"), "--disparity", "--out", str(out)] + extra)
            maps[name] = read_pfm(out / "disparity" / "left_00000.pfm")[..., 0]
        left = cv2.imread(str(rig / "left" / "frame_00000.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(rig / "right" / "frame_00000.png"), cv2.IMREAD_GRAYSCALE)
        num = 16 * ((max_d + 16) // 16)  # a multiple of 16 covering the true range
        sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=num, blockSize=5,
                                     P1=8 * 25, P2=32 * 25, uniquenessRatio=10)
        bm = cv2.StereoBM_create(numDisparities=num, blockSize=15)
        for tag, (l, r) in {"": (left, right),
                            "-eq": (cv2.equalizeHist(left), cv2.equalizeHist(right))}.items():
            for name, m in [("sgbm", sgbm), ("bm", bm)]:
                d = m.compute(l, r).astype(np.float32) / 16.0
                d[d < 0] = np.nan
                maps[name + tag] = d
    common = np.logical_and.reduce([covered(d, truth) for d in maps.values()])
    for name, d in maps.items():
        results[name] = dict(score(d, truth), on_common_pixels=errors(d, truth, common))
    results["common_pixels"] = round(float(common.mean()), 4)
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
