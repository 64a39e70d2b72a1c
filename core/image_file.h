#pragma once
// Images written as files: encoded in memory, then written atomically (core/output_files.h),
// so a full disk or a killed process leaves the old image or none, never half of one.

#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

namespace wingbeat {

// Encodes `image` in the format its extension names (".png", ...) with OpenCV's `params`
// (e.g. {cv::IMWRITE_PNG_COMPRESSION, 3}) and writes it through WriteTextFileAtomically.
// Throws wingbeat::Error naming `path` when it cannot be encoded or written.
void WriteImageFile(const std::filesystem::path& path, const cv::Mat& image,
                    const std::vector<int>& params = {});

}  // namespace wingbeat
