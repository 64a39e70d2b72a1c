#include "app/plots/plot_support.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

#include <QBuffer>
#include <QColor>
#include <QCoreApplication>
#include <QFontMetricsF>
#include <QGuiApplication>
#include <QImage>
#include <QPainterPath>
#include <QSvgGenerator>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::plots::detail {

void EnsureGuiApplication() {
  if (QCoreApplication::instance()) return;
  qputenv("QT_QPA_PLATFORM", "offscreen");
  // Qt warns on stderr without a runtime folder; a headless command gets a private one
  // (this user's, mode 0700, as Qt requires), made once and reused.
  if (qEnvironmentVariableIsEmpty("XDG_RUNTIME_DIR")) {
    const std::string folder = "/tmp/wingbeat-runtime-" + std::to_string(getuid());
    mkdir(folder.c_str(), 0700);
    struct stat st {};
    if (lstat(folder.c_str(), &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == getuid() &&
        (st.st_mode & 0777) == 0700)
      qputenv("XDG_RUNTIME_DIR", folder.c_str());
  }
  static int argc = 1;
  static char name[] = "wingbeat";
  static char* argv[] = {name, nullptr};
  static QGuiApplication* app = new QGuiApplication(argc, argv);
  (void)app;
}

QFont Font(int pixel_size, bool bold, bool italic) {
  QFont f("DejaVu Sans");
  f.setPixelSize(pixel_size);
  f.setBold(bold);
  f.setItalic(italic);
  return f;
}

double NiceStep(double span, int target) {
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

std::vector<double> NiceTicks(double lo, double hi, int target, double* step_out) {
  const double step = NiceStep(hi - lo, target);
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step)
    ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  if (step_out) *step_out = step;
  return ticks;
}

QString TickLabel(double v, double step) {
  int decimals = 0;
  while (decimals < 6 && std::abs(step * std::pow(10.0, decimals) -
                                  std::round(step * std::pow(10.0, decimals))) > 1e-6)
    ++decimals;
  QString s = QString::number(v, 'f', decimals);
  if (s.startsWith('-') && s.toDouble() == 0) s.remove(0, 1);
  return s.replace('-', QChar(0x2212));  // a real minus sign
}

void DrawAxes(QPainter& p, const Frame& f, const QString& x_label, const QString& y_label,
              const QString& title, const AxesStyle& style) {
  double xs = 0, ys = 0;
  const std::vector<double> xt = NiceTicks(f.x0, f.x1, style.x_intervals, &xs);
  const std::vector<double> yt = NiceTicks(f.y0, f.y1, style.y_intervals, &ys);
  const auto label = [&](double v, double step) {
    return style.general_format ? QString::number(std::abs(v) < 1e-9 * step ? 0.0 : v, 'g', 4)
                                : TickLabel(v, step);
  };
  p.save();
  p.setPen(QPen(QColor(225, 225, 225), 1));
  for (double x : xt) p.drawLine(f.Map(x, f.y0), f.Map(x, f.y1));
  for (double y : yt) p.drawLine(f.Map(f.x0, y), f.Map(f.x1, y));
  p.setPen(QPen(Qt::black, 1.2));
  p.setBrush(Qt::NoBrush);
  p.drawRect(f.area);
  if (style.zero_line && f.y0 < 0 && f.y1 > 0) {
    p.setPen(QPen(QColor(120, 120, 120), 1, Qt::DashLine));
    p.drawLine(f.Map(f.x0, 0), f.Map(f.x1, 0));
  }
  // Tick marks share the frame's pen; labels alone are drawn with a plain one.
  p.setPen(style.tick_marks ? QPen(Qt::black, 1.2) : QPen(Qt::black));
  p.setFont(Font(style.tick_font_px));
  const QFontMetricsF fm(p.font());
  for (double x : xt) {
    const QPointF a = f.Map(x, f.y0);
    if (style.tick_marks) p.drawLine(a, a - QPointF(0, 6));
    const QString s = label(x, xs);
    p.drawText(QPointF(a.x() - fm.horizontalAdvance(s) / 2, a.y() + fm.ascent() + style.x_tick_gap),
               s);
  }
  double widest = 0;
  for (double y : yt) {
    const QPointF a = f.Map(f.x0, y);
    if (style.tick_marks) p.drawLine(a, a + QPointF(6, 0));
    const QString s = label(y, ys);
    widest = std::max(widest, fm.horizontalAdvance(s));
    p.drawText(
        QPointF(a.x() - fm.horizontalAdvance(s) - style.y_tick_gap, a.y() + fm.ascent() / 2 - 1),
        s);
  }
  p.setFont(Font(style.label_font_px));
  const QFontMetricsF lm(p.font());
  p.drawText(QPointF(f.area.center().x() - lm.horizontalAdvance(x_label) / 2,
                     f.area.bottom() + fm.height() + lm.ascent() + style.x_label_gap),
             x_label);
  p.save();
  p.translate(style.y_label_offset > 0 ? f.area.left() - style.y_label_offset
                                       : f.area.left() - widest - 16 - lm.descent(),
              f.area.center().y());
  p.rotate(-90);
  p.drawText(QPointF(-lm.horizontalAdvance(y_label) / 2, 0), y_label);
  p.restore();
  p.setFont(Font(style.title_font_px, true));
  const QFontMetricsF tm(p.font());
  const double title_x = style.centre_title
                             ? f.area.center().x() - tm.horizontalAdvance(title) / 2
                             : f.area.left();
  p.drawText(QPointF(title_x, f.area.top() - style.title_gap), title);
  p.restore();
}

void DrawCurve(QPainter& p, const Frame& f, const std::vector<double>& x,
               const std::vector<double>& y, const QPen& pen) {
  QPainterPath path;
  bool open = false;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      open = false;
      continue;
    }
    const QPointF q = f.Map(x[i], y[i]);
    if (open) {
      path.lineTo(q);
    } else {
      path.moveTo(q);
      open = true;
    }
  }
  p.save();
  p.setClipRect(f.area);
  p.setPen(pen);
  p.setBrush(Qt::NoBrush);
  p.drawPath(path);
  p.restore();
}

void ExtendRange(double v, double* lo, double* hi) {
  if (!std::isfinite(v)) return;
  *lo = std::min(*lo, v);
  *hi = std::max(*hi, v);
}

void ExtendRange(const std::vector<double>& v, double* lo, double* hi) {
  for (double x : v) ExtendRange(x, lo, hi);
}

std::vector<std::filesystem::path> RenderPngAndSvg(const std::filesystem::path& stem, int width,
                                                   int height,
                                                   const std::function<void(QPainter&)>& draw,
                                                   const QString& svg_title,
                                                   const QString& svg_description) {
  EnsureGuiApplication();
  if (!stem.parent_path().empty()) std::filesystem::create_directories(stem.parent_path());
  const std::filesystem::path png = stem.string() + ".png", svg = stem.string() + ".svg";
  {
    QImage image(width, height, QImage::Format_ARGB32_Premultiplied);
    image.fill(Qt::white);
    QPainter p(&image);
    p.setRenderHint(QPainter::Antialiasing, true);
    p.setRenderHint(QPainter::TextAntialiasing, true);
    draw(p);
    p.end();
    // Encoded into memory, then written as one file (WriteTextFileAtomically), as the SVG.
    QBuffer buffer;
    buffer.open(QIODevice::WriteOnly);
    if (!image.save(&buffer, "PNG")) throw MakeError(png.string(), ": could not encode the PNG");
    WriteTextFileAtomically(png, buffer.data().toStdString());
  }
  {
    QBuffer buffer;
    buffer.open(QIODevice::WriteOnly);
    QSvgGenerator gen;
    gen.setOutputDevice(&buffer);
    gen.setSize(QSize(width, height));
    gen.setViewBox(QRect(0, 0, width, height));
    if (!svg_title.isEmpty()) gen.setTitle(svg_title);
    if (!svg_description.isEmpty()) gen.setDescription(svg_description);
    QPainter p;
    if (!p.begin(&gen)) throw MakeError(svg.string(), ": could not write the SVG");
    p.setRenderHint(QPainter::Antialiasing, true);
    p.fillRect(QRectF(0, 0, width, height), Qt::white);
    draw(p);
    p.end();
    if (buffer.data().isEmpty()) throw MakeError(svg.string(), ": could not draw the SVG");
    WriteTextFileAtomically(svg, buffer.data().toStdString());
  }
  return {png, svg};
}

}  // namespace wingbeat::plots::detail
