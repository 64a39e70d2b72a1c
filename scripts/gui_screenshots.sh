#!/usr/bin/env bash
# Reproducible screenshots of wingbeat-gui for the README: docs/gui_main.png (three views with
# the model overlay, timeline, controls) and docs/gui_calibration.png (detected target corners
# and reprojection residuals per camera). Real X windows under Xvfb (xvfb-run -a); Qt's
# offscreen platform when xvfb-run is missing. Scratch files go to out/gui/.
#
# The main screenshot opens sample_frames/recording.json with its own (bundle-adjusted)
# calibration.json, sets frame 0 from the truth ("Guess from truth": the truth is carried into
# the calibration's world through truth/cameras_true.json, as `wingbeat fit --guess-from-truth`
# does), fits six wingbeats forward with the GUI's "Fit forward" path and shows frame $FRAME with
# the fitted overlay and the timeline (raw + smooth curves). Results go to out/gui/fits.json.
set -euo pipefail
cd "$(dirname "$0")/.."
GUI=${GUI:-build/app/gui/wingbeat-gui}
OUT=out/gui
FRAME=${FRAME:-14}
mkdir -p "$OUT" docs
if command -v xvfb-run >/dev/null; then
  RUN=(xvfb-run -a -s "-screen 0 1920x1080x24")
else
  export QT_QPA_PLATFORM=offscreen
  RUN=()
fi
# The calibration the recording names (`wingbeat calibrate`), if it is missing.
if [ ! -f sample_frames/calibration.json ]; then
  "${WINGBEAT:-build/app/wingbeat}" calibrate sample_frames/calibration/calibration_images.json \
    -o sample_frames/calibration.json --force
fi
rm -f "$OUT"/fits.json "$OUT"/fits.csv "$OUT"/fits.autosave.json
"${RUN[@]}" "$GUI" sample_frames/recording.json --results "$OUT/fits.json" --guess-from-truth 0 \
  --fit-wingbeats "${WINGBEATS:-6}" --frame "$FRAME" --size 1500x900 --screenshot docs/gui_main.png
"${RUN[@]}" "$GUI" sample_frames/recording.json --results "$OUT/fits.json" \
  --calibration-screenshot docs/gui_calibration.png
ls -l docs/gui_main.png docs/gui_calibration.png
