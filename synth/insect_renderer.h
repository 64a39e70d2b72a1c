#pragma once
// Renders what a backlit high-speed camera records of a flying insect: a dark, nearly opaque
// body (ellipsoid silhouettes, exact outlines), semi-transparent bent wing membranes drawn as
// the real 3-D surface of CONVENTIONS §6 (so they foreshorten and fold), a fringe of marginal
// hairs, a leading-edge vein, legs and antennae that the fitting model does not contain,
// optical and motion blur, noise and quantization (synth/imaging.h).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "core/morphology.h"
#include "synth/imaging.h"
#include "synth/kinematics_model.h"
#include "synth/raster.h"

namespace wingbeat::synth {

// A thin cylinder chain fixed to the body (a leg or an antenna), points in the body frame B.
struct Appendage {
  std::string name;
  std::vector<Eigen::Vector3d> points_b;
  double radius_mm = 0.006;
};

// How membranes and marginal hairs form the image (two models, so that a fitting tested on both
// learns neither):
//  kLayered     a membrane's optical density grows as 1/|cos i| (i: the angle between the view
//               ray and the wing normal), capped at membrane_min_transmittance; each hair is a
//               fibre hair_diameter_mm thick of transmittance hair_transmittance.
//  kSaturating  a membrane darkens by D = D_max (1 − exp(−k / |cos i|)), D_max =
//               membrane_max_darkening and k such that face-on it darkens by
//               1 − membrane_transmittance; each hair is a line one pixel wide of opacity
//               hair_line_opacity, its direction jittered by up to hair_jitter_deg.
enum class ImageFormation { kLayered, kSaturating };
const char* ImageFormationName(ImageFormation f);

// How the insect looks, beyond the morphology the fitting uses.
struct InsectAppearance {
  bool draw_body = true;
  bool draw_wings = true;
  bool draw_hairs = true;
  bool draw_vein = true;
  bool draw_appendages = true;
  double body_transmittance = 0.05;      // body and appendages: dark, nearly opaque
  double membrane_transmittance = 0.6;   // wing membrane seen face-on
  // Seen obliquely a membrane absorbs along a longer path: T = t^(1/|cos i|), capped at this
  // value so an edge-on wing stays a finite dark line.
  double membrane_min_transmittance = 0.15;
  double vein_width_mm = 0.006;          // leading-edge vein along the stalk
  double vein_extent = 0.45;             // ... from the base to this fraction of R
  double vein_transmittance = 0.25;
  double hair_length_trailing_mm = 0.075;  // marginal fringe: long at the hind margin and tip
  double hair_length_leading_mm = 0.025;   // ... short along the leading edge
  double hair_spacing_mm = 0.008;
  double hair_diameter_mm = 0.0015;
  double hair_transmittance = 0.2;       // of a pixel fully covered by hair
  double hair_start = 0.3;               // no hairs on the stalk (fraction of R)
  double hair_distal_lean = 0.35;        // hairs lean toward the tip
  std::vector<Appendage> appendages;
  ImageFormation formation = ImageFormation::kLayered;
  double membrane_max_darkening = 0.85;  // kSaturating only
  double hair_line_opacity = 0.3;        // kSaturating only
  double hair_jitter_deg = 8;            // kSaturating only
  int ellipsoid_outline_vertices = 72;
  int span_stations = 48;                // wing strips along the span (plus every outline ξ)

  void Check() const;
  nlohmann::json ToJson() const;
};

// The membrane inside a planform that includes the brim of marginal hairs (what the renderer
// draws as membrane when it draws the hairs): each outline vertex moved back along its hair by
// the hair's length, ramped in over 0.1 R beyond the hairless stalk.
Planform MembranePlanform(const Planform& planform, const InsectAppearance& appearance);

class InsectRenderer {
 public:
  InsectRenderer(Morphology morphology, InsectAppearance appearance, ImagingOptions imaging);

  const Morphology& morphology() const { return morphology_; }
  const InsectAppearance& appearance() const { return appearance_; }
  const ImagingOptions& imaging() const { return imaging_; }

  // Depth defocus: the optical blur grows by `px_per_mm` (Gaussian sigma, px) per mm that the
  // insect's body origin lies nearer or farther than `focus_point_W` along a camera's axis
  // (added in quadrature to the imaging's blur; one blur per camera and frame). Off by default.
  void SetDefocus(const Eigen::Vector3d& focus_point_W, double px_per_mm);
  double BlurSigmaPx(const Camera& camera, const std::vector<InsectState>& instants) const;

  // The instants averaged over the exposure of a frame whose time stamp (the centre of the
  // exposure) is time_s.
  std::vector<InsectState> ExposureInstants(const KinematicsModel& model, double time_s) const;

  // Mean transmittance (1 = clear) over the instants, optically blurred, on the returned ROI of
  // the image (empty when nothing is in view).
  cv::Rect RenderTransmittance(const Camera& camera, const std::vector<InsectState>& instants,
                               cv::Mat* transmittance) const;

  // A recorded frame (CV_8U, or CV_16U for 12 bits). `frame_seed` fixes noise and flicker;
  // `signal` (optional) receives the noise-free image in DN (CV_32F).
  cv::Mat RenderFrame(const Camera& camera, const std::vector<InsectState>& instants,
                      uint64_t frame_seed, cv::Mat* signal = nullptr) const;
  cv::Mat RenderFrame(const Camera& camera, const KinematicsModel& model, double time_s,
                      uint64_t frame_seed, cv::Mat* signal = nullptr) const {
    return RenderFrame(camera, ExposureInstants(model, time_s), frame_seed, signal);
  }

 private:
  struct Station {  // a span station of the flat planform: chord [eta_lo, eta_hi] at xi
    double xi, eta_lo, eta_hi;
  };
  struct Hair {  // root and tip in flat wing coordinates
    Eigen::Vector2d root, tip;
  };
  // Polygons of one instant in image pixels, ready for the two accumulators.
  struct Projected {
    std::vector<Eigen::Vector2d> points;
    std::vector<int> begin;      // polygon i: points[begin[i] .. begin[i+1])
    std::vector<float> weight;
    std::vector<uint8_t> layer;  // 0 = body coverage (clamped union), 1 = optical density
    void Add(const Eigen::Vector2d* p, int n, float w, uint8_t l);
    void AddSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width_px,
                    float w, uint8_t l, double extend_px);
  };
  void Project(const Camera& camera, const InsectState& state, Projected* out) const;
  void ProjectWing(const Camera& camera, const WingState& wing, Projected* out) const;
  // The membrane between the stations' leading (le) and trailing (te) edge points; a folded
  // wing's strips split at the hindwing boundary (§6b).
  void ProjectMembrane(const Camera& camera, const WingState& wing,
                       const std::vector<Eigen::Vector3d>& le3,
                       const std::vector<Eigen::Vector3d>& te3,
                       const std::vector<Eigen::Vector2d>& le,
                       const std::vector<Eigen::Vector2d>& te, Projected* out) const;

  Morphology morphology_;
  InsectAppearance appearance_;
  ImagingOptions imaging_;
  Eigen::Vector3d focus_point_W_ = Eigen::Vector3d::Zero();
  double defocus_px_per_mm_ = 0;
  std::vector<Station> stations_;
  std::vector<Hair> hairs_;
};

}  // namespace wingbeat::synth
