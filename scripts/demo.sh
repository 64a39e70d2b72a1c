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
echo "== wingbeat fit: six wingbeats, per frame with Ceres, scored against the synthetic truth"
# With the calibration just computed and no guess: the first frame comes from the automatic
# search (body from the opaque cores, wings from a coarse orientation search). The accuracy is
# scored in the truth's world, related to the calibration's through the true cameras (truth/).
$WB fit "$REC" --wingbeats 6 -o "$OUT/fits.json" --force
echo
echo "== wingbeat analyse: the fits (and, for comparison, the synthetic ground truth)"
$WB analyse "$OUT/fits.json" --recording "$REC" -o "$OUT/analysis" --force
$WB analyse sample_frames/truth/truth.json --recording "$REC" -o "$OUT/analysis_truth" --force | tail -3
echo
echo "== wingbeat export: CFD-ready kinematics at dt = 20 us, DLTdv point files and DLT coefficients"
$WB export "$OUT/analysis/kinematics.json" --format cfd --dt 2e-5 -o "$OUT/export" --force
$WB export "$OUT/analysis/kinematics.json" --format dltdv --calibration sample_frames/calibration.json \
  -o "$OUT/export" --force
$WB export --format dlt --calibration sample_frames/calibration.json -o "$OUT/export" --force
echo
echo "== wingbeat aero: forces and power, Table 1, quasi-steady model with its counterfactuals (seconds)"
$WB aero "$OUT/analysis/kinematics.json" --preset quick -o "$OUT/aero" --force
echo
echo "== wingbeat aero --backend ns: the bundled Navier-Stokes solver, quick preset (about 1 min)"
# Three wingbeats from rest, the last analysed; prints the quasi-steady row beside it and the
# ratio. The quick grid (c/3) is under-resolved and says so; --preset standard is the converged one.
# Two MPI ranks share the grid where this machine can start them (PETSc splits it; rank 0
# reports), else one process.
NS=("$WB")
if command -v mpirun >/dev/null 2>&1 && [ "$(nproc)" -ge 2 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  if mpirun -n 2 "$WB" --version >/dev/null 2>&1; then NS=(mpirun -n 2 "$WB"); fi
fi
"${NS[@]}" aero "$OUT/analysis/kinematics.json" --backend ns --preset quick -o "$OUT/aero_ns" --force
echo
echo "== the hindwing fold: a rendered fling whose hindwings fold up to 75 deg, fitted with gamma, its forces per part"
# Cheng & Sun's fling: the forewings open about the hindwings' leading edges while the hindwings
# stay together (docs/conventions.md section 6b). Rendered with the fold, fitted with the
# renderer's own cameras (no calibration step, to keep the demo short), analysed, and its
# quasi-steady forces split into the forewings' and hindwings' shares.
FOLD="$OUT/fling_fold"
$WB synth "$FOLD/recording" --fling-fold 75 --wingbeats 2.5 --no-calibration --force | tail -1
$WB fit "$FOLD/recording/recording.json" --calibration "$FOLD/recording/truth/cameras_true.json" \
  --wingbeats 2 -o "$FOLD/fits.json" --force | grep -E "fitted|RMS|gamma"
$WB analyse "$FOLD/fits.json" --recording "$FOLD/recording/recording.json" -o "$FOLD/analysis" \
  --force | tail -1
$WB aero "$FOLD/analysis/kinematics.json" --preset quick -o "$FOLD/aero" --force |
  grep -E "^recorded|^fore/hind|^fling"
echo
echo "outputs in $OUT/"
