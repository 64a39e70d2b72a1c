#!/usr/bin/env bash
# Reproducible screenshots of wingbeat-gui for the README: docs/gui_main.png (three views with
# the model overlay, timeline, controls) and docs/gui_calibration.png (detected target corners
# and reprojection residuals per camera). Real X windows under Xvfb (xvfb-run -a); Qt's
# offscreen platform when xvfb-run is missing. Scratch files go to out/gui/.
#
# The main screenshot fits frames 0..29 with the GUI's own "Fit range" path, starting from the
# truth's pose of frame 0 ("Guess from truth"), and shows frame 14. It uses a copy of the
# manifest that points at the renderer's true rig (truth/cameras_true.json): at the time of
# writing sample_frames/calibration.json does not reproduce the truth's world frame (the
# truth pose lands off the insect with it; see the GUI section of README.md). The calibration
# screenshot uses sample_frames/recording.json and its calibration.json as they are.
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
sed -e 's#"folder": "#"folder": "../../sample_frames/#' \
    -e 's#"calibration": "calibration.json"#"calibration": "../../sample_frames/truth/cameras_true.json"#' \
    -e 's#"morphology": "#"morphology": "../../sample_frames/#' \
    -e 's#"truth": "#"truth": "../../sample_frames/#' \
    sample_frames/recording.json > "$OUT/recording.json"
rm -f "$OUT"/fits.json "$OUT"/fits.csv "$OUT"/fits.autosave.json
"${RUN[@]}" "$GUI" "$OUT/recording.json" --results "$OUT/fits.json" --guess-from-truth 0 \
  --fit-end 30 --frame "$FRAME" --size 1600x950 --screenshot docs/gui_main.png
"${RUN[@]}" "$GUI" sample_frames/recording.json --results "$OUT/fits_calibrated.json" \
  --calibration-screenshot docs/gui_calibration.png
