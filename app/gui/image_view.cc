#include "app/gui/image_view.h"

#include <cmath>

#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>

#include "app/gui/overlay.h"

namespace wingbeat::gui {

ImageView::ImageView(int index, QWidget* parent) : QWidget(parent), index_(index) {
  setMouseTracking(false);
  setMinimumSize(200, 160);
  setFocusPolicy(Qt::ClickFocus);
}

void ImageView::SetImage(const QImage& image) {
  image_ = image;
  update();
}
void ImageView::SetModel(std::optional<fitting::ProjectedModel> model) {
  model_ = std::move(model);
  update();
}
void ImageView::SetTitle(const QString& title) {
  title_ = title;
  update();
}
void ImageView::ResetZoom() {
  zoom_ = 1;
  pan_ = {0, 0};
  update();
}

double ImageView::Scale() const {
  if (image_.isNull()) return 1;
  const double fit = std::min(width() / double(image_.width()), height() / double(image_.height()));
  return fit * zoom_;
}

// widget = s · (image − image_centre) + widget_centre + pan
QTransform ImageView::ImageToWidget() const {
  const double s = Scale();
  QTransform t;
  t.translate(width() / 2.0 + pan_.x(), height() / 2.0 + pan_.y());
  t.scale(s, s);
  t.translate(-image_.width() / 2.0, -image_.height() / 2.0);
  return t;
}

void ImageView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(30, 30, 30));
  if (!image_.isNull()) {
    p.save();
    p.setTransform(ImageToWidget());
    p.setRenderHint(QPainter::SmoothPixmapTransform, zoom_ < 2);
    p.drawImage(QPointF(-0.5, -0.5), image_);  // pixel centres at integer coordinates
    if (model_) PaintOverlay(p, *model_, Scale());
    p.restore();
  }
  p.setPen(Qt::white);
  p.fillRect(QRect(0, 0, width(), 18), QColor(0, 0, 0, 150));
  p.drawText(QRect(4, 0, width() - 8, 18), Qt::AlignVCenter | Qt::AlignLeft, title_);
}

void ImageView::wheelEvent(QWheelEvent* e) {
  if (image_.isNull()) return;
  const QPointF cursor = e->position();
  const QPointF under = ImageToWidget().inverted().map(cursor);
  zoom_ = std::clamp(zoom_ * std::pow(1.0015, e->angleDelta().y()), 0.2, 60.0);
  // Keep the image point under the cursor where it was.
  const QPointF now = ImageToWidget().map(under);
  pan_ += cursor - now;
  update();
}

void ImageView::mousePressEvent(QMouseEvent* e) {
  last_mouse_ = e->position();
  drag_wing_ = -1;
  if (e->button() == Qt::LeftButton && model_) {
    const QTransform t = ImageToWidget();
    for (int w = 0; w < 2; ++w) {
      const QPointF tip = t.map(QPointF(model_->wing_tips[w].x, model_->wing_tips[w].y));
      if (QLineF(tip, e->position()).length() <= kTipHandleRadiusPx + 4) drag_wing_ = w;
    }
  }
  panning_ = drag_wing_ < 0;
}

void ImageView::mouseMoveEvent(QMouseEvent* e) {
  if (drag_wing_ >= 0) {
    emit TipDragged(index_, drag_wing_, ImageToWidget().inverted().map(e->position()), false);
  } else if (panning_) {
    pan_ += e->position() - last_mouse_;
    update();
  }
  last_mouse_ = e->position();
}

void ImageView::mouseReleaseEvent(QMouseEvent* e) {
  if (drag_wing_ >= 0)
    emit TipDragged(index_, drag_wing_, ImageToWidget().inverted().map(e->position()), true);
  drag_wing_ = -1;
  panning_ = false;
}

void ImageView::mouseDoubleClickEvent(QMouseEvent*) { ResetZoom(); }

}  // namespace wingbeat::gui
