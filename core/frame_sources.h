#pragma once
// Opens the frame source a manifest's camera entry names, resolving its paths against the
// manifest's folder.

#include <memory>
#include <optional>

#include "core/frame_source.h"
#include "core/recording_manifest.h"

namespace wingbeat {

// `stated_bit_depth` is the manifest's bit_depth for the camera, if any: 16-bit image files
// carry no effective bit count, so it tells a 12-bit camera's PNGs from full 16-bit ones.
std::unique_ptr<FrameSource> OpenFrameSource(const FrameSourceSpec& spec,
                                             const RecordingManifest& manifest,
                                             std::optional<int> stated_bit_depth = std::nullopt);

}  // namespace wingbeat
