#pragma once
// Stretched rectilinear MAC (staggered) grid on a PETSc DMDA.
//
// Cell (i,j,k) spans [xf_i, xf_{i+1}] x [yf_j, yf_{j+1}] x [zf_k, zf_{k+1}]; the pressure lives at
// the centre xc_i = (xf_i + xf_{i+1})/2, u at the face x = xf_{i+1} (the cell's +x face), v at
// y = yf_{j+1}, w at z = zf_{k+1}. All four fields share one DMDA layout (N cells per axis).
// Spacing is uniform (h) in the near field and grows geometrically (ratio r) to the far field.
// On a non-periodic axis the low boundary face is the ghost index -1 and the high boundary
// face is the owned index N-1 of the normal velocity component.
//
// Dimensionless units throughout: length c̄ (or sphere diameter D), velocity U, time c̄/U.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <petscdmda.h>
#include <petscksp.h>

#include "core/error.h"

namespace wingbeat::ns {

// Throws wingbeat::Error naming the PETSc call that failed.
void ThrowOnPetscError(PetscErrorCode code, const char* what);
#define NS_CHECK(call) ::wingbeat::ns::ThrowOnPetscError((call), #call)

// One axis: face coordinates, with two ghost cells each side (mirrored widths on a
// non-periodic axis, wrapped on a periodic one).
// Cell-count multiple the case builders ask Axis::Stretched for: (n - 1) % 8 == 0 gives the
// geometric multigrid >= 4 levels (the fastest on the aero and plate grids).
constexpr int kMgCellMultiple = 8;

class Axis {
 public:
  Axis() = default;
  Axis(std::vector<double> faces, bool periodic);
  static Axis Uniform(double lo, double hi, int n, bool periodic);
  // Uniform spacing ~h on [ulo, uhi], geometric growth (ratio <= max_ratio) out to [lo, hi].
  // multiple > 1: the uniform part grows (by whole cells, at most 4 multiple) until
  // (n - 1) % multiple == 0, so that the pressure grid coarsens for geometric multigrid.
  static Axis Stretched(double lo, double hi, double ulo, double uhi, double h, double max_ratio,
                        int multiple = 1);
  // Smooth periodic non-uniform grid: x = s + a L/(2 pi) sin(2 pi s / L), |a| < 1.
  static Axis SmoothPeriodic(double lo, double hi, int n, double a);

  int n() const { return n_; }
  bool periodic() const { return periodic_; }
  double lo() const { return xf(0); }
  double hi() const { return xf(n_); }
  double xf(int i) const { return xf_[i + kG]; }   // face i, i in [-kG, n + kG]
  double xc(int i) const { return xc_[i + kG]; }   // centre i, i in [-kG, n + kG - 1]
  double dx(int i) const { return dx_[i + kG]; }   // cell width i
  double dxc(int i) const { return dxc_[i + kG]; } // xc(i+1) - xc(i), i in [-kG, n + kG - 2]
  double MinWidth() const;
  double MaxWidth() const;
  const std::vector<double>& faces() const { return faces_; }
  // Index of the cell containing x (clamped to [0, n-1]).
  int CellOf(double x) const;

 private:
  static constexpr int kG = 2;
  int n_ = 0;
  bool periodic_ = false;
  std::vector<double> faces_;
  std::vector<double> xf_, xc_, dx_, dxc_;
};

enum class BcType { kPeriodic, kDirichlet, kOutflow };

struct BoundaryCondition {
  BcType type = BcType::kDirichlet;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // for kDirichlet
};

// Flat view of a DMDA array (ghosted local or owned global), indexed by global (i,j,k).
struct View {
  PetscScalar* a = nullptr;
  PetscInt xs = 0, ys = 0, zs = 0, xm = 0, ym = 0, zm = 0;
  PetscInt Index(PetscInt i, PetscInt j, PetscInt k) const {
    return ((k - zs) * ym + (j - ys)) * xm + (i - xs);
  }
  PetscScalar& operator()(PetscInt i, PetscInt j, PetscInt k) const { return a[Index(i, j, k)]; }
};

class Grid {
 public:
  // bc[axis][side], side 0 = low, 1 = high. Periodic must be set on both sides of an axis.
  Grid(MPI_Comm comm, std::array<Axis, 3> axes, std::array<std::array<BoundaryCondition, 2>, 3> bc);
  ~Grid();
  Grid(const Grid&) = delete;
  Grid& operator=(const Grid&) = delete;

  MPI_Comm comm() const { return comm_; }
  const Axis& axis(int d) const { return axes_[d]; }
  const BoundaryCondition& bc(int d, int side) const { return bc_[d][side]; }
  int n(int d) const { return axes_[d].n(); }
  long CellCount() const { return long(n(0)) * n(1) * n(2); }
  DM da() const { return da_; }            // box stencil, width 1: field vectors
  DM da_star() const { return da_star_; }  // star stencil, width 1: matrices, multigrid
  // Owned range [lo, lo+m) per axis.
  std::array<PetscInt, 3> lo() const { return {xs_, ys_, zs_}; }
  std::array<PetscInt, 3> m() const { return {xm_, ym_, zm_}; }

  View OwnedView(PetscScalar* a) const;  // array of a global vector
  View GhostView(PetscScalar* a) const;  // array of a local (ghosted) vector
  std::array<PetscInt, 3> ghost_lo() const { return {gxs_, gys_, gzs_}; }
  std::array<PetscInt, 3> ghost_m() const { return {gxm_, gym_, gzm_}; }

  // Position of component c (0..2 velocity, 3 pressure) at index (i,j,k).
  Eigen::Vector3d Position(int c, int i, int j, int k) const;
  // True if face index idx of component c on axis c is a domain boundary face (not an unknown).
  bool IsBoundaryFace(int c, int idx) const {
    return !axes_[c].periodic() && idx == axes_[c].n() - 1;
  }
  double CellVolume(int i, int j, int k) const {
    return axes_[0].dx(i) * axes_[1].dx(j) * axes_[2].dx(k);
  }
  // Control-volume widths of component c at index idx along axis d.
  double CvWidth(int c, int d, int idx) const {
    return c == d ? axes_[d].dxc(idx) : axes_[d].dx(idx);
  }
  std::string Describe() const;

 private:
  MPI_Comm comm_;
  std::array<Axis, 3> axes_;
  std::array<std::array<BoundaryCondition, 2>, 3> bc_;
  DM da_ = nullptr, da_star_ = nullptr;
  PetscInt xs_ = 0, ys_ = 0, zs_ = 0, xm_ = 0, ym_ = 0, zm_ = 0;
  PetscInt gxs_ = 0, gys_ = 0, gzs_ = 0, gxm_ = 0, gym_ = 0, gzm_ = 0;
};

// RAII read/write access to a Vec's array (a null Vec gives a null array).
class VecArray {
 public:
  VecArray(Vec v, bool read_only = false);
  ~VecArray();
  VecArray(const VecArray&) = delete;
  VecArray& operator=(const VecArray&) = delete;
  PetscScalar* data() const { return a_; }

 private:
  Vec v_;
  bool ro_;
  PetscScalar* a_ = nullptr;
};

}  // namespace wingbeat::ns
