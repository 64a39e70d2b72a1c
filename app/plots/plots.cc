#include "app/plots/plots.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include <QColor>
#include <QFontMetricsF>
#include <QPainter>
#include <QPen>
#include <QPolygonF>
#include <QString>

#include "app/plots/plot_support.h"
#include "core/conventions.h"
#include "core/error.h"

namespace wingbeat::plots {
namespace {

// The shared helpers (plot_support.h).
using namespace detail;

// Filled band lo..hi over x (one polygon per run of finite samples).
void DrawBand(QPainter& p, const Frame& f, const std::vector<double>& x,
              const std::vector<double>& lo, const std::vector<double>& hi, const QColor& c) {
  p.save();
  p.setClipRect(f.area);
  p.setPen(Qt::NoPen);
  p.setBrush(c);
  size_t i = 0;
  while (i < x.size()) {
    while (i < x.size() && !(std::isfinite(lo[i]) && std::isfinite(hi[i]))) ++i;
    size_t j = i;
    while (j < x.size() && std::isfinite(lo[j]) && std::isfinite(hi[j])) ++j;
    if (j > i + 1) {
      QPolygonF poly;
      for (size_t k = i; k < j; ++k) poly << f.Map(x[k], hi[k]);
      for (size_t k = j; k-- > i;) poly << f.Map(x[k], lo[k]);
      p.drawPolygon(poly);
    }
    i = j;
  }
  p.restore();
}

// An angle's mean curve over t/T with its ± 1 s.d. band.
void DrawMeanWithBand(QPainter& p, const Frame& f, const std::vector<double>& x,
                      const AngleSeries& a, const QColor& band, const QPen& pen) {
  std::vector<double> lo, hi;
  for (size_t k = 0; k < x.size(); ++k) {
    lo.push_back(a.curve_mean[k] - a.curve_std[k]);
    hi.push_back(a.curve_mean[k] + a.curve_std[k]);
  }
  DrawBand(p, f, x, lo, hi, band);
  DrawCurve(p, f, x, a.curve_mean, pen);
}

// The plot area of a curve over one wingbeat, t/T ∈ [0, 1] against [y0, y1].
Frame WingbeatFrame(const PlotOptions& o, double y0, double y1) {
  Frame f;
  f.area = QRectF(90, 50, o.width - 120, o.height - 120);
  f.x0 = 0;
  f.x1 = 1;
  f.y0 = y0;
  f.y1 = y1;
  return f;
}

struct LegendEntry {
  QString label;
  QPen pen;
  QColor band = Qt::transparent;  // drawn behind the line when not transparent
  bool dot = false;               // a leading-edge-style dot at the right end of the line
  bool marker_only = false;       // just a filled dot (e.g. the wing root)
};

void DrawLegend(QPainter& p, const QPointF& top_right, const std::vector<LegendEntry>& entries) {
  p.save();
  p.setFont(Font(13));
  const QFontMetricsF fm(p.font());
  double w = 0;
  for (const auto& e : entries) w = std::max(w, fm.horizontalAdvance(e.label));
  const double row = fm.height() + 6, sample = 34;
  const QRectF box(top_right.x() - w - sample - 26, top_right.y(), w + sample + 20,
                   row * entries.size() + 8);
  p.setPen(QPen(QColor(150, 150, 150), 1));
  p.setBrush(QColor(255, 255, 255, 235));
  p.drawRect(box);
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const double y = box.top() + 4 + row * (i + 0.5);
    const QPointF a(box.left() + 8, y), b(box.left() + 8 + sample, y);
    if (e.band.alpha() > 0) {
      p.setPen(Qt::NoPen);
      p.setBrush(e.band);
      p.drawRect(QRectF(a.x(), y - 6, sample, 12));
    }
    if (e.marker_only) {
      p.setPen(Qt::NoPen);
      p.setBrush(e.pen.color());
      p.drawEllipse(QPointF((a.x() + b.x()) / 2, y), 4.5, 4.5);
    } else {
      p.setPen(e.pen);
      p.drawLine(a, b);
      if (e.dot) {
        p.setPen(Qt::NoPen);
        p.setBrush(e.pen.color());
        p.drawEllipse(a, 3.2, 3.2);
      }
    }
    p.setPen(Qt::black);
    p.drawText(QPointF(b.x() + 8, y + fm.ascent() / 2 - 2), e.label);
  }
  p.restore();
}

// Both files of an analysis figure (the title also names the SVG).
std::vector<std::filesystem::path> Render(const std::filesystem::path& stem,
                                          const PlotOptions& o, const QString& title,
                                          const std::function<void(QPainter&)>& draw) {
  return RenderPngAndSvg(stem, o.width, o.height, draw, title, "wingbeat analysis plot");
}

std::vector<double> CurveX(int n) {
  std::vector<double> x;
  for (int k = 0; k < n; ++k) x.push_back(static_cast<double>(k) / (n - 1));
  return x;
}

// Linear interpolation of a mean curve at t/T = frac.
double CurveAt(const std::vector<double>& c, double frac) {
  const double u = std::clamp(frac, 0.0, 1.0) * (c.size() - 1);
  const size_t i = std::min(static_cast<size_t>(u), c.size() - 2);
  const double w = u - i;
  return (1 - w) * c[i] + w * c[i + 1];
}

// Mean start of the forth sweep (the rearmost position) in t/T.
double MeanRearmostFraction(const WingAnalysis& w) {
  double s = 0;
  for (const auto& b : w.wingbeats) s += (b.t_phi_min - b.t_start) / b.Period();
  return w.wingbeats.empty() ? 0.5 : s / w.wingbeats.size();
}

void ShadeSweeps(QPainter& p, const Frame& f, double rear) {
  p.save();
  p.setPen(Qt::NoPen);
  p.setBrush(QColor(240, 240, 240));
  p.drawRect(QRectF(f.Map(0, f.y1), f.Map(rear, f.y0)));
  p.setPen(QColor(110, 110, 110));
  p.setFont(Font(12, false, true));
  const QFontMetricsF fm(p.font());
  const QString back = "back sweep (rowing)", forth = "forth sweep";
  p.drawText(QPointF((f.Map(0, 0).x() + f.Map(rear, 0).x() - fm.horizontalAdvance(back)) / 2,
                     f.area.top() + fm.ascent() + 4),
             back);
  p.drawText(QPointF((f.Map(rear, 0).x() + f.Map(1, 0).x() - fm.horizontalAdvance(forth)) / 2,
                     f.area.top() + fm.ascent() + 4),
             forth);
  p.restore();
}

void RangeOf(const AngleSeries& a, double* lo, double* hi) {
  for (size_t k = 0; k < a.curve_mean.size(); ++k) {
    const double m = a.curve_mean[k], s = std::isfinite(a.curve_std[k]) ? a.curve_std[k] : 0;
    if (!std::isfinite(m)) continue;
    ExtendRange(m - s, lo, hi);
    ExtendRange(m + s, lo, hi);
  }
}

QString SideTitle(Side side) { return side == Side::kRight ? "right wing" : "left wing"; }

}  // namespace

void PlotOptions::Check() const {
  if (width < 200 || height < 150 || width > 10000 || height > 10000)
    throw MakeError("plots: image size ", width, "×", height, " must be within 200×150 … 10000²");
  if (stroke_diagram_instants < 2 || stroke_diagram_instants > 200)
    throw MakeError("plots: stroke-diagram instants must be within 2 … 200");
}

std::vector<std::filesystem::path> PlotAngles(const AnalysisResult& r, Side side,
                                              const std::filesystem::path& stem,
                                              const PlotOptions& o) {
  o.Check();
  const WingAnalysis& w = r.Wing(side);
  double lo = 1e300, hi = -1e300;
  for (const AngleSeries* a : {&w.phi, &w.psi, &w.theta}) RangeOf(*a, &lo, &hi);
  if (!(hi > lo)) throw MakeError("plots: the ", SideName(side), " wing's curves are empty");
  const double step = NiceStep(hi - lo, 7);
  lo = std::floor(lo / step) * step - 0.5 * step;
  hi = std::ceil(hi / step) * step + 1.2 * step;  // room for the sweep labels
  const QString title = QString("Euler angles, %1 (mean ± s.d., n = %2 wingbeats, β = %3°)")
                            .arg(SideTitle(side))
                            .arg(w.wingbeats.size())
                            .arg(RadToDeg(r.beta), 0, 'f', 1);
  return Render(stem, o, title, [&](QPainter& p) {
    const Frame f = WingbeatFrame(o, lo, hi);
    ShadeSweeps(p, f, MeanRearmostFraction(w));
    DrawAxes(p, f, "t / T", "angle (deg)", title);
    const std::vector<double> x = CurveX(r.options.curve_points);
    struct Spec {
      const AngleSeries* a;
      QColor color;
      Qt::PenStyle style;
      QString label;
    };
    const Spec specs[3] = {{&w.phi, QColor(0, 0, 0), Qt::SolidLine, "φ  positional angle"},
                           {&w.psi, QColor(200, 30, 30), Qt::SolidLine, "ψ  pitch angle"},
                           {&w.theta, QColor(30, 70, 200), Qt::SolidLine, "θ  deviation angle"}};
    std::vector<LegendEntry> legend;
    for (const auto& s : specs) {
      QColor band = s.color;
      band.setAlpha(55);
      DrawMeanWithBand(p, f, x, *s.a, band, QPen(s.color, 2.2, s.style));
      legend.push_back({s.label, QPen(s.color, 2.2, s.style), band});
    }
    // Zero line for orientation.
    if (lo < 0 && hi > 0) {
      p.save();
      p.setPen(QPen(QColor(120, 120, 120), 1, Qt::DashLine));
      p.drawLine(f.Map(0, 0), f.Map(1, 0));
      p.restore();
    }
    legend.push_back({"± 1 s.d. (shaded)", QPen(Qt::transparent), QColor(0, 0, 0, 40)});
    DrawLegend(p, QPointF(f.area.right() - 8, f.area.top() + 30), legend);
  });
}

namespace {

// One series of one wing vs t/T, mean ± s.d. over the wingbeats, with a zero line: the bending
// d_m/R and the hindwing fold γ. `min_span` keeps a flat curve's axis readable.
struct CurvePlot {
  const AngleSeries* series;
  QString what;       // the title's quantity
  QString y_label;
  QString legend;
  double min_span;
};

std::vector<std::filesystem::path> PlotOneCurve(const AnalysisResult& r, Side side,
                                                const CurvePlot& c,
                                                const std::filesystem::path& stem,
                                                const PlotOptions& o) {
  o.Check();
  const WingAnalysis& w = r.Wing(side);
  double lo = 1e300, hi = -1e300;
  RangeOf(*c.series, &lo, &hi);
  if (!(hi >= lo))
    throw MakeError("plots: the ", SideName(side), " wing's ", c.series->name, " curve is empty");
  lo = std::min(lo, 0.0);
  hi = std::max(hi, 0.0);
  if (hi - lo < c.min_span) hi = lo + c.min_span;
  const double step = NiceStep(hi - lo, 6);
  lo = std::floor(lo / step) * step - 0.25 * step;
  hi = std::ceil(hi / step) * step + 1.0 * step;
  const QString title = QString("%1, %2 (mean ± s.d., n = %3 wingbeats)")
                            .arg(c.what)
                            .arg(SideTitle(side))
                            .arg(w.wingbeats.size());
  return Render(stem, o, title, [&](QPainter& p) {
    const Frame f = WingbeatFrame(o, lo, hi);
    ShadeSweeps(p, f, MeanRearmostFraction(w));
    DrawAxes(p, f, "t / T", c.y_label, title);
    const std::vector<double> x = CurveX(r.options.curve_points);
    const QColor band(0, 0, 0, 45);
    p.save();
    p.setPen(QPen(QColor(120, 120, 120), 1, Qt::DashLine));
    p.drawLine(f.Map(0, 0), f.Map(1, 0));
    p.restore();
    DrawMeanWithBand(p, f, x, *c.series, band, QPen(Qt::black, 2.2));
    DrawLegend(p, QPointF(f.area.right() - 8, f.area.top() + 30),
               {{c.legend, QPen(Qt::black, 2.2), band},
                {"± 1 s.d. (shaded)", QPen(Qt::transparent), band}});
  });
}

}  // namespace

std::vector<std::filesystem::path> PlotBending(const AnalysisResult& r, Side side,
                                               const std::filesystem::path& stem,
                                               const PlotOptions& o) {
  return PlotOneCurve(r, side,
                      {&r.Wing(side).dm_over_r, "Spanwise bending",
                       "d_m / R   (+: toward the dorsal side)",
                       "d_m / R  (maximum bending at 0.3 R)", 1e-3},
                      stem, o);
}

std::vector<std::filesystem::path> PlotFold(const AnalysisResult& r, Side side,
                                            const std::filesystem::path& stem,
                                            const PlotOptions& o) {
  return PlotOneCurve(r, side,
                      {&r.Wing(side).gamma, "Hindwing fold",
                       "γ (deg)   (+: hindwing toward the dorsal side)",
                       "γ  fold of the hindwing about its leading edge", 1.0},
                      stem, o);
}

namespace {

struct ChordLine {
  QPointF le, te;  // in X/R, Z/R
  double frac;
};

// What the stroke diagram draws, relative to the wing base in R: the tip path, the chords at
// equidistant instants, the body's outline.
struct StrokeDiagram {
  std::vector<double> path_x, path_z;
  std::vector<ChordLine> chords;
  std::vector<QPolygonF> body_outlines;
};

// Wing axes (insect frame, relative to the wing base) from the mean curves at t/T = frac.
WingAxes<double> MeanAxesAt(const AnalysisResult& r, const WingAnalysis& w, Side side, double frac,
                            bool* ok) {
  const double phi = CurveAt(w.phi.curve_mean, frac), theta = CurveAt(w.theta.curve_mean, frac),
               psi = CurveAt(w.psi.curve_mean, frac);
  *ok = std::isfinite(phi) && std::isfinite(theta) && std::isfinite(psi);
  return WingAxesInInsect<double>(DegToRad(phi), DegToRad(theta), DegToRad(psi), r.beta, side);
}

void TipPathAndChords(const AnalysisResult& r, Side side, int instants, StrokeDiagram* d) {
  const WingAnalysis& w = r.Wing(side);
  const double chord = r.numbers.mean_chord_mm / r.numbers.wing_length_mm;  // drawn, in R
  const int dense = 4 * (r.options.curve_points - 1) + 1;
  for (int k = 0; k < dense; ++k) {
    bool ok = false;
    const WingAxes<double> a = MeanAxesAt(r, w, side, static_cast<double>(k) / (dense - 1), &ok);
    d->path_x.push_back(ok ? a.e_r.x() : NAN);
    d->path_z.push_back(ok ? a.e_r.z() : NAN);
  }
  for (int k = 0; k < instants; ++k) {
    const double frac = static_cast<double>(k) / instants;
    bool ok = false;
    const WingAxes<double> a = MeanAxesAt(r, w, side, frac, &ok);
    if (!ok) continue;
    const Eigen::Vector3d c = a.e_r, le = c - 0.5 * chord * a.e_c, te = c + 0.5 * chord * a.e_c;
    d->chords.push_back({QPointF(le.x(), le.z()), QPointF(te.x(), te.z()), frac});
  }
  if (d->chords.empty()) throw MakeError("plots: the ", SideName(side), " wing's curves are empty");
}

// Convex hull of points (monotone chain).
QPolygonF ConvexHull(std::vector<QPointF> pts) {
  std::sort(pts.begin(), pts.end(), [](const QPointF& a, const QPointF& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const QPointF& o2, const QPointF& a, const QPointF& b) {
    return (a.x() - o2.x()) * (b.y() - o2.y()) - (a.y() - o2.y()) * (b.x() - o2.x());
  };
  std::vector<QPointF> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k > 0 ? k - 1 : 0);
  return QPolygonF(QList<QPointF>(hull.begin(), hull.end()));
}

// The body at its mean body angle (roll 0): each ellipsoid's outline on the X–Z plane (convex
// hull of its projected surface), relative to this wing's base, in R.
void BodyOutlines(const AnalysisResult& r, Side side, StrokeDiagram* d) {
  const double R = r.numbers.wing_length_mm;
  const double chi = DegToRad(std::isfinite(r.body.body_angle.mean) ? r.body.body_angle.mean : 0);
  const Eigen::Vector3d xb(std::cos(chi), 0, -std::sin(chi)), zb(std::sin(chi), 0, std::cos(chi));
  const BodyMorphology& body = r.morphology.body;
  const Eigen::Vector3d base_b = side == Side::kRight ? body.right_hinge_b : body.left_hinge_b;
  auto to_xz = [&](const Eigen::Vector3d& p_b) {
    const Eigen::Vector3d dd = p_b - base_b;
    const Eigen::Vector3d q = dd.x() * xb + dd.z() * zb;
    return QPointF(q.x() / R, q.z() / R);
  };
  for (const Ellipsoid& e : body.ellipsoids) {
    std::vector<QPointF> pts;
    for (int i = 0; i <= 24; ++i)
      for (int j = 0; j < 48; ++j) {
        const double th = kPi * i / 24, ph = 2 * kPi * j / 48;
        const Eigen::Vector3d u(e.semi_axes.x() * std::sin(th) * std::cos(ph),
                                e.semi_axes.y() * std::sin(th) * std::sin(ph),
                                e.semi_axes.z() * std::cos(th));
        pts.push_back(to_xz(e.center_b + e.body_from_ellipsoid * u));
      }
    d->body_outlines.push_back(ConvexHull(std::move(pts)));
  }
}

// Data bounds of everything drawn, padded (room for the legend above), with equal scales on
// both axes of `area`.
Frame EqualScaleFrame(const StrokeDiagram& d, const QRectF& area) {
  double x0 = 0, x1 = 0, z0 = 0, z1 = 0;
  auto grow = [&](const QPointF& q) {
    x0 = std::min(x0, q.x());
    x1 = std::max(x1, q.x());
    z0 = std::min(z0, q.y());
    z1 = std::max(z1, q.y());
  };
  for (size_t k = 0; k < d.path_x.size(); ++k)
    if (std::isfinite(d.path_x[k])) grow(QPointF(d.path_x[k], d.path_z[k]));
  for (const auto& c : d.chords) {
    grow(c.le);
    grow(c.te);
  }
  for (const auto& poly : d.body_outlines)
    for (const auto& q : poly) grow(q);
  const double pad = 0.12;
  x0 -= pad;
  x1 += pad;
  z0 -= pad;
  z1 += pad + 0.35;
  const double sx = area.width() / (x1 - x0), sz = area.height() / (z1 - z0);
  if (sx > sz) {
    const double extra = (area.width() / sz - (x1 - x0)) / 2;
    x0 -= extra;
    x1 += extra;
  } else {
    const double extra = (area.height() / sx - (z1 - z0)) / 2;
    z0 -= extra;
    z1 += extra;
  }
  Frame f;
  f.area = area;
  f.x0 = x0;
  f.x1 = x1;
  f.y0 = z0;
  f.y1 = z1;
  return f;
}

// The body's silhouette and the stroke plane through the wing base, x_s = (cos β, −sin β).
void DrawBodyAndStrokePlane(QPainter& p, const Frame& f, const StrokeDiagram& d, double beta) {
  p.save();
  p.setClipRect(f.area);
  p.setPen(QPen(QColor(150, 150, 150), 1));
  p.setBrush(QColor(215, 215, 215));
  for (const auto& poly : d.body_outlines) {
    QPolygonF q;
    for (const auto& pt : poly) q << f.Map(pt.x(), pt.y());
    p.drawPolygon(q);
  }
  const double L = 2.0 * std::max(f.x1 - f.x0, f.y1 - f.y0);
  p.setPen(QPen(QColor(90, 90, 90), 1.2, Qt::DashDotLine));
  p.drawLine(f.Map(-L * std::cos(beta), L * std::sin(beta)),
             f.Map(L * std::cos(beta), -L * std::sin(beta)));
  p.restore();
}

// The chords with leading-edge dots, t/T written beside those at 0, 0.25, 0.5, 0.75; the root.
void DrawChords(QPainter& p, const Frame& f, const StrokeDiagram& d) {
  p.save();
  p.setClipRect(f.area);
  p.setFont(Font(12));
  const QFontMetricsF fm(p.font());
  for (const auto& c : d.chords) {
    const QPointF le = f.Map(c.le.x(), c.le.y()), te = f.Map(c.te.x(), c.te.y());
    p.setPen(QPen(Qt::black, 2.4, Qt::SolidLine, Qt::RoundCap));
    p.drawLine(le, te);
    p.setPen(Qt::NoPen);
    p.setBrush(Qt::black);
    p.drawEllipse(le, 3.6, 3.6);
    const double q = c.frac * 4;
    if (std::abs(q - std::round(q)) >= 1e-9) continue;
    const QPointF mid = (le + te) / 2, base = f.Map(0, 0);
    QPointF dir = mid - base;
    const double len = std::hypot(dir.x(), dir.y());
    if (len > 1e-9) dir /= len;
    const QString s = QString("%1").arg(c.frac, 0, 'g', 3);
    const QPointF at = mid + dir * 26;
    p.setPen(QColor(30, 30, 160));
    p.drawText(QPointF(at.x() - fm.horizontalAdvance(s) / 2, at.y() + fm.ascent() / 2), s);
  }
  p.setPen(Qt::NoPen);
  p.setBrush(Qt::black);
  p.drawEllipse(f.Map(0, 0), 5.5, 5.5);
  p.restore();
}

}  // namespace

std::vector<std::filesystem::path> PlotStrokeDiagram(const AnalysisResult& r, Side side,
                                                     const std::filesystem::path& stem,
                                                     const PlotOptions& o) {
  o.Check();
  StrokeDiagram d;
  TipPathAndChords(r, side, o.stroke_diagram_instants, &d);
  BodyOutlines(r, side, &d);
  const Frame f = EqualScaleFrame(d, QRectF(90, 50, o.width - 120, o.height - 120));
  const QString title = QString("Stroke diagram, %1 (insect X–Z plane, mean of %2 wingbeats)")
                            .arg(SideTitle(side))
                            .arg(r.Wing(side).wingbeats.size());
  const int ni = o.stroke_diagram_instants;
  return Render(stem, o, title, [&](QPainter& p) {
    DrawAxes(p, f, "X / R   (X backward: anterior to the left)", "Z / R   (up)", title,
             AxesStyle{.x_intervals = 8, .y_intervals = 6});
    DrawBodyAndStrokePlane(p, f, d, r.beta);
    DrawCurve(p, f, d.path_x, d.path_z, QPen(QColor(60, 60, 60), 1.6, Qt::DashLine));
    DrawChords(p, f, d);
    DrawLegend(p, QPointF(f.area.right() - 8, f.area.top() + 8),
               {{"wing-tip path", QPen(QColor(60, 60, 60), 1.6, Qt::DashLine)},
                {QString("chord at %1 equidistant instants, dot = leading edge").arg(ni),
                 QPen(Qt::black, 2.4), Qt::transparent, true},
                {QString("stroke plane, β = %1°").arg(RadToDeg(r.beta), 0, 'f', 1),
                 QPen(QColor(90, 90, 90), 1.2, Qt::DashDotLine)},
                {"wing root", QPen(Qt::black), Qt::transparent, false, true},
                {"blue numbers: t/T of that chord", QPen(Qt::transparent)}});
  });
}

std::vector<std::string> AnalysisPlotStems() {
  return {"angles_right", "angles_left",          "bending_right",       "bending_left",
          "fold_right",   "fold_left",            "stroke_diagram_right", "stroke_diagram_left"};
}

std::vector<std::filesystem::path> WriteAnalysisPlots(const AnalysisResult& r,
                                                      const std::filesystem::path& dir,
                                                      const PlotOptions& o) {
  std::filesystem::create_directories(dir);
  std::vector<std::filesystem::path> out;
  for (Side s : {Side::kRight, Side::kLeft}) {
    const std::string n = SideName(s);
    for (const auto& p : PlotAngles(r, s, dir / ("angles_" + n), o)) out.push_back(p);
    for (const auto& p : PlotBending(r, s, dir / ("bending_" + n), o)) out.push_back(p);
    for (const auto& p : PlotFold(r, s, dir / ("fold_" + n), o)) out.push_back(p);
    for (const auto& p : PlotStrokeDiagram(r, s, dir / ("stroke_diagram_" + n), o))
      out.push_back(p);
  }
  return out;
}

}  // namespace wingbeat::plots
