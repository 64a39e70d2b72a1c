#include "calib/rig_loader.h"

#include "core/error.h"
#include "core/frame_sources.h"

namespace wingbeat {

CameraRig LoadRigForRecording(const RecordingManifest& m, const std::vector<ImageSize>& sizes,
                              DltImageOrigin dlt_origin) {
  const std::string origin = m.manifest_path.string();
  if (!m.calibration.empty() && !m.dlt.empty())
    throw MakeError(origin, ": give either 'calibration' or 'dlt', not both");
  CameraRig rig;
  if (!m.calibration.empty()) {
    const CameraRig loaded = CameraRig::Load(m.Resolve(m.calibration));
    if (m.cameras.empty()) {
      rig = loaded;
    } else {
      for (const auto& c : m.cameras) {
        bool found = false;
        for (const auto& lc : loaded.cameras)
          if (lc.name == c.name) rig.cameras.push_back(lc), found = true;
        if (!found)
          throw MakeError(m.Resolve(m.calibration).string(), ": has no camera named '", c.name,
                          "' (named by ", origin, ")");
      }
    }
  } else if (!m.dlt.empty()) {
    const auto path = m.Resolve(m.dlt);
    const auto coeffs = ReadDltFile(path);
    if (coeffs.size() != m.cameras.size())
      throw MakeError(path.string(), ": has ", coeffs.size(), " DLT columns, ", origin,
                      " names ", m.cameras.size(), " cameras (one column per camera, in order)");
    for (size_t i = 0; i < coeffs.size(); ++i) {
      ImageSize sz;
      if (i < sizes.size()) {
        sz = sizes[i];
      } else {
        const auto src = OpenFrameSource(m.cameras[i].source, m, m.cameras[i].bit_depth);
        sz = {src->Info().width, src->Info().height};
      }
      if (sz.width <= 0 || sz.height <= 0)
        throw MakeError(origin, ": camera '", m.cameras[i].name,
                        "': image size unknown (needed to convert DLT image coordinates)");
      rig.cameras.push_back(
          CameraFromDlt(m.cameras[i].name, sz.width, sz.height, coeffs[i], dlt_origin));
    }
  } else {
    throw MakeError(origin, ": names neither a 'calibration' nor a 'dlt' file");
  }
  rig.gravity_W = m.gravity_W.normalized();
  return rig;
}

CameraRig LoadRigForRecording(const RecordingManifest& manifest) {
  return LoadRigForRecording(manifest, {}, DltImageOrigin::kDltdv);
}

}  // namespace wingbeat
