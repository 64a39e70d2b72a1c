#!/usr/bin/env bash
# The README's main-job command: installs dependencies, builds, and runs the pipeline on
# sample_frames/ (outputs under out/sample/).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/bootstrap.sh
scripts/build.sh
WB=build/app/wingbeat
REC=sample_frames/recording.json
mkdir -p out/sample
echo "== wingbeat info"
$WB info "$REC"
echo "== wingbeat morphology"
$WB morphology sample_frames/morphology.json
