#pragma once
// The camera rig of a recording: its wingbeat calibration file, or its DLT coefficients.

#include <vector>

#include "calib/camera.h"
#include "calib/dlt.h"
#include "core/recording_manifest.h"

namespace wingbeat {

struct ImageSize {
  int width = 0, height = 0;
};

// Calibration file (recording.json "calibration"): loaded, cameras reordered to the manifest's
// order and checked by name. DLT file ("dlt"): one column per manifest camera, in manifest
// order, decomposed with CameraFromDlt (distortion zero); image sizes come from `image_sizes`
// (one per manifest camera) or, when empty, from each camera's frame source. The DLT image
// origin convention is `dlt_origin` (calib/dlt.h; default DLTdv's). gravity_W is the manifest's.
CameraRig LoadRigForRecording(const RecordingManifest& manifest,
                              const std::vector<ImageSize>& image_sizes,
                              DltImageOrigin dlt_origin = DltImageOrigin::kDltdv);
CameraRig LoadRigForRecording(const RecordingManifest& manifest);

}  // namespace wingbeat
