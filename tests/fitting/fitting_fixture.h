#pragma once
// Rendered ground truth for the fitting tests: the synthetic renderer's preset insect seen by
// the preset rig, frames rendered on demand, the truth as fitting parameters.

#include <vector>

#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "core/frame_source.h"
#include "fitting/insect_model.h"
#include "fitting/silhouette.h"
#include "synth/insect_renderer.h"
#include "synth/presets.h"

namespace wingbeat::test {

struct RenderedInsect {
  synth::Preset preset;
  CameraRig rig;
  synth::ImagingOptions imaging;
  double fps = 10000;
  double t0 = 0;  // time of frame 0 (s)

  explicit RenderedInsect(const std::string& preset_name, int width = 896, int height = 488)
      : preset(synth::MakePreset(preset_name)) {
    synth::RigOptions ro;
    ro.width = width;
    ro.height = height;
    rig = synth::PresetRig(ro);
  }

  double Time(int frame) const { return t0 + frame / fps; }

  // The three views of a frame, scaled to [0, 1].
  std::vector<cv::Mat> Render(int frame) const {
    const synth::InsectRenderer renderer(preset.morphology, preset.appearance, imaging);
    std::vector<cv::Mat> views;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const cv::Mat raw = renderer.RenderFrame(rig.cameras[c], preset.kinematics, Time(frame),
                                               1000003ull * frame + c);
      views.push_back(ToUnitFloat(raw, imaging.bit_depth));
    }
    return views;
  }

  fitting::ModelParameters Truth(int frame) const {
    const synth::InsectState s = preset.kinematics.Evaluate(Time(frame), preset.morphology);
    fitting::ModelParameters p;
    const Eigen::Quaterniond qb = s.world_from_body.rotation.normalized();
    p.body_rotation = {qb.x(), qb.y(), qb.z(), qb.w()};
    for (int k = 0; k < 3; ++k) p.body_translation[k] = s.world_from_body.translation(k);
    for (int w = 0; w < 2; ++w) {
      const auto& ws = s.wings[w];
      Eigen::Matrix3d r;
      r.col(0) = ws.axes_W.e_c;
      r.col(1) = ws.axes_W.e_r;
      r.col(2) = r.col(0).cross(r.col(1));
      const Eigen::Quaterniond q(r);
      p.wing_rotation[w] = {q.x(), q.y(), q.z(), q.w()};
      p.wing_bend[w] = ws.d_max_mm;
      p.wing_fold[w] = ws.gamma;
    }
    return p;
  }

  // Per-camera median backgrounds from 25 frames spread through the sequence (as the batch's).
  std::vector<fitting::BackgroundModel> Backgrounds(const fitting::SilhouetteOptions& so) const {
    std::vector<std::vector<cv::Mat>> frames(rig.cameras.size());
    for (int k = 0; k < 25; ++k) {
      const auto v = Render(k * 7);
      for (size_t c = 0; c < v.size(); ++c) frames[c].push_back(v[c]);
    }
    std::vector<fitting::BackgroundModel> out;
    for (const auto& f : frames) out.push_back(fitting::BackgroundModel::Estimate(f, so));
    return out;
  }

  double Beta() const { return DegToRad(preset.kinematics.stroke_plane_deg); }
  Eigen::Vector3d Up() const { return preset.kinematics.Up(); }
};

}  // namespace wingbeat::test
