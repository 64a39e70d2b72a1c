// Stretched rectilinear MAC grid: see grid.h for the layout.
#include "solver_bridge/ns/grid.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wingbeat::ns {

void ThrowOnPetscError(PetscErrorCode code, const char* what) {
  if (code == 0) return;
  const char* text = nullptr;
  PetscErrorMessage(code, &text, nullptr);
  throw MakeError("cfd: PETSc call failed (", what, "): ", text ? text : "unknown error");
}

Axis::Axis(std::vector<double> faces, bool periodic)
    : n_(int(faces.size()) - 1), periodic_(periodic), faces_(std::move(faces)) {
  if (n_ < 2) throw MakeError("cfd grid: an axis needs at least 2 cells, got ", n_);
  for (int i = 0; i < n_; ++i)
    if (!(faces_[i + 1] > faces_[i]))
      throw MakeError("cfd grid: face coordinates must increase (face ", i, ")");
  const double L = faces_[n_] - faces_[0];
  xf_.resize(n_ + 1 + 2 * kG);
  for (int i = -kG; i <= n_ + kG; ++i) {
    double x;
    if (i >= 0 && i <= n_) x = faces_[i];
    else if (periodic_) x = i < 0 ? faces_[n_ + i] - L : faces_[i - n_] + L;
    else x = i < 0 ? 2 * faces_[0] - faces_[-i] : 2 * faces_[n_] - faces_[2 * n_ - i];
    xf_[i + kG] = x;
  }
  xc_.resize(n_ + 2 * kG);
  dx_.resize(n_ + 2 * kG);
  for (int i = -kG; i < n_ + kG; ++i) {
    xc_[i + kG] = 0.5 * (xf(i) + xf(i + 1));
    dx_[i + kG] = xf(i + 1) - xf(i);
  }
  dxc_.assign(n_ + 2 * kG, 0.0);
  for (int i = -kG; i < n_ + kG - 1; ++i) dxc_[i + kG] = xc(i + 1) - xc(i);
}

Axis Axis::Uniform(double lo, double hi, int n, bool periodic) {
  std::vector<double> f(n + 1);
  for (int i = 0; i <= n; ++i) f[i] = lo + (hi - lo) * i / n;
  return Axis(std::move(f), periodic);
}

Axis Axis::SmoothPeriodic(double lo, double hi, int n, double a) {
  const double L = hi - lo;
  std::vector<double> f(n + 1);
  for (int i = 0; i <= n; ++i) {
    const double s = L * i / n;
    f[i] = lo + s - a * L / (2 * M_PI) * std::sin(2 * M_PI * s / L);
  }
  return Axis(std::move(f), true);
}

namespace {
// Widths h r, h r^2, ... h r^m summing exactly to `dist` (r <= max_ratio, m minimal).
std::vector<double> GrowingWidths(double h, double dist, double max_ratio) {
  std::vector<double> w;
  if (dist <= 1e-12) return w;
  if (dist < 1.5 * h || max_ratio <= 1.0) {
    const int m = std::max(1, int(std::lround(dist / h)));
    w.assign(m, dist / m);
    return w;
  }
  auto sum = [&](double r, int m) {
    double s = 0, x = h;
    for (int k = 0; k < m; ++k) s += (x *= r);
    return s;
  };
  int m = 1;
  while (sum(max_ratio, m) < dist) ++m;
  double a = 1.0, b = max_ratio;  // sum(a, m) <= dist <= sum(b, m) (for m >= dist / h)
  if (sum(1.0, m) > dist) {        // m cells of width >= h overshoot: shrink uniformly
    w.assign(m, dist / m);
    return w;
  }
  for (int it = 0; it < 200; ++it) {
    const double r = 0.5 * (a + b);
    (sum(r, m) < dist ? a : b) = r;
  }
  const double r = 0.5 * (a + b);
  double x = h;
  for (int k = 0; k < m; ++k) w.push_back(x *= r);
  const double s = sum(r, m);
  for (double& v : w) v *= dist / s;
  return w;
}
}  // namespace

Axis Axis::Stretched(double lo, double hi, double ulo, double uhi, double h, double max_ratio,
                     int multiple) {
  if (!(lo <= ulo && ulo < uhi && uhi <= hi) || h <= 0)
    throw MakeError("cfd grid: stretched axis needs lo <= ulo < uhi <= hi and h > 0 (got ", lo,
                    " ", ulo, " ", uhi, " ", hi, ", h ", h, ")");
  if (multiple > 1) {
    // Grow the uniform part until (n - 1) % multiple == 0, so that the DMDA coarsens for
    // geometric multigrid (poisson.h): by a cell at both ends first (a grid symmetric about
    // the near field stays symmetric: mirror-image wings get mirror-image forces), else a
    // cell at a time, alternating ends.
    const double hu0 = (uhi - ulo) / std::max(1, int(std::lround((uhi - ulo) / h)));
    for (int k = 0; k <= 2 * multiple && ulo - k * hu0 > lo && uhi + k * hu0 < hi; ++k) {
      const Axis a = Stretched(lo, hi, ulo - k * hu0, uhi + k * hu0, h, max_ratio, 1);
      if ((a.n() - 1) % multiple == 0) return a;
    }
    for (int k = 0; k < 4 * multiple; ++k) {
      const Axis a = Stretched(lo, hi, ulo, uhi, h, max_ratio, 1);
      if ((a.n() - 1) % multiple == 0) return a;
      const double step = (uhi - ulo) / std::max(1, int(std::lround((uhi - ulo) / h)));
      if (k % 2 == 0 && uhi + step < hi) uhi += step;
      else if (ulo - step > lo) ulo -= step;
      else if (uhi + step < hi) uhi += step;
      else break;
    }
    return Stretched(lo, hi, ulo, uhi, h, max_ratio, 1);
  }
  const int nu = std::max(1, int(std::lround((uhi - ulo) / h)));
  const double hu = (uhi - ulo) / nu;
  const std::vector<double> wl = GrowingWidths(hu, ulo - lo, max_ratio);
  std::vector<double> f{lo};
  double x = lo;
  for (auto it = wl.rbegin(); it != wl.rend(); ++it) f.push_back(x += *it);
  f.back() = ulo;
  for (int i = 1; i <= nu; ++i) f.push_back(ulo + (uhi - ulo) * i / nu);
  x = uhi;
  for (double w : GrowingWidths(hu, hi - uhi, max_ratio)) f.push_back(x += w);
  f.back() = hi;
  return Axis(std::move(f), false);
}

double Axis::MinWidth() const {
  double m = 1e300;
  for (int i = 0; i < n_; ++i) m = std::min(m, dx(i));
  return m;
}
double Axis::MaxWidth() const {
  double m = 0;
  for (int i = 0; i < n_; ++i) m = std::max(m, dx(i));
  return m;
}

int Axis::CellOf(double x) const {
  auto it = std::upper_bound(faces_.begin(), faces_.end(), x);
  int i = int(it - faces_.begin()) - 1;
  return std::clamp(i, 0, n_ - 1);
}

Grid::Grid(MPI_Comm comm, std::array<Axis, 3> axes,
           std::array<std::array<BoundaryCondition, 2>, 3> bc)
    : comm_(comm), axes_(std::move(axes)), bc_(bc) {
  DMBoundaryType bt[3];
  for (int d = 0; d < 3; ++d) {
    const bool p0 = bc_[d][0].type == BcType::kPeriodic, p1 = bc_[d][1].type == BcType::kPeriodic;
    if (p0 != p1 || p0 != axes_[d].periodic())
      throw MakeError("cfd grid: axis ", d, ": periodic boundaries must be set on both sides "
                      "and match the axis");
    if (bc_[d][0].type == BcType::kOutflow)
      throw MakeError("cfd grid: axis ", d, ": outflow is supported on the high side only");
    bt[d] = p0 ? DM_BOUNDARY_PERIODIC : DM_BOUNDARY_GHOSTED;
  }
  NS_CHECK(DMDACreate3d(comm_, bt[0], bt[1], bt[2], DMDA_STENCIL_BOX, n(0), n(1), n(2),
                        PETSC_DECIDE, PETSC_DECIDE, PETSC_DECIDE, 1, 1, nullptr, nullptr, nullptr,
                        &da_));
  NS_CHECK(DMSetUp(da_));
  PetscInt pm, pn, pp;
  const PetscInt *lx, *ly, *lz;
  NS_CHECK(DMDAGetInfo(da_, nullptr, nullptr, nullptr, nullptr, &pm, &pn, &pp, nullptr, nullptr,
                       nullptr, nullptr, nullptr, nullptr));
  NS_CHECK(DMDAGetOwnershipRanges(da_, &lx, &ly, &lz));
  NS_CHECK(DMDACreate3d(comm_, bt[0], bt[1], bt[2], DMDA_STENCIL_STAR, n(0), n(1), n(2), pm, pn,
                        pp, 1, 1, lx, ly, lz, &da_star_));
  NS_CHECK(DMSetUp(da_star_));
  NS_CHECK(DMDAGetCorners(da_, &xs_, &ys_, &zs_, &xm_, &ym_, &zm_));
  NS_CHECK(DMDAGetGhostCorners(da_, &gxs_, &gys_, &gzs_, &gxm_, &gym_, &gzm_));
}

Grid::~Grid() {
  DMDestroy(&da_star_);
  DMDestroy(&da_);
}

View Grid::OwnedView(PetscScalar* a) const {
  return View{a, xs_, ys_, zs_, xm_, ym_, zm_};
}
View Grid::GhostView(PetscScalar* a) const {
  return View{a, gxs_, gys_, gzs_, gxm_, gym_, gzm_};
}

Eigen::Vector3d Grid::Position(int c, int i, int j, int k) const {
  Eigen::Vector3d x(axes_[0].xc(i), axes_[1].xc(j), axes_[2].xc(k));
  if (c < 3) x[c] = axes_[c].xf((c == 0 ? i : c == 1 ? j : k) + 1);
  return x;
}

std::string Grid::Describe() const {
  std::ostringstream s;
  s << n(0) << "x" << n(1) << "x" << n(2) << " cells (" << CellCount() << "), domain ["
    << axes_[0].lo() << "," << axes_[0].hi() << "]x[" << axes_[1].lo() << "," << axes_[1].hi()
    << "]x[" << axes_[2].lo() << "," << axes_[2].hi() << "], h_min " << axes_[0].MinWidth()
    << ", h_max " << std::max({axes_[0].MaxWidth(), axes_[1].MaxWidth(), axes_[2].MaxWidth()});
  return s.str();
}

VecArray::VecArray(Vec v, bool read_only) : v_(v), ro_(read_only) {
  if (!v_) return;
  if (ro_) NS_CHECK(VecGetArrayRead(v_, const_cast<const PetscScalar**>(&a_)));
  else NS_CHECK(VecGetArray(v_, &a_));
}
VecArray::~VecArray() {
  if (!v_) return;
  if (ro_) VecRestoreArrayRead(v_, const_cast<const PetscScalar**>(&a_));
  else VecRestoreArray(v_, &a_);
}

}  // namespace wingbeat::ns
