// A development report, not a check: tracks a rendered sequence from the true first frame and
// prints per-frame errors against the truth. Run with
//   build/tests/fitting_tests --gtest_also_run_disabled_tests --gtest_filter='*TrackingReport*'
// (WB_PRESET=encarsia|hover, WB_FRAMES=N, WB_NOHAIR=1 to draw the wings without hairs).

#include <chrono>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fitting/fit_batch.h"
#include "fitting/frame_fitter.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

TEST(TrackingReport, DISABLED_Sequence) {
  const char* preset = std::getenv("WB_PRESET") ? std::getenv("WB_PRESET") : "encarsia";
  const int frames = std::getenv("WB_FRAMES") ? std::atoi(std::getenv("WB_FRAMES")) : 60;
  test::RenderedInsect ins(preset);
  if (std::getenv("WB_T0")) ins.t0 = std::atof(std::getenv("WB_T0")) / ins.preset.kinematics.frequency_hz;
  if (std::getenv("WB_NOHAIR")) ins.preset.appearance.draw_hairs = false;
  if (std::getenv("WB_YAW")) ins.preset.kinematics.body.yaw_deg = std::atof(std::getenv("WB_YAW"));
  if (std::getenv("WB_MIRROR")) {  // cam2 on the other side (−Y): which wing is hard to see?
    Camera& c = ins.rig.cameras[1];
    const Eigen::Vector3d eye(0.06 * 210, -210, 0.04 * 210);
    c.cam_from_world = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  }
  std::vector<std::vector<cv::Mat>> bg_frames(3);
  for (int k = 0; k < 25; ++k) {
    auto v = ins.Render(k * 7);
    for (int c = 0; c < 3; ++c) bg_frames[c].push_back(v[c]);
  }
  fitting::SilhouetteOptions so;
  if (std::getenv("WB_WTH")) so.wing_threshold = std::atof(std::getenv("WB_WTH"));
  std::vector<fitting::BackgroundModel> bgs;
  for (int c = 0; c < 3; ++c) bgs.push_back(fitting::BackgroundModel::Estimate(bg_frames[c], so));
  fitting::FrameFitterOptions fo;
  if (std::getenv("WB_BENDP")) fo.prior_bend_over_r = std::atof(std::getenv("WB_BENDP"));
  if (std::getenv("WB_BENDMAX")) fo.max_bend_over_r = std::atof(std::getenv("WB_BENDMAX"));
  if (std::getenv("WB_ROTP")) fo.prior_wing_rotation_deg = std::atof(std::getenv("WB_ROTP"));
  if (std::getenv("WB_COLL")) fo.collision_weight = std::atof(std::getenv("WB_COLL"));
  if (std::getenv("WB_EDGE")) fo.edge_weight = std::atof(std::getenv("WB_EDGE"));
  if (std::getenv("WB_HID")) fo.hidden_margin_px = std::atof(std::getenv("WB_HID"));
  if (std::getenv("WB_EDGEMAX")) fo.edge_max_distance_px = std::atof(std::getenv("WB_EDGEMAX"));
  // WB_DROP=c fits with camera c (1-based) left out: which view misleads a wing?
  const int drop = std::getenv("WB_DROP") ? std::atoi(std::getenv("WB_DROP")) - 1 : -1;
  CameraRig fit_rig = ins.rig;
  if (drop >= 0) fit_rig.cameras.erase(fit_rig.cameras.begin() + drop);
  fitting::FrameFitter fitter(fit_rig, ins.preset.morphology, fo);
  std::vector<fitting::ModelParameters> hist;
  double ms_total = 0;
  double se[4] = {0, 0, 0, 0};
  int n = 0;
  for (int frame = 0; frame < frames; ++frame) {
    const auto views = ins.Render(frame);
    const fitting::ModelParameters truth = ins.Truth(frame);
    if (std::getenv("WB_GEOM")) {  // model surface at the truth vs the renderer's surface
      const synth::InsectState st = ins.preset.kinematics.Evaluate(ins.Time(frame), ins.preset.morphology);
      const double rr = ins.preset.morphology.wing.WingLength();
      for (int w = 0; w < 2; ++w) {
        const Side side = st.wings[w].side;
        const Eigen::Vector3d base = truth.WorldFromBody() *
            (side == Side::kRight ? ins.preset.morphology.body.right_hinge_b : ins.preset.morphology.body.left_hinge_b);
        double worst = 0;
        for (double xi : {0.2 * rr, 0.3 * rr, 0.6 * rr})
          for (double eta : {-0.05, 0.05}) {
            const Eigen::Vector3d a = fitting::WingPointInWorld(base, truth.wing_rotation[fitting::WingIndex(side)].data(),
                &truth.wing_bend[fitting::WingIndex(side)], fitting::WingSign(side), xi, eta, rr);
            worst = std::max(worst, (a - st.wings[w].SurfacePoint(xi, eta, rr)).norm());
          }
        std::printf("  geom %s: dm %.4f  max |model - render| %.2e mm\n", SideName(side), st.wings[w].d_max_mm, worst);
      }
    }
    const fitting::ModelParameters pred = hist.empty() ? truth
        : fitting::PredictNext(hist.back(), hist.size() > 1 ? &hist[hist.size() - 2] : nullptr);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<fitting::Silhouette> sil;
    for (int c = 0, fc = 0; c < 3; ++c) {
      if (c == drop) continue;
      sil.push_back(fitting::MakeSilhouette(views[c], bgs[c], so, fitter.RoiFor(pred, fc++)));
    }
    fitting::FrameFitResult r = fitter.Fit(sil, pred, &pred);
    if (std::getenv("WB_MULTI") && !hist.empty()) {  // also from the last fit held still
      fitting::FrameFitResult r2 = fitter.Fit(sil, hist.back(), &pred);
      if (r2.cost < r.cost) r = r2;
      if (std::getenv("WB_MULTI")[0] == '3') {  // and each wing's pitch mirrored, ψ → π − ψ
        FrameKinematics pf;
        pred.ToFrame(ins.Beta(), ins.Up(), &pf);
        for (int w = 0; w < 2; ++w) {
          FrameKinematics fl = pf;
          fl.wings[w].psi = kPi - pf.wings[w].psi;
          const fitting::ModelParameters s0 = fitting::ModelParameters::FromFrame(fl, ins.Beta(), ins.Up());
          fitting::FrameFitResult r4 = fitter.Fit(sil, s0, &s0);
          if (r4.cost < r.cost) r = r4;
        }
      }
      if (std::getenv("WB_MULTI")[0] >= '2') {  // and from the prediction unbent
        fitting::ModelParameters flat = pred;
        flat.wing_bend = {0, 0};
        fitting::FrameFitResult r3 = fitter.Fit(sil, flat, &flat);
        if (r3.cost < r.cost) r = r3;
      }
    }
    if (std::getenv("WB_FROMTRUTH")) {  // objective or optimiser? the same fit started at the truth
      const fitting::FrameFitResult rt = fitter.Fit(sil, truth, &pred);
      FrameKinematics a, b;
      truth.ToFrame(ins.Beta(), ins.Up(), &a);
      rt.parameters.ToFrame(ins.Beta(), ins.Up(), &b);
      std::printf("  cost from prediction %.1f, from truth %.1f (errors there:", r.cost, rt.cost);
      for (int w = 0; w < 2; ++w)
        std::printf(" w%d %.1f %.1f %.1f", w, RadToDeg(b.wings[w].phi - a.wings[w].phi), RadToDeg(b.wings[w].theta - a.wings[w].theta),
                    RadToDeg(UnwrapNear(b.wings[w].psi, a.wings[w].psi) - a.wings[w].psi));
      std::printf(")\n");
    }
    if (const char* dump = std::getenv("WB_DUMP")) {  // darkness + wing mask + truth outline
      for (size_t c = 0; c < sil.size(); ++c) {
        cv::Mat img;
        sil[c].darkness.convertTo(img, CV_8U, 255);
        cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
        std::vector<std::vector<cv::Point>> cs;
        cv::findContours(sil[c].wing_mask.clone(), cs, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
        cv::drawContours(img, cs, -1, cv::Scalar(0, 255, 0), 1);
        const fitting::ProjectedModel pm = fitter.Project(truth, static_cast<int>(c));
        auto poly = [&](const std::vector<cv::Point2f>& q, cv::Scalar col) {
          std::vector<cv::Point> pts;
          for (const auto& x : q) pts.emplace_back(cvRound(x.x - sil[c].roi.x), cvRound(x.y - sil[c].roi.y));
          cv::polylines(img, std::vector<std::vector<cv::Point>>{pts}, true, col, 1);
        };
        for (const auto& b : pm.body_parts) poly(b, cv::Scalar(255, 0, 0));
        poly(pm.wings[0], cv::Scalar(0, 0, 255));
        poly(pm.wings[1], cv::Scalar(255, 0, 255));
        const fitting::ProjectedModel fm = fitter.Project(r.parameters, static_cast<int>(c));
        poly(fm.wings[0], cv::Scalar(0, 255, 255));
        poly(fm.wings[1], cv::Scalar(255, 255, 0));
        for (int w = 0; w < 2; ++w) {
          cv::Mat m = cv::Mat::zeros(sil[c].darkness.size(), CV_8U);
          std::vector<cv::Point> pts;
          for (const auto& x : pm.wings[w]) pts.emplace_back(cvRound(x.x - sil[c].roi.x), cvRound(x.y - sil[c].roi.y));
          cv::fillPoly(m, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
          cv::erode(m, m, cv::Mat());
          std::vector<float> v;
          for (int y = 0; y < m.rows; ++y)
            for (int x = 0; x < m.cols; ++x)
              if (m.at<uint8_t>(y, x) && !sil[c].body_mask.at<uint8_t>(y, x)) v.push_back(sil[c].darkness.at<float>(y, x));
          std::sort(v.begin(), v.end());
          if (!v.empty()) std::printf("  c%zu w%d darkness p10 %.2f p50 %.2f p90 %.2f (n %zu)\n", c, w, v[v.size() / 10], v[v.size() / 2], v[v.size() * 9 / 10], v.size());
        }
        cv::resize(img, img, cv::Size(), 3, 3, cv::INTER_NEAREST);
        cv::imwrite(std::string(dump) + "_f" + std::to_string(frame) + "_c" + std::to_string(c) + ".png", img);
      }
    }
    ms_total += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    hist.push_back(r.parameters);
    FrameKinematics tf, rf;
    truth.ToFrame(ins.Beta(), ins.Up(), &tf);
    r.parameters.ToFrame(ins.Beta(), ins.Up(), &rf);
    std::printf("f%3d it%3d iou", frame, r.iterations);
    for (double o : r.overlap) std::printf(" %.2f", o);
    std::printf(" (truth");
    for (size_t c = 0; c < sil.size(); ++c)
      std::printf(" %.2f", fitter.Overlap(fitter.Project(truth, static_cast<int>(c)), sil[c]));
    std::printf(") |");
    for (int w = 0; w < 2; ++w) {
      const double dphi = RadToDeg(rf.wings[w].phi - tf.wings[w].phi);
      const double dth = RadToDeg(rf.wings[w].theta - tf.wings[w].theta);
      const double dpsi = RadToDeg(UnwrapNear(rf.wings[w].psi, tf.wings[w].psi) - tf.wings[w].psi);
      const double ddm = (rf.wings[w].d_max_mm - tf.wings[w].d_max_mm) / 0.61;
      std::printf(" w%d %6.2f %6.2f %6.2f %6.3f |", w, dphi, dth, dpsi, ddm);
      se[0] += dphi * dphi; se[1] += dth * dth; se[2] += dpsi * dpsi; se[3] += ddm * ddm; ++n;
    }
    std::printf(" body %.1f um  phi_true %.0f psi_true %.0f\n", 1000 * (rf.world_from_body.translation - tf.world_from_body.translation).norm(),
                RadToDeg(tf.wings[0].phi), RadToDeg(tf.wings[0].psi));
  }
  std::printf("RMS phi %.2f theta %.2f psi %.2f dm/R %.4f; %.1f ms/frame\n", std::sqrt(se[0] / n), std::sqrt(se[1] / n),
              std::sqrt(se[2] / n), std::sqrt(se[3] / n), ms_total / frames);
}

}  // namespace
}  // namespace wingbeat
