#include "core/json_io.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/output_files.h"

namespace wingbeat {

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw MakeError(path.string(), ": cannot open file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  try {
    return nlohmann::json::parse(buffer.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw MakeError(path.string(), ": not valid JSON (", e.what(), ")");
  }
}

void WriteTextFileAtomically(const std::filesystem::path& path, const std::string& text) {
  CheckOutputFile(path, /*force=*/true);  // never replaces a device, folder or pipe
  const std::filesystem::path tmp = TemporaryBeside(path);
  std::FILE* out = std::fopen(tmp.c_str(), "wb");
  if (!out) throw MakeError(path.string(), ": cannot write file (", std::strerror(errno), ")");
  const bool wrote = std::fwrite(text.data(), 1, text.size(), out) == text.size() &&
                     std::fflush(out) == 0;
  const int write_errno = errno;
  const bool closed = std::fclose(out) == 0;
  if (!wrote || !closed) {
    const int e = wrote ? errno : write_errno;
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw MakeError(path.string(), ": write failed (", std::strerror(e), "); the file is unchanged");
  }
  ReplaceWithTemporary(tmp, path);
}

void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j) {
  WriteTextFileAtomically(path, j.dump(2) + "\n");
}

const nlohmann::json& RequireField(const nlohmann::json& j, const std::string& key,
                                   const std::string& origin) {
  if (!j.is_object()) throw MakeError(origin, ": expected an object holding '", key, "'");
  auto it = j.find(key);
  if (it == j.end()) throw MakeError(origin, ": missing field '", key, "'");
  return *it;
}

static double AsFiniteNumber(const nlohmann::json& v, const std::string& what) {
  if (!v.is_number()) throw MakeError(what, ": expected a number, got ", v.dump());
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw MakeError(what, ": not a finite number");
  return x;
}

double RequireNumber(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  return AsFiniteNumber(RequireField(j, key, origin), origin + ": field '" + key + "'");
}

double NumberOr(const nlohmann::json& j, const std::string& key, double fallback,
                const std::string& origin) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return fallback;
  return RequireNumber(j, key, origin);
}

std::string RequireString(const nlohmann::json& j, const std::string& key,
                          const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (!v.is_string()) throw MakeError(origin, ": field '", key, "' must be a string");
  return v.get<std::string>();
}

Eigen::VectorXd RequireVector(const nlohmann::json& j, const std::string& key, int size,
                              const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (!v.is_array() || static_cast<int>(v.size()) != size)
    throw MakeError(origin, ": field '", key, "' must be an array of ", size, " numbers");
  Eigen::VectorXd out(size);
  for (int i = 0; i < size; ++i)
    out(i) = AsFiniteNumber(v[i], origin + ": field '" + key + "[" + std::to_string(i) + "]'");
  return out;
}

Eigen::Vector3d RequireVector3(const nlohmann::json& j, const std::string& key,
                               const std::string& origin) {
  return RequireVector(j, key, 3, origin);
}

Eigen::Quaterniond RequireQuaternion(const nlohmann::json& j, const std::string& key,
                                     const std::string& origin) {
  const Eigen::VectorXd v = RequireVector(j, key, 4, origin);
  Eigen::Quaterniond q(v(0), v(1), v(2), v(3));
  if (std::abs(q.norm() - 1.0) > 1e-3)
    throw MakeError(origin, ": field '", key, "' is not a unit quaternion [w, x, y, z]");
  return q.normalized();
}

nlohmann::json Vec3ToJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
nlohmann::json ToJsonWxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

std::filesystem::path ResolveRelative(const std::filesystem::path& base_file,
                                      const std::string& relative) {
  const std::filesystem::path p(relative);
  if (p.is_absolute()) return p;
  return base_file.parent_path() / p;
}

}  // namespace wingbeat
