#include "app/gui/dialogs.h"

#include <cmath>

#include <QComboBox>
#include <QDialogButtonBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QPainter>
#include <QPushButton>
#include <QSpinBox>
#include <QVBoxLayout>

#include "app/gui/session.h"

namespace wingbeat::gui {

namespace fs = std::filesystem;

namespace {

QWidget* WithBrowse(QLineEdit* edit, bool folder, QWidget* parent) {
  auto* w = new QWidget(parent);
  auto* l = new QHBoxLayout(w);
  l->setContentsMargins(0, 0, 0, 0);
  l->addWidget(edit);
  auto* b = new QPushButton("Browse...", w);
  l->addWidget(b);
  QObject::connect(b, &QPushButton::clicked, w, [edit, folder, w] {
    const QString s = folder ? QFileDialog::getExistingDirectory(w, "Camera folder", edit->text())
                             : QFileDialog::getOpenFileName(w, "File", edit->text());
    if (!s.isEmpty()) edit->setText(s);
  });
  return w;
}

}  // namespace

NewRecordingDialog::NewRecordingDialog(QWidget* parent) : QDialog(parent) {
  setWindowTitle("New recording from camera folders");
  auto* form = new QFormLayout;
  for (int i = 0; i < 3; ++i) {
    sources_[i] = new QLineEdit(this);
    sources_[i]->setPlaceholderText("folder of numbered images, or a video file");
    form->addRow(QString("Camera %1").arg(i + 1), WithBrowse(sources_[i], true, this));
  }
  calibration_ = new QLineEdit(this);
  morphology_ = new QLineEdit(this);
  manifest_ = new QLineEdit(this);
  manifest_->setPlaceholderText(".../recording.json");
  fps_ = new QDoubleSpinBox(this);
  fps_->setRange(0, 1e7);
  fps_->setValue(10000);
  fps_->setSuffix(" fps");
  form->addRow("Calibration (calibration.json)", WithBrowse(calibration_, false, this));
  form->addRow("Morphology (morphology.json)", WithBrowse(morphology_, false, this));
  form->addRow("Frame rate", fps_);
  form->addRow("Write manifest to", manifest_);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, this);
  connect(buttons, &QDialogButtonBox::accepted, this, &NewRecordingDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  auto* v = new QVBoxLayout(this);
  v->addLayout(form);
  v->addWidget(buttons);
  resize(640, 260);
}

void NewRecordingDialog::accept() {
  try {
    std::vector<fs::path> sources;
    for (auto* s : sources_) sources.emplace_back(s->text().trimmed().toStdString());
    fs::path manifest = manifest_->text().trimmed().toStdString();
    if (manifest.empty()) manifest = fs::path(sources[0]).parent_path() / "recording.json";
    const RecordingManifest m = ManifestFromSources(
        sources, manifest, calibration_->text().trimmed().toStdString(),
        morphology_->text().trimmed().toStdString(), fps_->value());
    m.Save(manifest);
    written_ = manifest;
    QDialog::accept();
  } catch (const std::exception& e) {
    QMessageBox::warning(this, "New recording", QString("Cannot create the recording:\n\n%1").arg(e.what()));
  }
}

// One camera of the calibration view: the pose image, detected corners (green), the
// calibrated projection (red) and the residual vectors magnified.
class CalibrationPanel : public QWidget {
 public:
  CalibrationPanel(CalibrationDialog* dialog, int index) : QWidget(dialog), dialog_(dialog), index_(index) {
    setMinimumSize(320, 260);
  }

 protected:
  void paintEvent(QPaintEvent*) override {
    QPainter p(this);
    p.fillRect(rect(), QColor(30, 30, 30));
    if (index_ >= static_cast<int>(dialog_->data_.cameras.size())) return;
    const CalibrationCameraView& v = dialog_->data_.cameras[index_];
    const int title_h = 34;
    if (!v.image.isNull()) {
      const double s = std::min(width() / double(v.image.width()), (height() - title_h) / double(v.image.height()));
      p.save();
      p.translate((width() - s * v.image.width()) / 2, title_h);
      p.scale(s, s);
      p.drawImage(QPointF(-0.5, -0.5), v.image);
      p.setRenderHint(QPainter::Antialiasing);
      const double px = 1 / s, mag = dialog_->magnify_->value();
      for (size_t i = 0; i < v.detected.size(); ++i) {
        const QPointF d(v.detected[i].x(), v.detected[i].y());
        p.setPen(QPen(QColor(0, 220, 0), 1.2 * px));
        p.drawEllipse(d, 3 * px, 3 * px);
        if (i < v.projected.size()) {
          const QPointF q(v.projected[i].x(), v.projected[i].y());
          p.setPen(QPen(QColor(255, 40, 40), 1.2 * px));
          p.drawLine(q + QPointF(-3 * px, 0), q + QPointF(3 * px, 0));
          p.drawLine(q + QPointF(0, -3 * px), q + QPointF(0, 3 * px));
          p.setPen(QPen(QColor(255, 200, 0), 1.5 * px));
          p.drawLine(d, d + mag * (d - q));  // residual, magnified
        }
      }
      p.restore();
    }
    p.setPen(Qt::white);
    QString line2 = v.status;
    if (std::isfinite(v.rms_px))
      line2 += QString("; this pose: %1 corners, rms %2 px, max %3 px")
                   .arg(v.detected.size()).arg(v.rms_px, 0, 'f', 3).arg(v.max_px, 0, 'f', 3);
    QString line1 = v.name;
    if (std::isfinite(v.report_rms_px))
      line1 += QString("   all poses (report): %1 points, rms %2 px, max %3 px")
                   .arg(v.report_points).arg(v.report_rms_px, 0, 'f', 3).arg(v.report_max_px, 0, 'f', 3);
    p.drawText(QRect(4, 0, width() - 8, 16), Qt::AlignLeft | Qt::AlignVCenter, line1);
    p.drawText(QRect(4, 16, width() - 8, 16), Qt::AlignLeft | Qt::AlignVCenter, line2);
  }

 private:
  CalibrationDialog* dialog_;
  int index_;
};

CalibrationDialog::CalibrationDialog(fs::path images_manifest, fs::path calibration, QWidget* parent)
    : QDialog(parent), images_(std::move(images_manifest)), calibration_(std::move(calibration)) {
  setWindowTitle("Calibration: detected target corners and reprojection residuals");
  pose_ = new QComboBox(this);
  magnify_ = new QSpinBox(this);
  magnify_->setRange(1, 5000);
  magnify_->setValue(200);
  magnify_->setPrefix("residuals x");
  summary_ = new QLabel(this);
  auto* top = new QHBoxLayout;
  top->addWidget(new QLabel("Target pose:", this));
  top->addWidget(pose_);
  top->addWidget(magnify_);
  top->addWidget(summary_, 1);
  auto* row = new QHBoxLayout;
  for (int i = 0; i < 3; ++i) {
    panels_[i] = new CalibrationPanel(this, i);
    row->addWidget(panels_[i]);
  }
  auto* legend = new QLabel(
      "green circles: detected corners; red crosses: corners projected through the calibrated "
      "camera; yellow: residual (detected - projected), magnified", this);
  auto* v = new QVBoxLayout(this);
  v->addLayout(top);
  v->addLayout(row, 1);
  v->addWidget(legend);
  connect(pose_, &QComboBox::currentIndexChanged, this, [this](int i) { if (i >= 0) ShowPose(i); });
  connect(magnify_, &QSpinBox::valueChanged, this, [this] { for (auto* p : panels_) p->update(); });
  resize(1300, 460);
}

bool CalibrationDialog::ShowPose(int pose) {
  QString error;
  CalibrationViewData d;
  if (!LoadCalibrationView(images_, calibration_, pose, &d, &error)) {
    QMessageBox::warning(this, "Calibration", error);
    return false;
  }
  data_ = std::move(d);
  if (pose_->count() != static_cast<int>(data_.poses.size())) {
    const QSignalBlocker block(pose_);
    pose_->clear();
    for (const auto& p : data_.poses) pose_->addItem(QString::fromStdString(p));
  }
  {
    const QSignalBlocker block(pose_);
    pose_->setCurrentIndex(pose);
  }
  summary_->setText(data_.summary);
  for (auto* p : panels_) p->update();
  return true;
}

}  // namespace wingbeat::gui
