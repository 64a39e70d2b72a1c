#include "app/gui/overlay.h"

#include <QPainterPath>
#include <QPolygonF>

namespace wingbeat::gui {
namespace {

QPolygonF Poly(const std::vector<cv::Point2f>& pts) {
  QPolygonF p;
  for (const auto& q : pts) p << QPointF(q.x, q.y);
  return p;
}
QPointF Pt(const cv::Point2f& p) { return {p.x, p.y}; }

}  // namespace

QColor WingColor(int wing) { return wing == 0 ? QColor(255, 140, 0) : QColor(0, 200, 255); }

void PaintOverlay(QPainter& painter, const fitting::ProjectedModel& model, double scale) {
  const double px = 1.0 / std::max(scale, 1e-6);  // one screen pixel in image pixels
  painter.save();
  painter.setRenderHint(QPainter::Antialiasing, true);
  painter.setBrush(Qt::NoBrush);
  // Body ellipsoids.
  painter.setPen(QPen(QColor(255, 230, 0, 220), 1.2 * px));
  for (const auto& part : model.body_parts) painter.drawPolygon(Poly(part));
  // Body line and hinge line.
  painter.setPen(QPen(QColor(255, 255, 120), 1.2 * px, Qt::DashLine));
  painter.drawLine(Pt(model.head), Pt(model.abdomen_tip));
  painter.drawLine(Pt(model.wing_bases[0]), Pt(model.wing_bases[1]));
  for (int w = 0; w < 2; ++w) {
    const QColor c = WingColor(w);
    QColor fill = c;
    fill.setAlpha(40);
    painter.setPen(QPen(c, 1.3 * px));
    painter.setBrush(fill);
    painter.drawPolygon(Poly(model.wings[w]));
    painter.setBrush(Qt::NoBrush);
    // The membrane's edge inside the brim of hairs (when the morphology has it): dotted.
    if (model.membranes[w].size() >= 3) {
      painter.setPen(QPen(c.lighter(150), 1.0 * px, Qt::DotLine));
      painter.drawPolygon(Poly(model.membranes[w]));
    }
    // The fore/hindwing boundary (§6b), about which the hindwing folds: dashed.
    if (model.hindwing_boundaries[w].size() == 2) {
      painter.setPen(QPen(c.lighter(150), 1.0 * px, Qt::DashLine));
      painter.drawPolyline(Poly(model.hindwing_boundaries[w]));
    }
    // Leading edge: thick.
    painter.setPen(QPen(c.lighter(130), 3.0 * px, Qt::SolidLine, Qt::RoundCap));
    painter.drawPolyline(Poly(model.leading_edges[w]));
    // Wing base: filled dot; tip: the drag handle.
    painter.setPen(QPen(Qt::black, 0.8 * px));
    painter.setBrush(c);
    painter.drawEllipse(Pt(model.wing_bases[w]), 3 * px, 3 * px);
    painter.setBrush(Qt::NoBrush);
    painter.setPen(QPen(c, 1.5 * px));
    painter.drawEllipse(Pt(model.wing_tips[w]), kTipHandleRadiusPx * px, kTipHandleRadiusPx * px);
  }
  // Head and abdomen tip.
  painter.setPen(QPen(Qt::black, 0.8 * px));
  painter.setBrush(QColor(255, 60, 60));
  painter.drawEllipse(Pt(model.head), 2.5 * px, 2.5 * px);
  painter.setBrush(QColor(255, 230, 0));
  painter.drawEllipse(Pt(model.abdomen_tip), 2.5 * px, 2.5 * px);
  painter.restore();
}

}  // namespace wingbeat::gui
