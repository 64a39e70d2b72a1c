// Aerodynamic figures (aero_plots.h), drawn with the helpers shared with the analysis plots
// (plot_support.h).

#include "app/plots/aero_plots.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <QColor>
#include <QPainter>
#include <QPen>
#include <QPolygonF>
#include <QString>

#include "app/plots/plot_support.h"

namespace wingbeat::plots {
namespace {

// The shared helpers (plot_support.h).
using namespace detail;

// The aerodynamic figures' axes: fewer, %.4g tick labels, smaller type, title flush left and a
// dashed zero line.
constexpr AxesStyle kAxes{.x_intervals = 5,
                          .y_intervals = 5,
                          .tick_font_px = 12,
                          .label_font_px = 13,
                          .title_font_px = 14,
                          .tick_marks = false,
                          .general_format = true,
                          .x_tick_gap = 4,
                          .y_tick_gap = 5,
                          .x_label_gap = 4,
                          .y_label_offset = 52,
                          .centre_title = false,
                          .title_gap = 8,
                          .zero_line = true};

void ShadePhases(QPainter& p, const Frame& b, const std::vector<aero::Phase>& phases) {
  const QColor colors[] = {QColor(255, 225, 200, 120), QColor(235, 235, 235, 120),
                           QColor(200, 225, 255, 120), QColor(245, 245, 245, 60)};
  p.save();
  p.setFont(Font(11));
  for (size_t k = 0; k < phases.size(); ++k) {
    const QPointF a = b.Map(phases[k].t0_over_T, b.y1), c = b.Map(phases[k].t1_over_T, b.y0);
    p.fillRect(QRectF(a, c), colors[k % 4]);
    p.setPen(QColor(90, 90, 90));
    p.drawText(QPointF(a.x() + 3, a.y() + 13), QString::fromStdString(phases[k].name));
  }
  p.restore();
}

std::vector<double> Column(const std::vector<aero::ForceSample>& s,
                           const std::function<double(const aero::ForceSample&)>& f) {
  std::vector<double> out;
  for (const auto& x : s) out.push_back(f(x));
  return out;
}

}  // namespace

std::vector<std::filesystem::path> PlotAeroForces(const aero::AeroResult& r,
                                                  const std::filesystem::path& stem,
                                                  const aero::AeroResult* cmp,
                                                  const AeroPlotOptions& o) {
  using F = std::function<double(const aero::ForceSample&)>;
  const F fns[4] = {[](const aero::ForceSample& s) { return s.Vertical(); },
                    [](const aero::ForceSample& s) { return s.Horizontal(); },
                    [](const aero::ForceSample& s) { return s.lift_uN; },
                    [](const aero::ForceSample& s) { return s.drag_uN; }};
  const char* names[4] = {"(a) vertical force", "(b) horizontal force (forward +)",
                          "(c) lift (to v at r2)", "(d) drag (against v at r2)"};
  return RenderPngAndSvg(stem, o.width, o.height, [&](QPainter& p) {
    const double pw = (o.width - 190) / 2.0, ph = (o.height - 170) / 2.0;
    for (int k = 0; k < 4; ++k) {
      Frame b;
      b.area = QRectF(85 + (k % 2) * (pw + 70), 45 + (k / 2) * (ph + 80), pw, ph);
      const std::vector<double> y = Column(r.history.wings[0], fns[k]);
      double lo = 0, hi = 0;
      ExtendRange(y, &lo, &hi);
      std::vector<double> yc, xc;
      if (cmp) {
        yc = Column(cmp->history.wings[0], fns[k]);
        xc = cmp->history.t_over_T;
        ExtendRange(yc, &lo, &hi);
      }
      const double pad = 0.08 * std::max(1e-9, hi - lo);
      b.y0 = lo - pad;
      b.y1 = hi + pad;
      ShadePhases(p, b, r.phases);
      DrawAxes(p, b, "t/T", QString::fromUtf8("µN (right wing)"), names[k], kAxes);
      DrawCurve(p, b, r.history.t_over_T, y, QPen(QColor(200, 30, 30), 2));
      if (cmp) DrawCurve(p, b, xc, yc, QPen(QColor(30, 60, 200), 1.6, Qt::DashLine));
    }
    p.setFont(Font(12));
    p.setPen(Qt::black);
    QString legend = QString::fromStdString("solid: " + r.case_name + " (" + r.backend + ")");
    if (cmp) legend += QString::fromStdString("   dashed: " + cmp->case_name + " (" + cmp->backend + ")");
    p.drawText(QPointF(85, o.height - 12), legend);
  });
}

std::vector<std::filesystem::path> PlotAeroPower(const aero::AeroResult& r,
                                                 const std::filesystem::path& stem,
                                                 const AeroPlotOptions& o) {
  return RenderPngAndSvg(stem, o.width, o.height * 2 / 3, [&](QPainter& p) {
    Frame b;
    b.area = QRectF(90, 45, o.width - 130, o.height * 2 / 3 - 110);
    const std::vector<double> y =
        Column(r.history.wings[0], [](const aero::ForceSample& s) { return s.power_uW; });
    double lo = 0, hi = 0;
    ExtendRange(y, &lo, &hi);
    const double pad = 0.08 * std::max(1e-9, hi - lo);
    b.y0 = lo - pad;
    b.y1 = hi + pad;
    ShadePhases(p, b, r.phases);
    DrawAxes(p, b, "t/T", QString::fromUtf8("power, µW (right wing)"),
             QString::fromStdString("aerodynamic power (" + r.backend + "), mean of both wings " +
                                    std::to_string(r.table.P_m_uW).substr(0, 6) + " uW"),
             kAxes);
    DrawCurve(p, b, r.history.t_over_T, y, QPen(QColor(200, 30, 30), 2));
  });
}

std::vector<std::filesystem::path> PlotForceVectors(const aero::AeroCase& c,
                                                    const aero::AeroResult& r,
                                                    const std::filesystem::path& stem,
                                                    const AeroPlotOptions& o) {
  // Side view on L's X–Z plane (X backward, to the right; anterior to the left as in the seed),
  // wing section at r₂ (leading edge dotted), force vector of the right wing at each instant.
  const int n = std::max(4, o.vector_instants);
  const double T = c.Period();
  struct Item {
    Eigen::Vector3d le, te, f;
  };
  std::vector<Item> items;
  double fmax = 1e-12;
  double lo_x = 1e9, hi_x = -1e9, lo_z = 1e9, hi_z = -1e9;
  for (int k = 0; k < n; ++k) {
    const double u = double(k) / n;
    const aero::KinematicState s = c.At(u * T);
    double e0 = 0, e1 = 0;
    c.morphology.wing.ChordAt(c.r2_mm, &e0, &e1);
    Item it;
    it.le = c.WingPoint(Side::kRight, u * T, c.r2_mm, e0) - c.WingBaseAt(Side::kRight, s);
    it.te = c.WingPoint(Side::kRight, u * T, c.r2_mm, e1) - c.WingBaseAt(Side::kRight, s);
    const size_t idx = std::min(r.history.t_over_T.size() - 1,
                                size_t(std::lround(u * r.history.t_over_T.size())));
    it.f = r.history.wings[0].empty() ? Eigen::Vector3d::Zero() : r.history.wings[0][idx].force_uN;
    fmax = std::max(fmax, std::hypot(it.f.x(), it.f.z()));
    for (const auto& q : {it.le, it.te}) {
      lo_x = std::min(lo_x, q.x());
      hi_x = std::max(hi_x, q.x());
      lo_z = std::min(lo_z, q.z());
      hi_z = std::max(hi_z, q.z());
    }
    items.push_back(it);
  }
  const double R = c.wing_length_mm;
  return RenderPngAndSvg(stem, o.width, o.height, [&](QPainter& p) {
    Frame b;
    b.area = QRectF(80, 45, o.width - 120, o.height - 110);
    const double cx = 0.5 * (lo_x + hi_x), cz = 0.5 * (lo_z + hi_z);
    const double half = 0.6 * std::max(hi_x - lo_x, hi_z - lo_z) + 0.3 * R;
    const double aspect = b.area.width() / b.area.height();
    b.x0 = cx - half * aspect;
    b.x1 = cx + half * aspect;
    b.y0 = cz - half;
    b.y1 = cz + half;
    DrawAxes(p, b, "X (mm, backward)", "Z (mm, up)",
             QString::fromStdString("right wing at r2 and its force vector (" + r.backend +
                                    "), " + std::to_string(n) + " instants"),
             kAxes);
    p.setClipRect(b.area);
    const double scale = 0.35 * R / fmax;  // mm per µN
    for (const Item& it : items) {
      p.setPen(QPen(Qt::black, 2));
      p.drawLine(b.Map(it.le.x(), it.le.z()), b.Map(it.te.x(), it.te.z()));
      p.setBrush(Qt::black);
      p.drawEllipse(b.Map(it.le.x(), it.le.z()), 3, 3);
      const Eigen::Vector3d m = 0.5 * (it.le + it.te);
      const QPointF a = b.Map(m.x(), m.z());
      const QPointF e = b.Map(m.x() + scale * it.f.x(), m.z() + scale * it.f.z());
      p.setPen(QPen(QColor(210, 30, 30), 1.6));
      p.drawLine(a, e);
      const QPointF d = e - a;
      const double len = std::hypot(d.x(), d.y());
      if (len > 4) {
        const QPointF u(d.x() / len, d.y() / len), nrm(-u.y(), u.x());
        p.setBrush(QColor(210, 30, 30));
        p.drawPolygon(QPolygonF({e, e - 7 * u + 3.5 * nrm, e - 7 * u - 3.5 * nrm}));
      }
    }
    p.setPen(Qt::NoPen);
    p.setBrush(Qt::black);
    p.drawEllipse(b.Map(0, 0), 5, 5);  // wing root
  });
}

}  // namespace wingbeat::plots
