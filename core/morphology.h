#pragma once
// Fixed morphology of one insect: the wing planform (CONVENTIONS §6) and the body (§2) in B.
// JSON in and out; the planform also from CSV or from a microscope image of a cut-off wing.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include "core/conventions.h"

namespace wingbeat {

// Closed polygon in flat wing coordinates (ξ, η) in mm: ξ along the pitch axis from the base,
// η from the pitch axis toward the trailing edge. Stored counter-clockwise in (ξ, η), without a
// repeated last vertex. The right wing's planform; the left wing is its mirror (§5).
class Planform {
 public:
  Planform() = default;
  // Validates: ≥ 3 finite vertices, non-zero area, no self-intersection, ξ ≥ −1e-9·R.
  // `origin` names the source in error messages.
  explicit Planform(std::vector<Eigen::Vector2d> outline, const std::string& origin = "planform");

  const std::vector<Eigen::Vector2d>& outline() const { return outline_; }
  double WingLength() const { return length_; }      // R = max ξ
  double Area() const { return area_; }              // S
  double MeanChord() const { return area_ / length_; }  // c̄ = S / R
  double RadiusOfGyration() const { return r2_; }    // r₂ = √(∫∫ ξ² dA / S)
  // Chord extent [η_min, η_max] at span station ξ (the polygon's intersection with the line).
  // Returns false where the station misses the planform.
  bool ChordAt(double xi, double* eta_min, double* eta_max) const;

  // CSV with two columns ξ, η in mm (an optional header line; '#' comments).
  static Planform FromCsv(const std::filesystem::path& path);
  void WriteCsv(const std::filesystem::path& path) const;

 private:
  std::vector<Eigen::Vector2d> outline_;
  double length_ = 0, area_ = 0, r2_ = 0;
};

// How to turn a microscope image of a cut-off wing into a planform.
struct PlanformImageOptions {
  double mm_per_pixel = 0;          // image scale (required)
  Eigen::Vector2d base_px{0, 0};    // wing base (pitch-axis origin), pixel coordinates
  Eigen::Vector2d tip_px{0, 0};     // a point on the pitch axis at the tip side
  // Which side of base→tip (in the image) the trailing edge lies: +1 right, −1 left, 0 = the
  // side holding more area (a wing's pitch axis lies near its leading edge).
  int trailing_side = 0;
  bool dark_wing_on_bright = true;  // backlit microscope slide: wing darker than background
  double simplify_px = 0.5;         // Douglas–Peucker tolerance of the contour
  // > 0: also extract the membrane inside the brim of marginal hairs (Morphology::membrane), as
  // what survives a morphological opening of the dark region by a disk this wide (px). It must
  // be wider than a hair and narrower than the membrane's narrowest part (the stalk); the hairs
  // are thin lines a disk cannot fit in, so the opening removes them and keeps the membrane.
  double hair_opening_px = 0;
  void Check() const;
};
// The whole wing, hair tips included (the seed's model wing, §2.2): the planform.
Planform PlanformFromImage(const std::filesystem::path& image_path,
                           const PlanformImageOptions& options);

// Both outlines of one image, in the same (ξ, η) frame: the planform and, with
// `hair_opening_px` > 0, the membrane, every vertex of which lies within the planform (the
// check Morphology::FromJson makes). An opening that leaves no membrane, or one that removes
// nothing (no brim at this width), is an error naming the image.
struct WingImageOutlines {
  Planform planform;
  Planform membrane;  // empty without hair_opening_px
};
WingImageOutlines WingOutlinesFromImage(const std::filesystem::path& image_path,
                                        const PlanformImageOptions& options);

// A solid ellipsoid of the body in B: centre, semi-axes and orientation (axes columns in B).
struct Ellipsoid {
  std::string name;
  Eigen::Vector3d center_b = Eigen::Vector3d::Zero();
  Eigen::Vector3d semi_axes = Eigen::Vector3d::Ones();  // mm, along the ellipsoid's own axes
  Eigen::Quaterniond body_from_ellipsoid = Eigen::Quaterniond::Identity();
};

// Body geometry in the body frame B (§2). Consistency with the frame's definition is checked:
// the hinge midpoint is the origin, R_b − L_b has no z_b component, A − H points along +x_b.
struct BodyMorphology {
  Eigen::Vector3d head_b{-0.3, 0, 0};
  Eigen::Vector3d abdomen_tip_b{0.4, 0, 0};
  Eigen::Vector3d left_hinge_b{0, -0.1, 0};
  Eigen::Vector3d right_hinge_b{0, 0.1, 0};
  std::vector<Ellipsoid> ellipsoids;

  double HingeDistance() const { return (right_hinge_b - left_hinge_b).norm(); }  // l_r
  double BodyLength() const { return (abdomen_tip_b - head_b).norm(); }
  // Mean of the ellipsoids' centres in B (the origin without ellipsoids): the point a roll
  // about the long axis turns the body's outline about least.
  Eigen::Vector3d EllipsoidCentroid() const {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Ellipsoid& e : ellipsoids) c += e.center_b;
    return ellipsoids.empty() ? c : Eigen::Vector3d(c / double(ellipsoids.size()));
  }
  void Check(const std::string& origin) const;
};

// The fore/hindwing boundary of §6b: two points (ξ, η) in mm on the line about which the
// hindwing folds (the hindwing's leading edge). Valid when both are finite, within the
// planform's span 0 ≤ ξ ≤ R, distinct and not on one chord line (ξ differs, so the normal
// toward the trailing edge is defined); Check throws naming wing.hindwing_boundary_xi_eta_mm.
struct HindwingBoundary {
  Eigen::Vector2d a{0, 0};
  Eigen::Vector2d b{0, 0};
  void Check(const Planform& wing, const std::string& origin) const;
  // η of the boundary line at ξ (a_ξ ≠ b_ξ, which Check ensures).
  double EtaAt(double xi) const { return a.y() + (xi - a.x()) / (b.x() - a.x()) * (b.y() - a.y()); }
};

// The outline with a vertex inserted wherever an edge crosses the boundary line, so every edge
// lies on one side of it: mapped through the folded surface (§6b) its vertices give the folded
// outline exactly.
std::vector<Eigen::Vector2d> OutlineSplitAtHindwingBoundary(
    const std::vector<Eigen::Vector2d>& outline, const HindwingBoundary& boundary);

struct Morphology {
  std::string name;
  Planform wing;  // right wing; the left is its mirror
  // The membrane alone, inside the brim of marginal hairs (the seed's Figure 2a), when it was
  // measured; empty otherwise. `wing` is the whole planform, hair tips included (seed §2.2):
  // the model's shape. The membrane's edge is what shows where a wing lies over the other.
  Planform membrane;
  BodyMorphology body;
  // Where the hindwing folds (§6b); without it the wing does not fold whatever γ.
  std::optional<HindwingBoundary> hindwing_boundary;

  bool HasMembrane() const { return !membrane.outline().empty(); }
  // The §6b fold of either wing at γ (rad); HindwingFold::None() without a boundary.
  HindwingFold<double> Fold(double gamma) const;

  static Morphology FromJson(const nlohmann::json& j, const std::string& origin);
  nlohmann::json ToJson() const;
  static Morphology Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;
};

}  // namespace wingbeat
