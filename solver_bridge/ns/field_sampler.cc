// Gathered MAC fields sampled by trilinear interpolation: see field_sampler.h.
#include "solver_bridge/ns/field_sampler.h"

#include <algorithm>

namespace wingbeat::ns {
namespace {

// Whole global vector v in natural order on every rank.
std::vector<double> GatherNatural(DM da, Vec v) {
  Vec nat, all;
  VecScatter sc;
  NS_CHECK(DMDACreateNaturalVector(da, &nat));
  NS_CHECK(DMDAGlobalToNaturalBegin(da, v, INSERT_VALUES, nat));
  NS_CHECK(DMDAGlobalToNaturalEnd(da, v, INSERT_VALUES, nat));
  NS_CHECK(VecScatterCreateToAll(nat, &sc, &all));
  NS_CHECK(VecScatterBegin(sc, nat, all, INSERT_VALUES, SCATTER_FORWARD));
  NS_CHECK(VecScatterEnd(sc, nat, all, INSERT_VALUES, SCATTER_FORWARD));
  PetscInt n = 0;
  NS_CHECK(VecGetLocalSize(all, &n));
  std::vector<double> out(static_cast<size_t>(n));
  {
    VecArray a(all, true);
    std::copy(a.data(), a.data() + n, out.begin());
  }
  NS_CHECK(VecScatterDestroy(&sc));
  NS_CHECK(VecDestroy(&all));
  NS_CHECK(VecDestroy(&nat));
  return out;
}

// Lower index i and weight w of x between samples xs[i] and xs[i+1] (clamped at the ends).
void Bracket(const std::vector<double>& xs, double x, int* i, double* w) {
  const int n = int(xs.size());
  if (n < 2 || x <= xs.front()) {
    *i = 0, *w = 0;
    return;
  }
  if (x >= xs.back()) {
    *i = n - 2, *w = 1;
    return;
  }
  const int k = int(std::upper_bound(xs.begin(), xs.end(), x) - xs.begin()) - 1;
  *i = k;
  *w = (x - xs[size_t(k)]) / (xs[size_t(k) + 1] - xs[size_t(k)]);
}

}  // namespace

FieldSampler::FieldSampler(const Solver& solver) : time_(solver.time()) {
  const Grid& g = solver.grid();
  for (int d = 0; d < 3; ++d) n_[d] = g.n(d);
  for (int f = 0; f < 4; ++f)
    for (int d = 0; d < 3; ++d) {
      const Axis& ax = g.axis(d);
      std::vector<double>& xs = coord_[size_t(f)][size_t(d)];
      xs.resize(size_t(ax.n()));
      for (int i = 0; i < ax.n(); ++i) xs[size_t(i)] = f == d ? ax.xf(i + 1) : ax.xc(i);
    }
  for (int c = 0; c < 3; ++c) values_[size_t(c)] = GatherNatural(g.da(), solver.velocity(c));
  values_[3] = GatherNatural(g.da(), solver.pressure());
}

double FieldSampler::Sample(int f, const Eigen::Vector3d& x) const {
  int i[3];
  double w[3];
  for (int d = 0; d < 3; ++d) Bracket(coord_[size_t(f)][size_t(d)], x[d], &i[d], &w[d]);
  const std::vector<double>& v = values_[size_t(f)];
  double s = 0;
  for (int c = 0; c < 8; ++c) {
    const int a = c & 1, b = (c >> 1) & 1, e = (c >> 2) & 1;
    const double wt = (a ? w[0] : 1 - w[0]) * (b ? w[1] : 1 - w[1]) * (e ? w[2] : 1 - w[2]);
    if (wt == 0) continue;
    const size_t idx = size_t(i[0] + a) + size_t(n_[0]) * (size_t(i[1] + b) + size_t(n_[1]) * size_t(i[2] + e));
    s += wt * v[idx];
  }
  return s;
}

Eigen::Vector3d FieldSampler::Velocity(const Eigen::Vector3d& x) const {
  return {Sample(0, x), Sample(1, x), Sample(2, x)};
}

double FieldSampler::Pressure(const Eigen::Vector3d& x) const { return Sample(3, x); }

}  // namespace wingbeat::ns
