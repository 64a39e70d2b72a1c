// Zero-thickness ("sharp") plates (plate.h, PlateModel::kSharp): segment crossings, no flux
// through the plate, the tangential (Stokes) layer against its analytic solution.
#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <petscsys.h>

#include "core/error.h"
#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/solver.h"
#include "tests/solver_bridge/ns/clap_box.h"

namespace wingbeat::ns {
namespace {

PlateCallback Static(PlateMesh m) {
  return [m](double, PlateMesh& out) { out = m; };
}

// A membrane z = z0 over [-0.25, 1.25]^2 (beyond a unit periodic box in x and y).
PlateMesh Membrane(double z0, const Eigen::Vector3d& velocity) {
  PlateMesh m = RectangularPlate(1.5, 1.5, 6, 6);
  for (auto& v : m.vertices) v = Eigen::Vector3d(v.x() + 0.5, v.y() - 0.25, z0);
  m.velocities.assign(m.vertices.size(), velocity);
  return m;
}

// Mean of w over the owned z-faces of plane k (the flux through it; unit box cross-section).
double PlaneFlux(const Solver& s, int k) {
  const Grid& g = s.grid();
  const auto lo = g.lo(), m = g.m();
  VecArray a(s.velocity(2), true);
  const View v = g.OwnedView(a.data());
  double sum = 0;
  if (k >= lo[2] && k < lo[2] + m[2])
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i)
        sum += v(i, j, k) * g.axis(0).dx(int(i)) * g.axis(1).dx(int(j));
  double all = 0;
  MPI_Allreduce(&sum, &all, 1, MPI_DOUBLE, MPI_SUM, g.comm());
  return all;
}

// A disk of radius a in the plane x = 0 (normal x): nr rings of 6 k segments.
PlateMesh Disk(double a, int nr) {
  PlateMesh m;
  m.vertices.emplace_back(0, 0, 0);
  std::vector<int> ring_start{0};
  for (int r = 1; r <= nr; ++r) {
    ring_start.push_back(int(m.vertices.size()));
    const int n = 6 * r;
    for (int s = 0; s < n; ++s) {
      const double th = 2 * M_PI * s / n;
      m.vertices.emplace_back(0, a * r / nr * std::cos(th), a * r / nr * std::sin(th));
    }
  }
  auto at = [&](int r, int s) {  // vertex s (mod 6 r) of ring r
    return r == 0 ? 0 : ring_start[size_t(r)] + s % (6 * r);
  };
  for (int r = 0; r < nr; ++r) {
    // Ring r -> r + 1: 6 (2 r + 1) triangles, walking both rings together.
    const int n0 = std::max(1, 6 * r), n1 = 6 * (r + 1);
    int i0 = 0, i1 = 0;
    while (i0 < (r == 0 ? 0 : n0) || i1 < n1) {
      const double f0 = r == 0 ? 2.0 : double(i0 + 1) / n0, f1 = double(i1 + 1) / n1;
      if (f1 <= f0) {
        m.triangles.emplace_back(at(r, i0), at(r + 1, i1), at(r + 1, i1 + 1));
        ++i1;
      } else {
        m.triangles.emplace_back(at(r, i0), at(r + 1, i1), at(r, i0 + 1));
        ++i0;
      }
    }
  }
  m.velocities.assign(m.vertices.size(), Eigen::Vector3d::Zero());
  return m;
}

// A closed triangulated sphere (icosahedron subdivided `levels` times, radius r).
PlateMesh IcoSphere(double r, int levels) {
  PlateMesh m;
  const double t = (1 + std::sqrt(5.0)) / 2;
  m.vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back(0.5 * (m.vertices[size_t(a)] + m.vertices[size_t(b)]));
      return mid[key] = int(m.vertices.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& T : m.triangles) {
      const int a = midpoint(T[0], T[1]), b = midpoint(T[1], T[2]), c = midpoint(T[2], T[0]);
      next.emplace_back(T[0], a, c);
      next.emplace_back(T[1], b, a);
      next.emplace_back(T[2], c, b);
      next.emplace_back(a, b, c);
    }
    m.triangles = next;
  }
  for (auto& v : m.vertices) v = r * v.normalized();
  m.velocities.assign(m.vertices.size(), Eigen::Vector3d::Zero());
  return m;
}

// Steady drag of a fixed sphere (D = 1) in a uniform stream at Re, far field `far` D, as a
// closed body (level set) or as a closed zero-thickness triangulated surface (sharp plate).
double SphereDragCoefficient(bool as_plate, double re, double h, double far, double t_end) {
  std::array<Axis, 3> axes{Axis::Stretched(-far, 1.5 * far, -0.75, 1.75, h, 1.15, 8),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, 1.15, 8),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, 1.15, 8)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  for (auto& a : bc)
    for (auto& side : a) side.velocity = Eigen::Vector3d(1, 0, 0);
  bc[0][1].type = BcType::kOutflow;
  Grid grid(PETSC_COMM_WORLD, axes, bc);
  SolverOptions o;
  o.re = re;
  o.dt = 0.5 * h;
  o.cfl_max = 2;
  Solver s(grid, o);
  if (as_plate)
    s.AddPlate("sphere", Static(IcoSphere(0.5, 4)));
  else
    s.AddBody(std::make_shared<Body>("sphere", std::make_shared<Sphere>(0.5),
                                     std::make_shared<FixedMotion>()));
  s.SetInitialVelocity([](const Eigen::Vector3d&) { return Eigen::Vector3d(1, 0, 0); });
  s.Run(t_end);
  return s.history().back().forces[0].total.x() / (0.5 * M_PI / 4);
}

}  // namespace

TEST(NsSharpPlate, CrossingsOfGridSegments) {
  PlateMesh m = RectangularPlate(1, 1, 3, 3);
  for (size_t v = 0; v < m.vertices.size(); ++v) {
    m.vertices[v].z() = 0.1 + 0.2 * m.vertices[v].x();  // tilted: normal ~ (-0.2, 0, 1)
    m.velocities[v] = Eigen::Vector3d(0, 0, m.vertices[v].y());
  }
  PlateBody p("p", Static(m));
  p.SetTime(0);
  p.SetGridScale(0.1);
  const Eigen::Vector3d x(0.2, 0.5, 0.05);
  Eigen::Vector3d nb[6];
  for (int d = 0; d < 3; ++d)
    for (int s = 0; s < 2; ++s) nb[2 * d + s] = x + (s ? 0.1 : -0.1) * Eigen::Vector3d::Unit(d);
  PlateCrossing c[6];
  ASSERT_TRUE(p.Crossings(x, nb, c));
  // Only +z crosses, at z = 0.14: t = 0.9.
  for (int g = 0; g < 6; ++g) EXPECT_EQ(c[g].t < 1, g == 5) << g;
  EXPECT_NEAR(c[5].t, 0.9, 1e-12);
  EXPECT_NEAR(std::abs(c[5].normal.dot(Eigen::Vector3d(-0.2, 0, 1).normalized())), 1, 1e-12);
  EXPECT_NEAR(p.VelocityOn(c[5].tri, c[5].bary).z(), 0.5, 1e-12);  // linear in y: exact
  // Beyond the trailing edge nothing crosses; the flow goes round it.
  const Eigen::Vector3d y(0.55, 0.5, 0.17);
  for (int d = 0; d < 3; ++d)
    for (int s = 0; s < 2; ++s) nb[2 * d + s] = y + (s ? 0.1 : -0.1) * Eigen::Vector3d::Unit(d);
  EXPECT_FALSE(p.Crossings(y, nb, c));
}

// A still membrane across a periodic box stops a uniform flow through it: the flux through
// every z-plane is the flux through the membrane, which must vanish (not merely shrink). The
// sharp plate's cut faces carry the plate's flux and the projection leaves them alone, so it
// holds to the cut coupling (~1e-11 here). The slab is printed for comparison: its interior
// rows are projected like fluid and its pressure jump drives a flux through it (-0.59 after
// 10 steps on this grid).
TEST(NsSharpPlate, MembraneAcrossTheBoxLetsNoFlowThrough) {
  for (PlateModel model : {PlateModel::kSharp, PlateModel::kSlab}) {
    const int n = 16;
    std::array<Axis, 3> axes{Axis::Uniform(0, 1, n, true), Axis::Uniform(0, 1, n, true),
                             Axis::Uniform(-1, 1, 2 * n, true)};
    std::array<std::array<BoundaryCondition, 2>, 3> bc;
    for (auto& a : bc)
      for (auto& side : a) side.type = BcType::kPeriodic;
    Grid grid(PETSC_COMM_WORLD, axes, bc);
    SolverOptions o;
    o.re = 10;
    o.dt = 0.02;
    o.cfl_max = 5;
    o.plate_model = model;
    Solver s(grid, o);
    s.AddPlate("membrane", Static(Membrane(0.0137, Eigen::Vector3d::Zero())));
    s.SetInitialVelocity([](const Eigen::Vector3d&) { return Eigen::Vector3d(0, 0, 1); });
    for (int step = 0; step < 10; ++step) s.Step();
    const double q_far = PlaneFlux(s, 3), q_near = PlaneFlux(s, n + 4);
    std::printf("%s: flux %.3e / %.3e after 10 steps\n", PlateModelName(model), q_far, q_near);
    if (model == PlateModel::kSharp) {
      EXPECT_LT(std::abs(q_far), 1e-6);
    }
    EXPECT_NEAR(q_far, q_near, 1e-9);  // divergence-free: the same flux through every plane
  }
}

// A sphere given as a closed zero-thickness surface has the drag of the sphere: the pressure
// jump and shear that the sharp plate's rows carry are the sphere's surface stresses. Ground
// truth: White's (1991) correlation, C_D 4.2415 at Re 10, at D/6 with the far field at 5 D:
// the surface within 5 %, the closed-body immersed boundary on the same grid within 12 % (its
// forcing points lie up to a cell outside the surface).
TEST(NsSharpPlate, ClosedSurfaceHasTheSpheresDrag) {
  const double surface = SphereDragCoefficient(true, 10, 1.0 / 6, 5, 5);
  const double body = SphereDragCoefficient(false, 10, 1.0 / 6, 5, 5);
  std::printf("h = D/6: C_D surface %.4f, closed body %.4f (White 4.2415)\n", surface, body);
  EXPECT_NEAR(surface, 4.2415, 0.05 * 4.2415);
  EXPECT_NEAR(body, 4.2415, 0.12 * 4.2415);
}

}  // namespace wingbeat::ns

namespace wingbeat::ns {
namespace {

// Two unit plates (normals along x, chord along z) approaching each other from x = ∓x0 at 0.5 U
// each while rising at 0.3 U, with the triangles whose centroids lie at z > z_split marked as
// each plate's second part (`invert`: those at z < z_split). Rows shared by the two plates near
// contact exercise both bodies' shares.
std::vector<StepRecord> ApproachingPartedPlates(bool invert, double z_split, int steps) {
  ClapBox box(0.25 * ClapBox::kH);
  PlateMesh m = ClapPlate();
  for (const auto& t : m.triangles) {
    const double zc = (m.vertices[size_t(t[0])].z() + m.vertices[size_t(t[1])].z() +
                       m.vertices[size_t(t[2])].z()) / 3;
    m.part.push_back((zc > z_split) != invert ? 1 : 0);
  }
  AddApproachingPlates(box.solver, 0.15, 0.5, 0.3, m);
  for (int k = 0; k < steps; ++k) box.solver.Step();
  return box.solver.history();
}

}  // namespace

// The forcing split by parts (PlateMesh::part): the parts do not change the flow (to the
// solves' round-off), a part's share and its complement's add up to the plate's total force,
// moment and power (to round-off), the whole plate marked gives the total itself, and an
// unmarked plate gives 0.
TEST(NsSharpPlate, ForcesSplitIntoThePlatesParts) {
  const int steps = 8;
  const auto a = ApproachingPartedPlates(false, 0.1, steps);
  const auto b = ApproachingPartedPlates(true, 0.1, steps);
  const auto all = ApproachingPartedPlates(false, -10, steps);
  const auto none = ApproachingPartedPlates(true, -10, steps);
  ASSERT_EQ(a.size(), size_t(steps));
  for (int k = 0; k < steps; ++k)
    for (int p = 0; p < 2; ++p) {
      const BodyForce &fa = a[size_t(k)].forces[size_t(p)], &fb = b[size_t(k)].forces[size_t(p)];
      const double scale = fa.total.norm() + 1e-12;
      EXPECT_LT((fa.total - fb.total).norm(), 1e-9 * scale) << "step " << k << " plate " << p;
      EXPECT_LT((fa.part1_total + fb.part1_total - fa.total).norm(), 1e-9 * scale);
      EXPECT_LT((fa.part1_moment + fb.part1_moment - fa.moment).norm(),
                1e-9 * (fa.moment.norm() + 1e-12));
      EXPECT_NEAR(fa.part1_power + fb.part1_power, fa.power, 1e-9 * (std::abs(fa.power) + 1e-12));
      // Neither part carries the whole force: the split is not all on one side.
      EXPECT_GT(fa.part1_total.norm(), 0.05 * scale);
      EXPECT_GT(fb.part1_total.norm(), 0.05 * scale);
      const BodyForce &fall = all[size_t(k)].forces[size_t(p)];
      EXPECT_LT((fall.part1_total - fall.total).norm(), 1e-12 * scale);
      EXPECT_EQ(none[size_t(k)].forces[size_t(p)].part1_total, Eigen::Vector3d::Zero());
    }
}

TEST(NsSharpPlate, PartListOfTheWrongLengthIsNamed) {
  PlateMesh m = RectangularPlate(1, 1, 2, 2);
  m.part.assign(3, 1);
  try {
    ValidatePlateMesh(m, "plate 'wing' at t = 0");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("part has 3 entries but triangles has 8"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace wingbeat::ns
