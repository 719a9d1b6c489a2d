// Tests of trainers/plot/src/plot.cpp, the PNG plots of a run folder: class colours, scatter panels and line
// plots drawn where their points are, edge cases that must not crash, errors naming the path.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/trainers/plot/plot.h"
#include "test_util.h"

using namespace m2as;
using namespace m2as::trainers;
using m2as::testing::error_of;
using m2as::testing::kInf;
using m2as::testing::kNaN;
using m2as::testing::TempDir;

namespace {

cv::Vec3b bgr_of(int64_t label) {
  const auto c = class_colour(label);
  return cv::Vec3b(c[2], c[1], c[0]);
}

// Number of pixels of exactly `colour` in the rectangle [x0, x1) x [y0, y1).
int count_colour(const cv::Mat& img, cv::Vec3b colour, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(img.rows, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.cols, x1); ++x) n += img.at<cv::Vec3b>(y, x) == colour;
  return n;
}

int count_non_white(const cv::Mat& img) {
  return img.cols * img.rows - count_colour(img, cv::Vec3b(255, 255, 255), 0, 0, img.cols, img.rows);
}

}  // namespace

TEST(Plot, ClassColoursAreDistinctAndCycle) {
  for (int64_t a = 0; a < 10; ++a)
    for (int64_t b = a + 1; b < 10; ++b) EXPECT_NE(class_colour(a), class_colour(b));
  EXPECT_EQ(class_colour(12), class_colour(0));
  EXPECT_EQ(class_colour(-1), class_colour(11));
}

TEST(Plot, ScatterDrawsPointsInClassColours) {
  TempDir dir;
  const auto path = dir.file("latent.png");
  std::vector<ScatterPanel> panels;
  panels.push_back(
      {"subset {a}", torch::tensor({0.f, 0.f, 1.f, 1.f}).view({2, 2}), torch::tensor({int64_t{0}, int64_t{1}})});
  panels.push_back({"subset {a, b}", torch::tensor({0.5f, 0.5f}).view({1, 2}), torch::tensor({int64_t{2}})});
  panels.push_back({"subset {b}", torch::tensor({0.25f, 0.75f}).view({1, 2}), torch::tensor({int64_t{3}})});
  plot_scatter_panels(panels, path, 200);

  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 2 * 200);  // 3 panels: 2 x 2 grid
  EXPECT_GT(img.rows, 2 * 200);  // + legend
  EXPECT_LT(img.rows, 2 * 200 + 80);
  EXPECT_GT(count_non_white(img), 1000);
  // (0, 0) lower left and (1, 1) upper right of panel 0; (0.5, 0.5) in the middle of panel 1.
  EXPECT_GT(count_colour(img, bgr_of(0), 0, 100, 100, 200), 4);
  EXPECT_EQ(count_colour(img, bgr_of(0), 100, 0, 200, 100), 0);
  EXPECT_GT(count_colour(img, bgr_of(1), 100, 0, 200, 100), 4);
  EXPECT_GT(count_colour(img, bgr_of(2), 200 + 80, 70, 200 + 150, 140), 4);
  EXPECT_EQ(count_colour(img, bgr_of(2), 0, 0, 200, 200), 0);
  EXPECT_GT(count_colour(img, bgr_of(3), 0, 200, 200, 400), 4);
  // The legend (below the grid) shows every class present, and no other.
  for (int64_t c = 0; c < 4; ++c) EXPECT_GT(count_colour(img, bgr_of(c), 0, 400, img.cols, img.rows), 4) << c;
  EXPECT_EQ(count_colour(img, bgr_of(4), 0, 0, img.cols, img.rows), 0);
}

TEST(Plot, ScatterEdgeCasesDoNotCrash) {
  TempDir dir;
  const auto nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<ScatterPanel> panels;
  panels.push_back({"constant", torch::full({5, 2}, 3.f), torch::zeros({5}, torch::kInt64)});
  panels.push_back({"single", torch::tensor({1.f, -1.f}).view({1, 2}), torch::tensor({int64_t{7}})});
  panels.push_back({"nan", torch::tensor({nan, 0.f, 1.f, nan}).view({2, 2}), torch::tensor({int64_t{1}, int64_t{2}})});
  panels.push_back({"empty", torch::zeros({0, 2}), torch::zeros({0}, torch::kInt64)});
  panels.push_back({"a title far too long to fit in a panel of this size, so it is shortened",
                    torch::randn({300, 2}) * 1e6, torch::randint(0, 30, {300})});
  for (size_t k = 0; k < panels.size(); ++k) {
    const auto path = dir.file("one_" + std::to_string(k) + ".png");
    plot_scatter_panels({panels[k]}, path, 150);
    const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << k;
    EXPECT_EQ(img.cols, 150) << k;
  }
  plot_scatter_panels(panels, dir.file("all.png"));
  plot_scatter_panels({}, dir.file("none.png"));
  EXPECT_EQ(cv::imread(dir.file("all.png")).cols, 3 * 360);
  EXPECT_FALSE(cv::imread(dir.file("none.png")).empty());
  // The NaN points are skipped: no class 1 or 2 point in the "nan" panel, but no crash.
  const cv::Mat nan_img = cv::imread(dir.file("one_2.png"), cv::IMREAD_COLOR);
  EXPECT_EQ(count_colour(nan_img, bgr_of(1), 0, 0, 150, 150), 0);
}

TEST(Plot, ScatterBadShapesThrow) {
  TempDir dir;
  const auto path = dir.file("bad.png");
  const auto msg = error_of([&] {
    plot_scatter_panels({{"p", torch::zeros({4, 3}), torch::zeros({4}, torch::kInt64)}}, path);
  });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("[4, 3]"), std::string::npos) << msg;
  EXPECT_THROW(plot_scatter_panels({{"p", torch::zeros({4, 2}), torch::zeros({3}, torch::kInt64)}}, path), m2as::Error);
}

TEST(Plot, LinesDrawSeriesInTheirColours) {
  TempDir dir;
  const auto path = dir.file("loss.png");
  Series train{"train", {}, {}}, test{"test", {}, {}};
  for (int e = 1; e <= 30; ++e) {
    train.x.push_back(e);
    train.y.push_back(2.0 / e);
    test.x.push_back(e);
    test.y.push_back(e == 10 ? kNaN : 2.2 / e + 0.05);
  }
  plot_lines({train, test}, "pretraining loss", "epoch", path, 640, 400);
  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 400);
  EXPECT_GT(count_non_white(img), 2000);
  EXPECT_GT(count_colour(img, bgr_of(0), 0, 0, 640, 400), 100);
  EXPECT_GT(count_colour(img, bgr_of(1), 0, 0, 640, 400), 100);
  EXPECT_EQ(count_colour(img, bgr_of(2), 0, 0, 640, 400), 0);
  // y = 2/x starts high at the left: series 0 in the upper left quarter.
  EXPECT_GT(count_colour(img, bgr_of(0), 0, 0, 200, 150), 4);
}

TEST(Plot, LinesEdgeCasesDoNotCrash) {
  TempDir dir;
  const std::vector<std::vector<Series>> cases = {{},
                                                  {{"empty", {}, {}}},
                                                  {{"single", {3}, {0.25}}},
                                                  {{"constant", {0, 1, 2}, {5, 5, 5}}, {"same x", {1, 1}, {0, 1}}},
                                                  {{"all nan", {0, 1}, {kNaN, kNaN}}, {"inf", {kInf, 1}, {1, 2}}},
                                                  {{"huge", {0, 1e12}, {-1e30, 1e30}}}};
  for (size_t k = 0; k < cases.size(); ++k) {
    const auto path = dir.file("case_" + std::to_string(k) + ".png");
    plot_lines(cases[k], "case", "x", path, 320, 200);
    const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << k;
    EXPECT_EQ(img.cols, 320) << k;
    EXPECT_EQ(img.rows, 200) << k;
  }
  // The single point is drawn (as a marker) and its legend entry too.
  const cv::Mat single = cv::imread(dir.file("case_2.png"), cv::IMREAD_COLOR);
  EXPECT_GT(count_colour(single, bgr_of(0), 0, 0, 320, 200), 10);
}

TEST(Plot, LinesMismatchedSeriesThrows) {
  TempDir dir;
  const auto msg = error_of([&] { plot_lines({{"bad", {1, 2, 3}, {1}}}, "t", "x", dir.file("x.png")); });
  EXPECT_NE(msg.find("'bad'"), std::string::npos) << msg;
}

TEST(Plot, MissingFolderErrorNamesThePath) {
  TempDir dir;
  const auto path = dir.file("no_such_folder/plot.png");
  auto msg = error_of([&] { plot_lines({{"a", {0, 1}, {0, 1}}}, "t", "x", path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  msg = error_of([&] { plot_scatter_panels({{"p", torch::zeros({1, 2}), torch::zeros({1}, torch::kInt64)}}, path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
}

// Ticks fall on 1, 2 or 5 x 10^n, cover the range, and number about `target`; degenerate ranges
// still give at least two ticks.
TEST(Plot, NiceTicksAreRoundAndCoverTheRange) {
  // The step is the smallest 1, 2 or 5 x 10^n at least (hi - lo) / target.
  const auto unit = nice_ticks(0.0, 1.0, 5);  // 1/5 = 0.2
  ASSERT_EQ(unit.size(), 6u);
  for (size_t k = 0; k < unit.size(); ++k) EXPECT_NEAR(unit[k], 0.2 * k, 1e-12);
  const auto t = nice_ticks(7.395, 12.42, 5);  // the old evaluation plot's range: 1.005 -> step 2
  EXPECT_EQ(t, (std::vector<double>{6, 8, 10, 12, 14}));
  const auto big = nice_ticks(0.0, 1.089e4, 5);  // 2178 -> step 5000
  EXPECT_EQ(big, (std::vector<double>{0, 5000, 10000, 15000}));
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{{-3.3, 0.07}, {1e-4, 7e-4}, {-1e6, 5e6}}) {
    const auto ts = nice_ticks(lo, hi, 5);
    ASSERT_GE(ts.size(), 2u) << lo << " " << hi;
    EXPECT_LE(ts.front(), lo);
    EXPECT_GE(ts.back(), hi);
    EXPECT_LE(ts.size(), 12u);
    const double step = ts[1] - ts[0];
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step)));
    EXPECT_TRUE(std::fabs(mantissa - 1) < 1e-9 || std::fabs(mantissa - 2) < 1e-9 || std::fabs(mantissa - 5) < 1e-9)
        << step;
  }
  EXPECT_GE(nice_ticks(3.0, 3.0).size(), 2u);  // a constant
  EXPECT_EQ(nice_ticks(kNaN, 1.0), (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(nice_ticks(5.0, 1.0), nice_ticks(1.0, 5.0));
}

TEST(Plot, TickTextHasTheDecimalsTheStepNeeds) {
  EXPECT_EQ(tick_text(12000, 2000), "12k");
  EXPECT_EQ(tick_text(0.25, 0.05), "0.25");
  EXPECT_EQ(tick_text(0.4, 0.2), "0.4");
  EXPECT_EQ(tick_text(7, 1), "7");
  EXPECT_EQ(tick_text(3e6, 1e6), "3M");
  EXPECT_EQ(tick_text(1e-17, 0.1), "0.0");  // rounding noise of 0 is 0, not -0.0 or 1e-17
  EXPECT_EQ(tick_text(-1e-17, 1), "0");
  EXPECT_EQ(tick_text(500, 100), "500");  // below 10^4 no suffix
}

TEST(Plot, PlotTextSpellsOutSymbolsForAsciiFonts) {
  EXPECT_EQ(plot_text("M²VAE"), "M2VAE");
  EXPECT_EQ(plot_text("accuracy ± sd"), "accuracy +/- sd");
  EXPECT_EQ(plot_text("μ, σ, λ → ·"), "mu, sigma, lambda -> *");
  EXPECT_EQ(plot_text("plain ascii 0-9"), "plain ascii 0-9");
  EXPECT_EQ(plot_text("日"), "?");                   // unknown: one '?' per character, not per byte
  EXPECT_EQ(plot_text(std::string("a\xE2")), "a?");  // truncated UTF-8 at the end
}

// Panels side by side: the image is columns x panel wide and rows x panel (+ title) high, each
// panel draws its own series, and a fixed y range with a band stays inside its frame.
TEST(Plot, LinePanelsDrawEachPanelWhereItBelongs) {
  TempDir dir;
  const auto path = dir.file("evaluation.png");
  LinePanel acc{"accuracy", "accuracy", {{"dqn", {0, 1, 2, 3}, {0.5, 0.6, 0.7, 0.8}, {0.1, 0.1, 0.1, 0.1}}}, 0.0, 1.0};
  LinePanel path_len{"path", "path length (m)", {{"a", {0, 1, 2, 3}, {80, 70, 60, 50}}, {"b", {0, 3}, {90, 90}}}};
  LinePanel empty{"nothing yet", "return", {}};
  plot_line_panels({acc, path_len, empty}, "evaluation", "updates", path, 300, 200, 2);
  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 600);
  EXPECT_EQ(img.rows, 30 + 2 * 200);
  // Series 0 is drawn in both top panels, series 1 only in the right one, nothing in the empty
  // bottom-left panel but axes and text.
  EXPECT_GT(count_colour(img, bgr_of(0), 0, 30, 300, 230), 30);
  EXPECT_GT(count_colour(img, bgr_of(0), 300, 30, 600, 230), 30);
  EXPECT_EQ(count_colour(img, bgr_of(1), 0, 30, 300, 230), 0);
  EXPECT_GT(count_colour(img, bgr_of(1), 300, 30, 600, 230), 30);
  EXPECT_EQ(count_colour(img, bgr_of(0), 0, 230, 300, 430), 0);
  EXPECT_GT(count_non_white(cv::Mat(img, cv::Rect(0, 230, 300, 200))), 200);
  // The bottom-right cell holds no panel: blank.
  EXPECT_EQ(count_non_white(cv::Mat(img, cv::Rect(300, 230, 300, 200))), 0);

  const auto msg = error_of([&] {
    plot_line_panels({{"p", "y", {{"short sd", {0, 1}, {0, 1}, {0.1}}}}}, "t", "x", dir.file("bad.png"));
  });
  EXPECT_NE(msg.find("'short sd'"), std::string::npos) << msg;
  EXPECT_THROW(plot_line_panels({acc}, "t", "x", dir.file("tiny.png"), 10, 10), m2as::Error);
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.png")));
}

// A legend with more names than fit on one line wraps into rows (every series keeps its swatch);
// with point labels there is no legend: a series' colour is only where its points are.
TEST(Plot, LegendWrapsIntoRowsAndPointLabelsReplaceIt) {
  TempDir dir;
  const double kNaN = std::numeric_limits<double>::quiet_NaN();
  LinePanel named{"many names", "y", {}};
  for (int k = 0; k < 6; ++k)  // no finite data: a colour can only come from the legend
    named.series.push_back({"a rather long series name " + std::to_string(k), {0, 1}, {kNaN, kNaN}});
  const auto path = dir.file("legend.png");
  plot_line_panels({named}, "", "x", path, 480, 320, 1);
  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  for (int k = 0; k < 6; ++k) EXPECT_GT(count_colour(img, bgr_of(k), 0, 0, 480, 320), 10) << "series " << k;

  LinePanel points{"points", "accuracy", {{"sweep", {60}, {0.97}}, {"dqn", {50}, {0.95}}}};
  points.point_labels = true;
  const auto labelled = dir.file("points.png");
  plot_line_panels({points}, "", "path", labelled, 480, 320, 1);
  const cv::Mat pts = cv::imread(labelled, cv::IMREAD_COLOR);
  ASSERT_FALSE(pts.empty());
  EXPECT_EQ(count_colour(pts, bgr_of(0), 0, 0, 480, 28), 0);  // nothing where a legend would be
  EXPECT_GT(count_colour(pts, bgr_of(0), 0, 0, 480, 320), 10);
  EXPECT_GT(count_colour(pts, bgr_of(1), 0, 0, 480, 320), 10);
}
