#pragma once
// One camera's view: the frame with the model overlay; wheel = zoom about the cursor, drag
// with the right/middle button (or left off a handle) = pan, double-click = fit to the window,
// left-drag a wing-tip handle = turn that wing (the session does the geometry).

#include <optional>

#include <QImage>
#include <QWidget>

#include "fitting/frame_fitter.h"

namespace wingbeat::gui {

class ImageView : public QWidget {
  Q_OBJECT

 public:
  ImageView(int index, QWidget* parent = nullptr);
  void SetImage(const QImage& image);
  void SetModel(std::optional<fitting::ProjectedModel> model);
  void SetTitle(const QString& title);
  void ResetZoom();
  QSize sizeHint() const override { return {420, 340}; }

 signals:
  void TipDragged(int view, int wing, QPointF image_px, bool finished);

 protected:
  void paintEvent(QPaintEvent*) override;
  void wheelEvent(QWheelEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void mouseDoubleClickEvent(QMouseEvent*) override;

 private:
  double Scale() const;
  QTransform ImageToWidget() const;

  int index_;
  QImage image_;
  std::optional<fitting::ProjectedModel> model_;
  QString title_;
  double zoom_ = 1;     // relative to fit-to-window
  QPointF pan_{0, 0};   // widget pixels
  int drag_wing_ = -1;
  bool panning_ = false;
  QPointF last_mouse_;
};

}  // namespace wingbeat::gui
