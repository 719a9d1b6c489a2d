// Image files (PNG and the other formats OpenCV encodes), written atomically like every output.
#pragma once

#include <string>

namespace cv {
class Mat;
}

namespace m2as {

/// Encodes `image` (8-bit BGR or grey) in the format of `path`'s extension (PNG when it has
/// none) and writes it with write_file_atomic. m2as::Error naming the path when it cannot be
/// encoded or written.
void write_image(const cv::Mat& image, const std::string& path);

}  // namespace m2as
