// Aerodynamic figures (aero_plots.h). Small self-contained drawing helpers: the analysis plots'
// helpers are private to plots.cc.

#include "app/plots/aero_plots.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <QCoreApplication>
#include <QFont>
#include <QFontMetricsF>
#include <QGuiApplication>
#include <QImage>
#include <QPainter>
#include <QPainterPath>
#include <QSvgGenerator>

#include "core/error.h"

namespace wingbeat::plots {
namespace {

void EnsureApp() {
  if (QCoreApplication::instance()) return;
  qputenv("QT_QPA_PLATFORM", "offscreen");
  static int argc = 1;
  static char name[] = "wingbeat";
  static char* argv[] = {name, nullptr};
  static QGuiApplication* app = new QGuiApplication(argc, argv);
  (void)app;
}

QFont Font(int px, bool bold = false) {
  QFont f("DejaVu Sans");
  f.setPixelSize(px);
  f.setBold(bold);
  return f;
}

struct Box {
  QRectF area;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  QPointF Map(double x, double y) const {
    return {area.left() + (x - x0) / (x1 - x0) * area.width(),
            area.bottom() - (y - y0) / (y1 - y0) * area.height()};
  }
};

double NiceStep(double span, int target) {
  const double raw = span / target, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

void Axes(QPainter& p, const Box& b, const QString& xl, const QString& yl, const QString& title) {
  p.save();
  const double xs = NiceStep(b.x1 - b.x0, 5), ys = NiceStep(b.y1 - b.y0, 5);
  p.setFont(Font(12));
  const QFontMetricsF fm(p.font());
  for (double x = std::ceil(b.x0 / xs) * xs; x <= b.x1 + 1e-9 * xs; x += xs) {
    p.setPen(QPen(QColor(225, 225, 225), 1));
    p.drawLine(b.Map(x, b.y0), b.Map(x, b.y1));
    p.setPen(Qt::black);
    const QString s = QString::number(x, 'g', 4);
    const QPointF a = b.Map(x, b.y0);
    p.drawText(QPointF(a.x() - fm.horizontalAdvance(s) / 2, a.y() + fm.ascent() + 4), s);
  }
  for (double y = std::ceil(b.y0 / ys) * ys; y <= b.y1 + 1e-9 * ys; y += ys) {
    p.setPen(QPen(QColor(225, 225, 225), 1));
    p.drawLine(b.Map(b.x0, y), b.Map(b.x1, y));
    p.setPen(Qt::black);
    const QString s = QString::number(std::abs(y) < 1e-9 * ys ? 0.0 : y, 'g', 4);
    const QPointF a = b.Map(b.x0, y);
    p.drawText(QPointF(a.x() - fm.horizontalAdvance(s) - 5, a.y() + fm.ascent() / 2 - 1), s);
  }
  p.setPen(QPen(Qt::black, 1.2));
  p.setBrush(Qt::NoBrush);
  p.drawRect(b.area);
  if (b.y0 < 0 && b.y1 > 0) {
    p.setPen(QPen(QColor(120, 120, 120), 1, Qt::DashLine));
    p.drawLine(b.Map(b.x0, 0), b.Map(b.x1, 0));
  }
  p.setPen(Qt::black);
  p.setFont(Font(13));
  const QFontMetricsF lm(p.font());
  p.drawText(QPointF(b.area.center().x() - lm.horizontalAdvance(xl) / 2,
                     b.area.bottom() + fm.height() + lm.ascent() + 4),
             xl);
  p.save();
  p.translate(b.area.left() - 52, b.area.center().y());
  p.rotate(-90);
  p.drawText(QPointF(-lm.horizontalAdvance(yl) / 2, 0), yl);
  p.restore();
  p.setFont(Font(14, true));
  p.drawText(QPointF(b.area.left(), b.area.top() - 8), title);
  p.restore();
}

void Curve(QPainter& p, const Box& b, const std::vector<double>& x, const std::vector<double>& y,
           const QPen& pen) {
  QPainterPath path;
  for (size_t i = 0; i < x.size(); ++i) {
    const QPointF q = b.Map(x[i], y[i]);
    if (i == 0)
      path.moveTo(q);
    else
      path.lineTo(q);
  }
  p.save();
  p.setClipRect(b.area);
  p.setPen(pen);
  p.setBrush(Qt::NoBrush);
  p.drawPath(path);
  p.restore();
}

void ShadePhases(QPainter& p, const Box& b, const std::vector<aero::Phase>& phases) {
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

std::vector<std::filesystem::path> Render(const std::filesystem::path& stem, int w, int h,
                                          const std::function<void(QPainter&)>& draw) {
  EnsureApp();
  if (!stem.parent_path().empty()) std::filesystem::create_directories(stem.parent_path());
  const std::filesystem::path png = stem.string() + ".png", svg = stem.string() + ".svg";
  {
    QImage image(w, h, QImage::Format_ARGB32_Premultiplied);
    image.fill(Qt::white);
    QPainter p(&image);
    p.setRenderHint(QPainter::Antialiasing, true);
    draw(p);
    p.end();
    if (!image.save(QString::fromStdString(png.string()), "PNG"))
      throw MakeError(png.string(), ": could not write the PNG");
  }
  {
    QSvgGenerator gen;
    gen.setFileName(QString::fromStdString(svg.string()));
    gen.setSize(QSize(w, h));
    gen.setViewBox(QRect(0, 0, w, h));
    QPainter p;
    if (!p.begin(&gen)) throw MakeError(svg.string(), ": could not write the SVG");
    p.fillRect(QRectF(0, 0, w, h), Qt::white);
    draw(p);
    p.end();
  }
  return {png, svg};
}

void Range(const std::vector<double>& a, double* lo, double* hi) {
  for (double v : a)
    if (std::isfinite(v)) {
      *lo = std::min(*lo, v);
      *hi = std::max(*hi, v);
    }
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
  return Render(stem, o.width, o.height, [&](QPainter& p) {
    const double pw = (o.width - 190) / 2.0, ph = (o.height - 170) / 2.0;
    for (int k = 0; k < 4; ++k) {
      Box b;
      b.area = QRectF(85 + (k % 2) * (pw + 70), 45 + (k / 2) * (ph + 80), pw, ph);
      const std::vector<double> y = Column(r.history.wings[0], fns[k]);
      double lo = 0, hi = 0;
      Range(y, &lo, &hi);
      std::vector<double> yc, xc;
      if (cmp) {
        yc = Column(cmp->history.wings[0], fns[k]);
        xc = cmp->history.t_over_T;
        Range(yc, &lo, &hi);
      }
      const double pad = 0.08 * std::max(1e-9, hi - lo);
      b.y0 = lo - pad;
      b.y1 = hi + pad;
      ShadePhases(p, b, r.phases);
      Axes(p, b, "t/T", QString::fromUtf8("µN (right wing)"), names[k]);
      Curve(p, b, r.history.t_over_T, y, QPen(QColor(200, 30, 30), 2));
      if (cmp) Curve(p, b, xc, yc, QPen(QColor(30, 60, 200), 1.6, Qt::DashLine));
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
  return Render(stem, o.width, o.height * 2 / 3, [&](QPainter& p) {
    Box b;
    b.area = QRectF(90, 45, o.width - 130, o.height * 2 / 3 - 110);
    const std::vector<double> y =
        Column(r.history.wings[0], [](const aero::ForceSample& s) { return s.power_uW; });
    double lo = 0, hi = 0;
    Range(y, &lo, &hi);
    const double pad = 0.08 * std::max(1e-9, hi - lo);
    b.y0 = lo - pad;
    b.y1 = hi + pad;
    ShadePhases(p, b, r.phases);
    Axes(p, b, "t/T", QString::fromUtf8("power, µW (right wing)"),
         QString::fromStdString("aerodynamic power (" + r.backend + "), mean of both wings " +
                                std::to_string(r.table.P_m_uW).substr(0, 6) + " uW"));
    Curve(p, b, r.history.t_over_T, y, QPen(QColor(200, 30, 30), 2));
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
  return Render(stem, o.width, o.height, [&](QPainter& p) {
    Box b;
    b.area = QRectF(80, 45, o.width - 120, o.height - 110);
    const double cx = 0.5 * (lo_x + hi_x), cz = 0.5 * (lo_z + hi_z);
    const double half = 0.6 * std::max(hi_x - lo_x, hi_z - lo_z) + 0.3 * R;
    const double aspect = b.area.width() / b.area.height();
    b.x0 = cx - half * aspect;
    b.x1 = cx + half * aspect;
    b.y0 = cz - half;
    b.y1 = cz + half;
    Axes(p, b, "X (mm, backward)", "Z (mm, up)",
         QString::fromStdString("right wing at r2 and its force vector (" + r.backend +
                                "), " + std::to_string(n) + " instants"));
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
