#include "core/frame_source.h"

#include "core/error.h"
#include "core/frame_sources.h"
#include "core/image_sequence_source.h"
#include "core/phantom_cine.h"
#include "core/photron.h"
#include "core/video_source.h"

namespace wingbeat {

cv::Mat ToUnitFloat(const cv::Mat& frame, int bit_depth) {
  if (frame.channels() != 1 || (frame.depth() != CV_8U && frame.depth() != CV_16U))
    throw MakeError("ToUnitFloat: expected a single-channel 8- or 16-bit frame");
  const int container_bits = frame.depth() == CV_8U ? 8 : 16;
  if (bit_depth < 1 || bit_depth > container_bits)
    throw MakeError("ToUnitFloat: bit depth ", bit_depth, " does not fit a ", container_bits,
                    "-bit frame");
  cv::Mat unit;
  frame.convertTo(unit, CV_32F, 1.0 / ((1 << bit_depth) - 1));
  return unit;
}

std::unique_ptr<FrameSource> OpenFrameSource(const FrameSourceSpec& spec,
                                             const RecordingManifest& manifest,
                                             std::optional<int> stated_bit_depth) {
  if (spec.type == "image_sequence") {
    ImageSequenceOptions options;
    options.folder = manifest.Resolve(spec.folder);
    options.pattern = spec.pattern;
    options.first_number = spec.first_number;
    options.sixteen_bit_depth = stated_bit_depth;
    return std::make_unique<ImageSequenceSource>(options);
  }
  if (spec.type == "video") return std::make_unique<VideoSource>(manifest.Resolve(spec.path));
  if (spec.type == "mraw") {
    const std::filesystem::path header =
        spec.header.empty() ? std::filesystem::path() : manifest.Resolve(spec.header);
    return std::make_unique<MrawSource>(manifest.Resolve(spec.path), header);
  }
  if (spec.type == "cine") return std::make_unique<CineSource>(manifest.Resolve(spec.path));
  throw MakeError(manifest.manifest_path.string(), ": unknown source type '", spec.type,
                  "' (expected image_sequence, video, mraw or cine)");
}

}  // namespace wingbeat
