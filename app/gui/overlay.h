#pragma once
// Draws the projected model over a view (QPainter, no widgets): each wing's bent planform
// outline in its colour (right = orange, left = cyan) with the leading edge as a thick line and
// the membrane's edge inside the brim of hairs dotted (when the morphology has it), the
// outline folded by γ about the fore/hindwing boundary, drawn dashed (§6b, when it has one),
// the body ellipsoids' outlines, the body line (head → abdomen tip) and the hinge line between
// the wing-base points, the bases as dots and the tips as drag handles. Painter coordinates are
// image pixels (the caller sets the zoom/pan transform).

#include <QColor>
#include <QPainter>

#include "fitting/frame_fitter.h"

namespace wingbeat::gui {

QColor WingColor(int wing);  // [0] right, [1] left
constexpr double kTipHandleRadiusPx = 6;  // screen pixels

// `scale`: screen pixels per image pixel (line widths and handles stay constant on screen).
void PaintOverlay(QPainter& painter, const fitting::ProjectedModel& model, double scale);

}  // namespace wingbeat::gui
