#!/usr/bin/env bash
# Regenerates sample_frames/: a small synthetic Encarsia formosa recording (three cameras,
# 10 000 fps, 180 frames = 6.5 wingbeats starting 0.2 T before a foremost position, so six
# complete wingbeats; 8-bit PNG, calibration-target images, ground truth).
# Usage: scripts/make_sample_frames.sh [path/to/wingbeat]   (default: build/app/wingbeat)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/build/app/wingbeat}"
[[ -x "$bin" ]] || { echo "no wingbeat binary at $bin (build first, or pass its path)" >&2; exit 1; }
# 416x320 at ~8 um/px (3.3 x 2.6 mm) keeps the whole insect in view through the slow ascent;
# --noise 0.35 (sigma ~0.8 DN on the background) keeps the noisy PNGs small (< 30 MB in all).
"$bin" synth "$root/sample_frames" --preset encarsia --fps 10000 --frames 180 \
  --start-phase -0.2 --size 416x320 --bits 8 --noise 0.35 --seed 1 --target-grid 7x5 --pitch-mm 0.25 --poses 15 --png-compression 9 --force -q
du -sh "$root/sample_frames"
