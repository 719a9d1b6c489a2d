// Tests of trainers/run/src/progress.cpp: durations and progress lines (docs/design.md#interfaces).
#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <string>

#include "m2as/trainers/run/progress.h"
#include "test_util.h"

using namespace m2as::trainers;
using m2as::testing::kNaN;

TEST(FormatDuration, HoursMinutesSeconds) {
  EXPECT_EQ(format_duration(0), "0:00:00");
  EXPECT_EQ(format_duration(59.4), "0:00:59");
  EXPECT_EQ(format_duration(61), "0:01:01");
  EXPECT_EQ(format_duration(3661), "1:01:01");
  EXPECT_EQ(format_duration(100 * 3600 + 5), "100:00:05");
  EXPECT_EQ(format_duration(-3), "0:00:00");
  EXPECT_EQ(format_duration(kNaN), "-:--:--");
}

TEST(Progress, PrintsOneLinePerUpdate) {
  Progress progress("pretrain", 3, "epoch");
  ::testing::internal::CaptureStderr();
  progress.update(1, 1000, {{"loss", 1.23456}, {"test", 0.5}});
  const std::string first = ::testing::internal::GetCapturedStderr();
  ::testing::internal::CaptureStderr();
  progress.update(2, 2000, {});
  const std::string second = ::testing::internal::GetCapturedStderr();
  ::testing::internal::CaptureStderr();
  progress.update(3, 2000, {});
  const std::string third = ::testing::internal::GetCapturedStderr();

  EXPECT_EQ(first.rfind("pretrain  epoch 1/3  loss 1.2346  test 0.5000  ", 0), 0u) << first;
  EXPECT_NE(first.find(" items/s  elapsed 0:00:00  eta -\n"), std::string::npos) << first;
  EXPECT_EQ(second.rfind("pretrain  epoch 2/3  ", 0), 0u) << second;
  EXPECT_TRUE(std::regex_search(second, std::regex("elapsed 0:00:00  eta 0:00:0[0-9]\n$"))) << second;
  EXPECT_NE(third.find("  eta 0:00:00\n"), std::string::npos) << third;
  for (const auto& line : {first, second, third}) {
    EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << line;
    EXPECT_EQ(line.find('\r'), std::string::npos) << line;
  }
  EXPECT_GE(progress.elapsed_seconds(), 0.0);
}

TEST(Progress, RateUsesKAndMSuffixes) {
  Progress progress("rl", 10, "step");
  ::testing::internal::CaptureStderr();
  progress.update(1, 1000000000, {});  // surely > 1M items/s
  const std::string line = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(std::regex_search(line, std::regex(" [0-9.]+M items/s "))) << line;
}
