#pragma once
// Dialogs: a new recording from three camera folders / video files, and the calibration view
// (detected target corners and reprojection residuals per camera).

#include <filesystem>

#include <QDialog>

#include "app/gui/calibration_view.h"

class QLineEdit;
class QDoubleSpinBox;
class QComboBox;
class QLabel;
class QSpinBox;

namespace wingbeat::gui {

class NewRecordingDialog : public QDialog {
  Q_OBJECT

 public:
  explicit NewRecordingDialog(QWidget* parent = nullptr);
  // Writes the manifest; on failure shows the reason and stays open.
  void accept() override;
  std::filesystem::path ManifestPath() const { return written_; }

 private:
  QLineEdit* sources_[3];
  QLineEdit* calibration_;
  QLineEdit* morphology_;
  QLineEdit* manifest_;
  QDoubleSpinBox* fps_;
  std::filesystem::path written_;
};

class CalibrationDialog : public QDialog {
  Q_OBJECT

 public:
  CalibrationDialog(std::filesystem::path images_manifest, std::filesystem::path calibration,
                    QWidget* parent = nullptr);
  bool ShowPose(int pose);  // false (and a message) when the data cannot be read

 private:
  std::filesystem::path images_, calibration_;
  QComboBox* pose_;
  QSpinBox* magnify_;
  QLabel* summary_;
  QWidget* panels_[3];
  CalibrationViewData data_;
  friend class CalibrationPanel;
};

}  // namespace wingbeat::gui
