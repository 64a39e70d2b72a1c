#include "core/recording.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/frame_sources.h"

namespace wingbeat {
namespace {

// Containers round frame rates (e.g. a time base of 1/10000 s) and headers print shutter times
// with few digits; beyond this relative difference two statements genuinely disagree.
constexpr double kRelativeTolerance = 1e-3;

bool Agree(double a, double b) {
  return std::abs(a - b) <= kRelativeTolerance * std::max(std::abs(a), std::abs(b));
}

std::string Format(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, value);
  return buf;
}

std::string ShutterText(double shutter_s) {
  if (shutter_s <= 0) return "unknown";
  return Format("%.4g s", shutter_s) + " (1/" + Format("%.0f", 1.0 / shutter_s) + ")";
}

}  // namespace

Recording::Recording(Recording&&) noexcept = default;
Recording& Recording::operator=(Recording&&) noexcept = default;
Recording::~Recording() = default;

Recording Recording::Open(const std::filesystem::path& manifest_path) {
  return Open(RecordingManifest::Load(manifest_path));
}

Recording Recording::Open(const RecordingManifest& manifest) {
  const std::string origin = manifest.manifest_path.string();
  if (manifest.cameras.empty()) throw MakeError(origin, ": the recording has no camera");
  Recording r;
  r.manifest_ = manifest;
  for (const CameraStreamSpec& spec : manifest.cameras) {
    const std::string who = origin + ": camera '" + spec.name + "'";
    std::unique_ptr<FrameSource> source;
    try {
      source = OpenFrameSource(spec.source, manifest, spec.bit_depth);
    } catch (const Error& e) {
      throw MakeError(who, ": ", e.what());
    }
    RecordingCamera cam;
    cam.name = spec.name;
    cam.spec = spec;
    cam.source = source->Info();
    cam.frame_offset = spec.frame_offset;
    cam.bit_depth = cam.source.bit_depth;

    if (spec.frame_rate_hz && cam.source.frame_rate_hz > 0 &&
        !Agree(*spec.frame_rate_hz, cam.source.frame_rate_hz))
      throw MakeError(who, ": frame_rate_hz is ", *spec.frame_rate_hz, " in the manifest but ",
                      cam.source.frame_rate_hz, " in ", cam.source.description);
    cam.frame_rate_hz = spec.frame_rate_hz.value_or(cam.source.frame_rate_hz);
    if (spec.shutter_s && cam.source.shutter_s > 0 && !Agree(*spec.shutter_s, cam.source.shutter_s))
      throw MakeError(who, ": shutter_s is ", *spec.shutter_s, " in the manifest but ",
                      cam.source.shutter_s, " in ", cam.source.description);
    cam.shutter_s = spec.shutter_s.value_or(cam.source.shutter_s);
    if (spec.bit_depth && *spec.bit_depth != cam.source.bit_depth)
      throw MakeError(who, ": bit_depth is ", *spec.bit_depth, " in the manifest but ",
                      cam.source.bit_depth, " in ", cam.source.description);
    if (cam.source.num_frames <= 0) throw MakeError(who, ": no frames");
    if (cam.shutter_s > 0 && cam.frame_rate_hz > 0 &&
        cam.shutter_s > (1 + 1e-9) / cam.frame_rate_hz)
      throw MakeError(who, ": shutter_s ", cam.shutter_s, " s is longer than the frame interval ",
                      1.0 / cam.frame_rate_hz, " s (", cam.frame_rate_hz, " Hz)");

    r.cameras_.push_back(cam);
    r.sources_.push_back(std::move(source));
  }

  // Synchronized cameras run at one rate; a camera at another rate is a wrong manifest.
  for (const RecordingCamera& cam : r.cameras_) {
    if (cam.frame_rate_hz <= 0) continue;
    if (r.frame_rate_hz_ == 0) {
      r.frame_rate_hz_ = cam.frame_rate_hz;
    } else if (!Agree(r.frame_rate_hz_, cam.frame_rate_hz)) {
      std::ostringstream rates;
      for (const RecordingCamera& c : r.cameras_)
        rates << " " << c.name << "=" << c.frame_rate_hz << " Hz";
      throw MakeError(origin, ": cameras run at different frame rates:", rates.str());
    }
  }

  long long begin = std::numeric_limits<long long>::min();
  long long end = std::numeric_limits<long long>::max();
  for (const RecordingCamera& cam : r.cameras_) {
    begin = std::max(begin, cam.SyncFirst());
    end = std::min(end, cam.SyncLast() + 1);
  }
  if (begin >= end) {
    std::ostringstream ranges;
    for (const RecordingCamera& cam : r.cameras_)
      ranges << "; " << cam.name << " has frames 0.." << cam.source.num_frames - 1
             << " with frame_offset " << cam.frame_offset << " -> synchronized frames "
             << cam.SyncFirst() << ".." << cam.SyncLast();
    throw MakeError(origin, ": the cameras' frame ranges do not overlap after frame offsets",
                    ranges.str());
  }
  r.sync_begin_ = static_cast<int>(begin);
  r.sync_end_ = static_cast<int>(end);
  return r;
}

const RecordingCamera& Recording::camera(int i) const {
  if (i < 0 || i >= NumCameras())
    throw MakeError(manifest_.manifest_path.string(), ": camera index ", i, " out of range (",
                    NumCameras(), " cameras)");
  return cameras_[static_cast<size_t>(i)];
}

double Recording::SyncDurationS() const {
  return frame_rate_hz_ > 0 ? NumSyncFrames() / frame_rate_hz_ : 0;
}

cv::Mat Recording::Read(int cam, int k) {
  const RecordingCamera& c = camera(cam);
  if (k < sync_begin_ || k >= sync_end_)
    throw MakeError(manifest_.manifest_path.string(), ": camera '", c.name,
                    "': synchronized frame ", k, " is outside the common range [", sync_begin_,
                    ", ", sync_end_, ")");
  const int own = k + c.frame_offset;
  try {
    return sources_[static_cast<size_t>(cam)]->Read(own);
  } catch (const Error& e) {
    throw MakeError("camera '", c.name, "', synchronized frame ", k, " (its frame ", own,
                    "): ", e.what());
  }
}

std::vector<cv::Mat> Recording::ReadAll(int k) {
  std::vector<cv::Mat> frames;
  frames.reserve(cameras_.size());
  for (int c = 0; c < NumCameras(); ++c) frames.push_back(Read(c, k));
  return frames;
}

std::string Recording::Describe() const {
  std::ostringstream out;
  out << NumCameras() << (NumCameras() == 1 ? " camera" : " cameras")
      << (NumCameras() == 3 ? "" : " (a full rig has 3)") << "\n";
  for (const RecordingCamera& c : cameras_) {
    const FrameSourceInfo& s = c.source;
    out << "  " << c.name << ": " << s.kind << " " << s.description << "\n"
        << "    frames " << s.num_frames << ", " << s.width << "x" << s.height << " px, "
        << c.bit_depth << " bit, "
        << (c.frame_rate_hz > 0 ? Format("%.6g Hz", c.frame_rate_hz) : "frame rate unknown")
        << ", shutter " << ShutterText(c.shutter_s) << "\n"
        << "    frame_offset " << c.frame_offset << ", start frame " << s.start_frame
        << ", synchronized frames " << c.SyncFirst() << ".." << c.SyncLast() << "\n";
    if (!s.trigger_time.empty()) out << "    trigger time " << s.trigger_time << " (UTC)\n";
  }
  out << "synchronized range: frames [" << sync_begin_ << ", " << sync_end_ << "), "
      << NumSyncFrames() << " frames";
  if (frame_rate_hz_ > 0)
    out << ", " << Format("%.6g", SyncDurationS() * 1000) << " ms at "
        << Format("%.6g", frame_rate_hz_) << " Hz";
  else
    out << " (frame rate unknown: duration unknown)";
  out << "\n";
  return out.str();
}

}  // namespace wingbeat
