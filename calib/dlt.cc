#include "calib/dlt.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

DltImageOrigin DltImageOriginFromString(const std::string& name) {
  if (name == "dltdv") return DltImageOrigin::kDltdv;
  if (name == "bottom-left-0") return DltImageOrigin::kBottomLeftZeroBased;
  if (name == "top-left") return DltImageOrigin::kTopLeft;
  throw MakeError("DLT image origin '", name, "' unknown (dltdv, bottom-left-0, top-left)");
}

std::string ToString(DltImageOrigin origin) {
  switch (origin) {
    case DltImageOrigin::kDltdv: return "dltdv";
    case DltImageOrigin::kBottomLeftZeroBased: return "bottom-left-0";
    case DltImageOrigin::kTopLeft: return "top-left";
  }
  return "?";
}

namespace {

// [u_dlt v_dlt 1]ᵀ = A [u_cv v_cv 1]ᵀ
Eigen::Matrix3d CvToDltMatrix(int height, DltImageOrigin origin) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  switch (origin) {
    case DltImageOrigin::kDltdv:
      a << 1, 0, 1, 0, -1, height, 0, 0, 1;
      break;
    case DltImageOrigin::kBottomLeftZeroBased:
      a << 1, 0, 0, 0, -1, height - 1, 0, 0, 1;
      break;
    case DltImageOrigin::kTopLeft:
      break;
  }
  return a;
}

Eigen::Matrix<double, 3, 4> ToMatrix(const DltCoefficients& c) {
  Eigen::Matrix<double, 3, 4> p;
  p << c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], 1.0;
  return p;
}

}  // namespace

Eigen::Vector2d OpenCvToDltPixel(const Eigen::Vector2d& cv_px, int height, DltImageOrigin origin) {
  return (CvToDltMatrix(height, origin) * cv_px.homogeneous()).head<2>();
}

Eigen::Vector2d DltToOpenCvPixel(const Eigen::Vector2d& dlt_px, int height, DltImageOrigin origin) {
  return (CvToDltMatrix(height, origin).inverse() * dlt_px.homogeneous()).head<2>();
}

Eigen::Vector2d DltProject(const DltCoefficients& c, const Eigen::Vector3d& x) {
  const double w = c[8] * x.x() + c[9] * x.y() + c[10] * x.z() + 1.0;
  return {(c[0] * x.x() + c[1] * x.y() + c[2] * x.z() + c[3]) / w,
          (c[4] * x.x() + c[5] * x.y() + c[6] * x.z() + c[7]) / w};
}

std::vector<DltCoefficients> ReadDltFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw MakeError(path.string(), ": cannot open DLT file");
  std::vector<std::vector<double>> rows;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    int col = 0;
    while (std::getline(ss, cell, ',')) {
      ++col;
      const auto b = cell.find_first_not_of(" \t"), e = cell.find_last_not_of(" \t");
      const std::string s = b == std::string::npos ? "" : cell.substr(b, e - b + 1);
      size_t used = 0;
      double v = 0;
      try {
        v = std::stod(s, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (s.empty() || used != s.size() || !std::isfinite(v))
        throw MakeError(path.string(), ": line ", line_no, ", column ", col, ": '", s,
                        "' is not a number (a DLT file holds 11 numeric rows, one column per "
                        "camera)");
      row.push_back(v);
    }
    if (!rows.empty() && row.size() != rows.front().size())
      throw MakeError(path.string(), ": line ", line_no, " has ", row.size(),
                      " columns, the first row has ", rows.front().size(),
                      " (one column per camera)");
    rows.push_back(row);
  }
  if (rows.size() != 11)
    throw MakeError(path.string(), ": a DLT file has 11 rows of coefficients (one column per "
                                   "camera), this one has ",
                    rows.size());
  std::vector<DltCoefficients> cams(rows.front().size());
  for (size_t c = 0; c < cams.size(); ++c)
    for (int r = 0; r < 11; ++r) cams[c][r] = rows[r][c];
  return cams;
}

void WriteDltFile(const std::filesystem::path& path, const std::vector<DltCoefficients>& cams) {
  if (cams.empty()) throw MakeError(path.string(), ": no cameras to write");
  std::ostringstream out;
  out << std::setprecision(17);
  for (int r = 0; r < 11; ++r) {
    for (size_t c = 0; c < cams.size(); ++c) out << (c ? "," : "") << cams[c][r];
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

DltCoefficients FitDlt(const std::vector<Eigen::Vector3d>& pts,
                       const std::vector<Eigen::Vector2d>& img) {
  if (pts.size() != img.size() || pts.size() < 6)
    throw MakeError("DLT fit: needs at least 6 matching 3-D/image points, got ", pts.size());
  // Hartley normalisation, homogeneous SVD, de-normalisation, scale to c12 = 1.
  const size_t n = pts.size();
  Eigen::Vector3d mx = Eigen::Vector3d::Zero();
  Eigen::Vector2d mu = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) mx += pts[i], mu += img[i];
  mx /= n;
  mu /= n;
  double sx = 0, su = 0;
  for (size_t i = 0; i < n; ++i) sx += (pts[i] - mx).norm(), su += (img[i] - mu).norm();
  sx = std::sqrt(3.0) / (sx / n);
  su = std::sqrt(2.0) / (su / n);
  Eigen::Matrix4d tx = Eigen::Matrix4d::Identity();
  tx.topLeftCorner<3, 3>() *= sx;
  tx.topRightCorner<3, 1>() = -sx * mx;
  Eigen::Matrix3d tu = Eigen::Matrix3d::Identity();
  tu.topLeftCorner<2, 2>() *= su;
  tu.topRightCorner<2, 1>() = -su * mu;
  Eigen::MatrixXd a(2 * n, 12);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector4d x = tx * pts[i].homogeneous();
    const Eigen::Vector2d u = (tu * img[i].homogeneous()).head<2>();
    a.row(2 * i) << x.transpose(), Eigen::RowVector4d::Zero(), -u.x() * x.transpose();
    a.row(2 * i + 1) << Eigen::RowVector4d::Zero(), x.transpose(), -u.y() * x.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << h.segment<4>(0).transpose(), h.segment<4>(4).transpose(), h.segment<4>(8).transpose();
  Eigen::Matrix<double, 3, 4> p = tu.inverse() * pn * tx;
  if (std::abs(p(2, 3)) < 1e-300)
    throw Error("DLT fit: the world origin lies in the camera's principal plane (c12 = 0)");
  p /= p(2, 3);
  DltCoefficients c;
  for (int k = 0; k < 4; ++k) c[k] = p(0, k), c[4 + k] = p(1, k);
  for (int k = 0; k < 3; ++k) c[8 + k] = p(2, k);
  return c;
}

DltCoefficients FitDlt(const Camera& camera, const DltFitOptions& o, double* rms_px) {
  const int n = std::max(2, o.samples_per_axis);
  double half = o.half_extent_mm;
  if (!(half > 0)) {
    // Half the smaller field dimension at the depth of the centre.
    const double depth = camera.Depth(o.center_W);
    half = 0.5 * std::min(camera.width, camera.height) * depth /
           std::max(camera.intrinsics[kFx], camera.intrinsics[kFy]);
  }
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector2d> img;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d x = o.center_W + half * Eigen::Vector3d(-1 + 2.0 * i / (n - 1),
                                                                       -1 + 2.0 * j / (n - 1),
                                                                       -1 + 2.0 * k / (n - 1));
        if (camera.Depth(x) <= 0) continue;
        pts.push_back(x);
        img.push_back(OpenCvToDltPixel(camera.Project(x), camera.height, o.origin));
      }
  const DltCoefficients c = FitDlt(pts, img);
  if (rms_px) {
    double ss = 0;
    for (size_t i = 0; i < pts.size(); ++i) ss += (DltProject(c, pts[i]) - img[i]).squaredNorm();
    *rms_px = std::sqrt(ss / pts.size());
  }
  return c;
}

Camera CameraFromDlt(const std::string& name, int width, int height, const DltCoefficients& c,
                     DltImageOrigin origin) {
  Eigen::Matrix<double, 3, 4> p = CvToDltMatrix(height, origin).inverse() * ToMatrix(c);
  Eigen::Matrix3d m = p.leftCols<3>();
  const double det = m.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-12 * std::pow(m.norm(), 3))
    throw MakeError("DLT camera '", name, "': the coefficients' 3x3 part is singular (not a camera)");
  if (det < 0) p = -p, m = -m;
  // RQ decomposition m = K R via QR of the row-reversed transpose.
  Eigen::Matrix3d flip;
  flip << 0, 0, 1, 0, 1, 0, 1, 0, 0;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr((flip * m).transpose());
  Eigen::Matrix3d q = qr.householderQ();
  Eigen::Matrix3d r = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d k = flip * r.transpose() * flip;
  Eigen::Matrix3d rot = flip * q.transpose();
  for (int i = 0; i < 3; ++i)
    if (k(i, i) < 0) {
      k.col(i) *= -1;
      rot.row(i) *= -1;
    }
  if (rot.determinant() < 0)
    throw MakeError("DLT camera '", name, "': decomposition gave an improper rotation");
  const Eigen::Vector3d t = k.inverse() * p.col(3);
  const double s = k(2, 2);
  k /= s;
  Camera cam = Camera::Pinhole(name, width, height, k(0, 0), k(0, 2), k(1, 2),
                               Rigid3d(Eigen::Quaterniond(rot).normalized(), t));
  cam.intrinsics[kFy] = k(1, 1);
  return cam;
}

}  // namespace wingbeat
