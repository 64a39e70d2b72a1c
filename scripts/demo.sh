#!/usr/bin/env bash
# The README's main-job command: installs dependencies, builds, and runs the pipeline on
# sample_frames/ (outputs under out/sample/ and the calibration beside the manifest).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh
scripts/build.sh
WB=build/app/wingbeat
REC=sample_frames/recording.json
OUT=out/sample
mkdir -p "$OUT"
echo "== wingbeat info: what the recording holds"
$WB info "$REC"
echo
echo "== wingbeat calibrate: Ceres bundle adjustment over the target images"
$WB calibrate sample_frames/calibration/calibration_images.json -o sample_frames/calibration.json --force
echo
echo "== wingbeat morphology"
$WB morphology sample_frames/morphology.json
echo
echo "== wingbeat analyse: the synthetic ground truth (until per-frame fitting lands, issue 4)"
$WB analyse sample_frames/truth/truth.json --recording "$REC" -o "$OUT/analysis_truth" --force
echo
echo "== wingbeat export: CFD-ready kinematics at dt = 20 us and DLTdv point files"
$WB export "$OUT/analysis_truth/kinematics.json" --format cfd --dt 2e-5 -o "$OUT/export" --force
$WB export "$OUT/analysis_truth/kinematics.json" --format dltdv --calibration sample_frames/truth/cameras_true.json \
  -o "$OUT/export" --force
echo
echo "outputs in $OUT/"
