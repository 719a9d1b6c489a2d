// Image files, encoded in memory and written atomically (cv::imwrite writes in place).
#include "m2as/core/image.h"

#include <fmt/format.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"

namespace m2as {

void write_image(const cv::Mat& image, const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  if (ext.empty()) ext = ".png";
  std::vector<uchar> bytes;
  bool ok = false;
  try {
    ok = !image.empty() && cv::imencode(ext, image, bytes);
  } catch (const cv::Exception& e) {
    throw Error(
        fmt::format("{}: cannot encode a {}x{} image as '{}': {}", path, image.cols, image.rows, ext, e.what()));
  }
  if (!ok || bytes.empty())
    throw Error(fmt::format("{}: cannot encode a {}x{} image as '{}'", path, image.cols, image.rows, ext));
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace m2as
