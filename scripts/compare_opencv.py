#!/usr/bin/env python3
"""Speed of hdrkit beside OpenCV's photo module on the same stack and thread count.

    scripts/compare_opencv.py [--threads 2] [--repeat 7] [--stack opencv|memorial] [--hdrkit PATH]

Runs ../shared/peers/opencv_run.py (merge-debevec with the same response, calibrate-debevec) and
`hdrkit merge/calibrate --json` (which reports the time of the operation alone, decoding excluded,
like the peer script) and prints the ratios OpenCV time / hdrkit time (> 1: hdrkit is faster).
Needs: pip install numpy opencv-python-headless; a built hdrkit (cargo build --release).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED = os.path.join(ROOT, '..', 'shared')
PEER = os.path.join(SHARED, 'peers', 'opencv_run.py')


def exposures_file(kind, tmp):
    """An exposures list with absolute paths and seconds (OpenCV's list.txt holds 1/t)."""
    path = os.path.join(tmp, 'exposures.txt')
    with open(path, 'w') as out:
        if kind == 'opencv':
            d = os.path.join(SHARED, 'data', 'opencv_hdr_testdata', 'exposures')
            for line in open(os.path.join(d, 'list.txt')):
                if line.strip():
                    name, inv = line.split()
                    out.write(f'{os.path.join(d, name)} {1.0 / float(inv)!r}\n')
        else:
            d = os.path.join(SHARED, 'data', 'debevec_memorial')
            for line in open(os.path.join(d, 'exposures.txt')):
                line = line.split('#', 1)[0].strip()
                if line:
                    name, t = line.split()[:2]
                    out.write(f'{os.path.join(d, name)} {t}\n')
    return path


def run_json(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f'{" ".join(cmd)} failed:\n{r.stderr}')
    return json.loads(r.stdout.strip().splitlines()[-1] if cmd[0] == sys.executable else r.stdout)


def hdrkit_median(cmd, key, repeat):
    """Median over `repeat` processes of the time hdrkit reports for the operation."""
    run_json(cmd)  # warm-up (file cache)
    return statistics.median(run_json(cmd)['timing_ms'][key] for _ in range(repeat))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--repeat', type=int, default=7)
    ap.add_argument('--stack', choices=['opencv', 'memorial'], default='opencv')
    ap.add_argument('--hdrkit', default=os.path.join(ROOT, 'target', 'release', 'hdrkit'))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ex = exposures_file(a.stack, tmp)
        resp = os.path.join(tmp, 'response.csv')
        t = str(a.threads)
        hk = [a.hdrkit, '--json', '--threads', t]
        cv_cal = run_json([sys.executable, PEER, 'calibrate-debevec', '--exposures', ex, '--threads', t,
                           '--repeat', str(a.repeat), '--out', resp])
        cv_merge = run_json([sys.executable, PEER, 'merge-debevec', '--exposures', ex, '--threads', t,
                             '--repeat', str(a.repeat), '--response', resp])
        ours_cal = hdrkit_median(hk + ['calibrate', '--method', 'debevec', '--sampling', 'grid', '--samples', '70', '--lambda', '10', '--weight', 'triangle',
                                       '--exposures', ex, '-o', os.path.join(tmp, 'ours.csv')], 'calibrate', a.repeat)
        # In-process repeats (median after the first), as the peer script times OpenCV.
        ours_merge = hdrkit_median(hk + ['merge', '--method', 'debevec', '--repeat', str(a.repeat + 1), '--response', resp, '--weight',
                                         'triangle', '--exposures', ex, '-o', os.path.join(tmp, 'ours.pfm')],
                                   'merge', 3)
    result = {
        'stack': a.stack, 'threads': a.threads, 'repeat': a.repeat,
        'merge_debevec': {'opencv_ms': cv_merge['median_ms'], 'hdrkit_ms': ours_merge,
                          'ratio': cv_merge['median_ms'] / ours_merge},
        'calibrate_debevec': {'opencv_ms': cv_cal['median_ms'], 'hdrkit_ms': ours_cal,
                              'ratio': cv_cal['median_ms'] / ours_cal},
    }
    print(json.dumps(result, indent=2))


if __name__ == '__main__':
    main()
