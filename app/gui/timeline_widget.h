#pragma once
// Timeline plots of φ, θ, ψ and d_m/R over the frames: raw values as dots, smooth curves as
// lines (right wing orange, left cyan), flagged frames as red ticks, the current frame as a
// vertical line; a click (or drag) jumps to the frame under the cursor.

#include <QWidget>

#include "app/gui/session.h"

namespace wingbeat::gui {

class TimelineWidget : public QWidget {
  Q_OBJECT

 public:
  explicit TimelineWidget(QWidget* parent = nullptr);
  void SetData(TimelineData data, int begin, int end);
  void SetCurrentFrame(int k);
  QSize sizeHint() const override { return {1200, 300}; }

 signals:
  void FrameClicked(int k);

 protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;

 private:
  QRectF PlotArea() const;
  int FrameAt(double x) const;

  TimelineData data_;
  int begin_ = 0, end_ = 1, current_ = 0;
};

}  // namespace wingbeat::gui
