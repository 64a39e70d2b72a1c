#pragma once
// Drawing helpers shared by the analysis plots (plots.cc) and the aerodynamic plots
// (aero_plots.cc): the headless Qt bootstrap, fonts, the data-to-pixel mapping, nice ticks,
// axes, curves, value ranges and the PNG + SVG output. Internal to wingbeat_plots.

#include <filesystem>
#include <functional>
#include <vector>

#include <QFont>
#include <QPainter>
#include <QPen>
#include <QPointF>
#include <QRectF>
#include <QString>

namespace wingbeat::plots::detail {

// Fonts need a QGuiApplication. The CLI has none: this creates one on the offscreen platform
// (never a window, no display needed) and keeps it for the life of the process.
void EnsureGuiApplication();

// The plots' font (DejaVu Sans) at a pixel size.
QFont Font(int pixel_size, bool bold = false, bool italic = false);

// A data rectangle [x0, x1] × [y0, y1] mapped onto a pixel rectangle (y up).
struct Frame {
  QRectF area;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  QPointF Map(double x, double y) const {
    return {area.left() + (x - x0) / (x1 - x0) * area.width(),
            area.bottom() - (y - y0) / (y1 - y0) * area.height()};
  }
};

// A "nice" tick step (1, 2, 2.5 or 5 × 10^k) that cuts `span` into about `target` intervals.
double NiceStep(double span, int target);

// The multiples of NiceStep(hi − lo, target) within [lo, hi] (a value within 1e-12 of a step
// from 0 is 0); the step goes to *step_out when that is not null.
std::vector<double> NiceTicks(double lo, double hi, int target, double* step_out = nullptr);

// A tick value with as many decimals as `step` needs, and a real minus sign.
QString TickLabel(double v, double step);

// How DrawAxes looks. The defaults are the analysis plots'; aero_plots.cc has its own.
struct AxesStyle {
  int x_intervals = 10, y_intervals = 7;  // about this many tick intervals per axis
  int tick_font_px = 13, label_font_px = 15, title_font_px = 16;  // the title is bold
  bool tick_marks = true;       // short ticks inside the frame at the bottom and left labels
  bool general_format = false;  // tick labels as %.4g instead of TickLabel's fixed decimals
  double x_tick_gap = 5;        // px from the frame down to the x tick labels' ascent
  double y_tick_gap = 6;        // px from the y tick labels to the frame
  double x_label_gap = 10;      // px from below the x tick labels to the x label's ascent
  double y_label_offset = 0;    // px from the frame to the y label; 0: clear of the widest tick
  bool centre_title = true;     // centred over the frame, else left-aligned with it
  double title_gap = 14;        // px from the title's baseline up to the frame
  bool zero_line = false;       // a dashed grey line at y = 0 when 0 is inside (y0, y1)
};

// Grid, frame, tick labels, axis labels and title of the plot area `f`.
void DrawAxes(QPainter& p, const Frame& f, const QString& x_label, const QString& y_label,
              const QString& title, const AxesStyle& style = {});

// Polyline through the points (x[i], y[i]), clipped to the plot area; a non-finite point breaks
// it.
void DrawCurve(QPainter& p, const Frame& f, const std::vector<double>& x,
               const std::vector<double>& y, const QPen& pen);

// Widens [*lo, *hi] to include v when v is finite.
void ExtendRange(double v, double* lo, double* hi);
// Widens [*lo, *hi] to include the finite values of v.
void ExtendRange(const std::vector<double>& v, double* lo, double* hi);

// Draws the figure twice, onto a width × height QImage written as stem.png and onto a
// QSvgGenerator writing stem.svg in the same user units, both on white and antialiased. Creates
// stem's folder, returns {png, svg}, throws when either cannot be written. The SVG's <title> and
// <desc> are svg_title and svg_description when not empty.
std::vector<std::filesystem::path> RenderPngAndSvg(const std::filesystem::path& stem, int width,
                                                   int height,
                                                   const std::function<void(QPainter&)>& draw,
                                                   const QString& svg_title = {},
                                                   const QString& svg_description = {});

}  // namespace wingbeat::plots::detail
