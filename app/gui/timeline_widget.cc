#include "app/gui/timeline_widget.h"

#include <cmath>

#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>

#include "app/gui/overlay.h"

namespace wingbeat::gui {

TimelineWidget::TimelineWidget(QWidget* parent) : QWidget(parent) { setMinimumHeight(220); }

void TimelineWidget::SetData(TimelineData data, int begin, int end) {
  data_ = std::move(data);
  begin_ = begin;
  end_ = std::max(end, begin + 1);
  update();
}
void TimelineWidget::SetCurrentFrame(int k) {
  current_ = k;
  update();
}

QRectF TimelineWidget::PlotArea() const { return QRectF(84, 6, width() - 94, height() - 36); }

int TimelineWidget::FrameAt(double x) const {
  const QRectF a = PlotArea();
  return begin_ + static_cast<int>(std::lround((x - a.left()) / a.width() * (end_ - 1 - begin_)));
}

void TimelineWidget::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(250, 250, 250));
  p.setRenderHint(QPainter::Antialiasing, true);
  const QRectF area = PlotArea();
  const char* names[4] = {"phi (deg)", "theta (deg)", "psi (deg)", "d_m/R"};
  const double row_h = area.height() / 4;
  auto x_of = [&](double frame) {
    return area.left() + (frame - begin_) / std::max(1, end_ - 1 - begin_) * area.width();
  };
  for (int q = 0; q < 4; ++q) {
    const QRectF row(area.left(), area.top() + q * row_h, area.width(), row_h - 4);
    // Range over both wings' raw and smooth values.
    double lo = INFINITY, hi = -INFINITY;
    for (int w = 0; w < 2; ++w) {
      for (double v : data_.curves[q][w].raw)
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      for (double v : data_.curves[q][w].smooth)
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    if (!std::isfinite(lo)) lo = -1, hi = 1;
    if (hi - lo < 1e-9) lo -= 1, hi += 1;
    const double pad = 0.08 * (hi - lo);
    lo -= pad, hi += pad;
    auto y_of = [&](double v) { return row.bottom() - (v - lo) / (hi - lo) * row.height(); };
    p.setPen(QColor(200, 200, 200));
    p.setBrush(Qt::white);
    p.drawRect(row);
    p.setPen(Qt::black);
    p.drawText(QRectF(0, row.top(), 80, row.height()), Qt::AlignVCenter | Qt::AlignRight, names[q]);
    p.setPen(QColor(120, 120, 120));
    QFont small = p.font();
    small.setPointSizeF(small.pointSizeF() * 0.8);
    p.setFont(small);
    p.drawText(QRectF(row.left() + 2, row.top(), 80, 14), Qt::AlignLeft, QString::number(hi, 'g', 3));
    p.drawText(QRectF(row.left() + 2, row.bottom() - 14, 80, 14), Qt::AlignLeft, QString::number(lo, 'g', 3));
    p.setFont(QFont());
    // Flagged frames.
    p.setPen(QPen(QColor(220, 0, 0), 2));
    for (int f : data_.flagged) p.drawLine(QPointF(x_of(f), row.bottom()), QPointF(x_of(f), row.bottom() - 8));
    for (int w = 0; w < 2; ++w) {
      const TimelineCurve& c = data_.curves[q][w];
      const QColor col = WingColor(w);
      // Smooth: a line through consecutive samples.
      QPainterPath path;
      bool pen_down = false;
      for (size_t i = 0; i < c.smooth.size(); ++i) {
        if (!std::isfinite(c.smooth[i])) { pen_down = false; continue; }
        const QPointF pt(x_of(c.smooth_frames[i]), y_of(c.smooth[i]));
        if (pen_down) path.lineTo(pt); else path.moveTo(pt);
        pen_down = true;
      }
      p.setPen(QPen(col.darker(120), 1.6));
      p.setBrush(Qt::NoBrush);
      p.drawPath(path);
      p.setPen(Qt::NoPen);
      p.setBrush(col);
      for (size_t i = 0; i < c.raw.size(); ++i)
        if (std::isfinite(c.raw[i])) p.drawEllipse(QPointF(x_of(c.frames[i]), y_of(c.raw[i])), 1.8, 1.8);
    }
  }
  // Current frame and the axis.
  p.setPen(QPen(QColor(40, 40, 40), 1, Qt::DashLine));
  p.drawLine(QPointF(x_of(current_), area.top()), QPointF(x_of(current_), area.bottom()));
  p.setPen(Qt::black);
  const int step = std::max(1, (end_ - begin_) / 10);
  for (int f = begin_; f < end_; f += step)
    p.drawText(QRectF(x_of(f) - 30, area.bottom() + 2, 60, 14), Qt::AlignHCenter, QString::number(f));
  p.drawText(QRectF(area.left(), area.bottom() + 16, area.width(), 14), Qt::AlignLeft,
             "frame   (dots raw, lines smooth; orange right, cyan left; red ticks flagged)   " + data_.note);
}

void TimelineWidget::mousePressEvent(QMouseEvent* e) {
  if (PlotArea().contains(e->position())) emit FrameClicked(FrameAt(e->position().x()));
}
void TimelineWidget::mouseMoveEvent(QMouseEvent* e) {
  if (e->buttons() & Qt::LeftButton) emit FrameClicked(std::clamp(FrameAt(e->position().x()), begin_, end_ - 1));
}

}  // namespace wingbeat::gui
