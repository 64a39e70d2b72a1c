#include "core/image_file.h"

#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

void WriteImageFile(const std::filesystem::path& path, const cv::Mat& image,
                    const std::vector<int>& params) {
  std::vector<unsigned char> bytes;
  bool encoded = false;
  try {
    encoded = cv::imencode(path.extension().string(), image, bytes, params);
  } catch (const cv::Exception& e) {
    throw MakeError(path.string(), ": cannot encode the image (", e.what(), ")");
  }
  if (!encoded) throw MakeError(path.string(), ": cannot encode the image");
  WriteTextFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace wingbeat
