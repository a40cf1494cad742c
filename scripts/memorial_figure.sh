#!/usr/bin/env bash
# Scores hdrkit's radiance map of Debevec's Memorial Church stack against his memorial.hdr with the
# peer script (../shared/peers/memorial_reference.py), beside OpenCV's figure from the same script.
# Needs: pip install numpy opencv-python-headless; cargo build --release.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
data="$root/../shared/data/debevec_memorial"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
"$root/target/release/hdrkit" merge --exposures "$data/exposures.txt" -o "$tmp/memorial.pfm" "$@"
python3 "$root/../shared/peers/memorial_reference.py" --ours "$tmp/memorial.pfm"
