#pragma once
// JSON helpers shared by every file format: reading files with errors that name the file, and
// field access with errors that name the field.

#include <filesystem>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace wingbeat {

nlohmann::json ReadJsonFile(const std::filesystem::path& path);
// Writes atomically (temporary file, then rename) so a crash never leaves half a file.
void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j);
// `text` is written byte for byte (any binary content too).
void WriteTextFileAtomically(const std::filesystem::path& path, const std::string& text);

// `origin` is the file (or file:field path) used in error messages.
const nlohmann::json& RequireField(const nlohmann::json& j, const std::string& key,
                                   const std::string& origin);
double RequireNumber(const nlohmann::json& j, const std::string& key, const std::string& origin);
double NumberOr(const nlohmann::json& j, const std::string& key, double fallback,
                const std::string& origin);
std::string RequireString(const nlohmann::json& j, const std::string& key,
                          const std::string& origin);
Eigen::VectorXd RequireVector(const nlohmann::json& j, const std::string& key, int size,
                              const std::string& origin);
Eigen::Vector3d RequireVector3(const nlohmann::json& j, const std::string& key,
                               const std::string& origin);
// Quaternion stored as [w, x, y, z]; normalised on read, error if its norm is far from 1.
Eigen::Quaterniond RequireQuaternion(const nlohmann::json& j, const std::string& key,
                                     const std::string& origin);

nlohmann::json Vec3ToJson(const Eigen::Vector3d& v);
nlohmann::json ToJsonWxyz(const Eigen::Quaterniond& q);

// A path in a manifest is relative to the folder of the file that names it.
std::filesystem::path ResolveRelative(const std::filesystem::path& base_file,
                                      const std::string& relative);

}  // namespace wingbeat
