#!/usr/bin/env python3
"""Leave-one-out exposure prediction, OpenCV beside hdrkit, on the same frames.

    scripts/check_stack_opencv.py [--stack memorial|frobisher|opencv] [--hdrkit PATH]

For each exposure: OpenCV's CalibrateDebevec + MergeDebevec (../shared/peers/opencv_run.py) on the
other frames, then the map is re-exposed to the held-out time through OpenCV's response and scored
against the real frame by `hdrkit reexpose --compare` (PSNR, mean absolute code error over the
well-exposed values) — the same scoring `hdrkit check-stack` applies to its own pipelines, which
are run too. Prints one JSON object: per-frame and mean figures for each pipeline.
Needs: pip install numpy opencv-python-headless; cargo build --release.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from fractions import Fraction

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(ROOT, '..', 'shared')
PEER = os.path.join(SHARED, 'peers', 'opencv_run.py')


def frames(kind):
    if kind == 'memorial':
        d = os.path.join(SHARED, 'data', 'debevec_memorial')
        rows = [l.split('#', 1)[0].split() for l in open(os.path.join(d, 'exposures.txt'))]
        return [(os.path.join(d, r[0]), float(Fraction(r[1]))) for r in rows if r]
    if kind == 'frobisher':
        d = os.path.join(SHARED, 'data', 'colour_hdri_tests_datasets', 'frobisher_001')
        return [(os.path.join(d, f), t) for f, t in [('IMG_2600.jpg', 0.125), ('IMG_2601.jpg', 1.0), ('IMG_2602.jpg', 8.0)]]
    d = os.path.join(SHARED, 'data', 'opencv_hdr_testdata', 'exposures')
    rows = [l.split() for l in open(os.path.join(d, 'list.txt')) if l.strip()]
    return [(os.path.join(d, n), 1.0 / float(v)) for n, v in rows]  # list.txt holds 1/t


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f'{" ".join(cmd)} failed:\n{r.stderr}')
    return json.loads(r.stdout.strip().splitlines()[-1] if cmd[0] == sys.executable else r.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--stack', choices=['memorial', 'frobisher', 'opencv'], default='memorial')
    ap.add_argument('--hdrkit', default=os.path.join(ROOT, 'target', 'release', 'hdrkit'))
    a = ap.parse_args()
    fr = frames(a.stack)
    out = {'stack': a.stack, 'pipelines': {}}
    with tempfile.TemporaryDirectory() as tmp:
        full = os.path.join(tmp, 'all.txt')
        with open(full, 'w') as f:
            f.writelines(f'{p} {t!r}\n' for p, t in fr)
        rows = []
        for k, (held, t) in enumerate(fr):
            ex = os.path.join(tmp, f'without{k}.txt')
            with open(ex, 'w') as f:
                f.writelines(f'{p} {tt!r}\n' for i, (p, tt) in enumerate(fr) if i != k)
            resp, pfm = os.path.join(tmp, 'r.csv'), os.path.join(tmp, 'm.pfm')
            run([sys.executable, PEER, 'calibrate-debevec', '--exposures', ex, '--repeat', '0', '--out', resp])
            run([sys.executable, PEER, 'merge-debevec', '--exposures', ex, '--repeat', '0', '--response', resp, '--out', pfm])
            s = run([a.hdrkit, '--json', 'reexpose', pfm, '--response', resp, '--time', repr(t), '--compare', held])
            rows.append({'name': held, 'time': t, 'psnr_db': s['compare']['psnr_db'],
                         'mean_abs_code_error': s['compare']['mean_abs_code_error']})
        out['pipelines']['opencv CalibrateDebevec + MergeDebevec'] = {
            'mean_psnr_db': sum(r['psnr_db'] for r in rows) / len(rows),
            'mean_abs_code_error': sum(r['mean_abs_code_error'] for r in rows) / len(rows), 'frames': rows}
        for merge in ['debevec', 'robertson', 'noise-optimal']:
            j = run([a.hdrkit, '--json', 'check-stack', '--merge', merge, '--exposures', full])
            out['pipelines'][f'hdrkit debevec calibration + {merge} merge'] = {
                'mean_psnr_db': j['mean_psnr_db'], 'mean_abs_code_error': j['mean_abs_code_error'], 'frames': j['frames']}
    print(json.dumps(out, indent=1))


if __name__ == '__main__':
    main()
