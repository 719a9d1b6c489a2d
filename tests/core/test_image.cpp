// Tests of core/src/image.cpp: write_image writes a PNG that reads back with its size and pixels, leaves
// no temporary file, and names the path when it cannot write.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <string>

#include "m2as/core/error.h"
#include "m2as/core/image.h"
#include "test_util.h"

namespace fs = std::filesystem;
using m2as::testing::error_of;
using m2as::testing::TempDir;

TEST(Image, WritePngIsAtomicAndNamesThePath) {
  TempDir dir;
  // A 500 × 320 BGR image with a filled circle, as the renderer draws them.
  cv::Mat img(320, 500, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::circle(img, {250, 160}, 60, cv::Scalar(40, 90, 200), cv::FILLED);
  const auto path = dir.file("world.png");
  m2as::write_image(img, path);
  const cv::Mat back = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.cols, img.cols);
  EXPECT_EQ(back.rows, img.rows);
  EXPECT_EQ(cv::norm(back, img, cv::NORM_INF), 0.0);  // PNG is lossless
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 1);
  const auto bad = dir.file("no/such/folder/x.png");
  EXPECT_NE(error_of([&] { m2as::write_image(img, bad); }).find(bad), std::string::npos);
}
