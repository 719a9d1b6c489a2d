// Run-folder outputs (docs/design.md#interfaces): atomic files, metrics CSV, JSON summaries, progress lines, PNG
// plots, and `m2as doctor` (docs/design.md#numerics).
#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/doctor.h"
#include "m2as/trainers/plot.h"
#include "m2as/trainers/report.h"

namespace fs = std::filesystem;
using namespace m2as;
using namespace m2as::trainers;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A fresh folder per test, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() /
           ("m2as_test_report_" + std::to_string(getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The message of the m2as::Error `f` throws (fails the test if it throws nothing).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const m2as::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an m2as::Error";
  return "";
}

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

// ---------------------------------------------------------------------------------------------
TEST(WriteFileAtomic, WritesTheTextAndLeavesNoTmp) {
  TempDir dir;
  const auto path = dir.file("summary.json");
  write_file_atomic(path, "first");
  write_file_atomic(path, "second\nline\n");
  EXPECT_EQ(read_text(path), "second\nline\n");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path), fs::directory_iterator()), 1);
}

TEST(WriteFileAtomic, MissingFolderErrorNamesThePath) {
  TempDir dir;
  const auto path = dir.file("no_such_folder/summary.json");
  const auto msg = error_of([&] { write_file_atomic(path, "x"); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

// ---------------------------------------------------------------------------------------------
TEST(Csv, WritesHeaderAndRowsExactly) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  {
    CsvWriter csv(path, {"epoch", "loss", "acc"});
    EXPECT_EQ(csv.columns(), (std::vector<std::string>{"epoch", "loss", "acc"}));
    csv.write_row({{"epoch", 1}, {"loss", 0.5}, {"acc", 0.25}});
    csv.write_row({{"loss", 1.0 / 3.0}, {"epoch", 2}});  // acc missing: empty field
    // Each row is flushed: readable while the writer is still open.
    EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n");
    csv.write_row({{"epoch", 3}, {"loss", 1.25e-7}, {"acc", kNaN}});
  }
  EXPECT_EQ(read_text(path), "epoch,loss,acc\n1,0.5,0.25\n2,0.333333333,\n3,1.25e-07,nan\n");
}

TEST(Csv, WithoutAppendStartsAFreshFile) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 1}, {"reward", -2}});
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 7}});
  EXPECT_EQ(read_text(path), "step,reward\n7,\n");
}

TEST(Csv, AppendKeepsRowsAndHeaderOnce) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 1}, {"reward", 0.125}});
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 2}, {"reward", -3.5}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.125\n2,-3.5\n");
}

TEST(Csv, AppendAfterATruncatedRowStartsANewLine) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  write_file_atomic(path, "step,reward\n1,0.5\n2,0.");  // a run killed mid-row
  CsvWriter(path, {"step", "reward"}, true).write_row({{"step", 3}, {"reward", 1}});
  EXPECT_EQ(read_text(path), "step,reward\n1,0.5\n2,0.\n3,1\n");
}

TEST(Csv, AppendChecksHeader) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter(path, {"step", "reward"}).write_row({{"step", 1}});
  const auto msg = error_of([&] { CsvWriter(path, {"step", "loss"}, true); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'step,loss'"), std::string::npos) << msg;    // expected
  EXPECT_NE(msg.find("'step,reward'"), std::string::npos) << msg;  // found
  EXPECT_EQ(read_text(path), "step,reward\n1,\n");                 // left untouched
}

TEST(Csv, UnknownColumnThrows) {
  TempDir dir;
  const auto path = dir.file("metrics.csv");
  CsvWriter csv(path, {"step", "reward"});
  const auto msg = error_of([&] { csv.write_row({{"step", 1}, {"rewrad", 2}}); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'rewrad'"), std::string::npos) << msg;
  EXPECT_EQ(read_text(path), "step,reward\n");  // nothing half written
}

TEST(Csv, BadColumnNamesThrow) {
  TempDir dir;
  EXPECT_THROW(CsvWriter(dir.file("a.csv"), {}), m2as::Error);
  EXPECT_THROW(CsvWriter(dir.file("b.csv"), {"a,b"}), m2as::Error);
  EXPECT_THROW(CsvWriter(dir.file("c.csv"), {"a", "a"}), m2as::Error);
  const auto missing = dir.file("nope/d.csv");
  const auto msg = error_of([&] { CsvWriter(missing, {"a"}); });
  EXPECT_NE(msg.find(missing), std::string::npos) << msg;
}

// ---------------------------------------------------------------------------------------------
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
  testing::internal::CaptureStderr();
  progress.update(1, 1000, {{"loss", 1.23456}, {"test", 0.5}});
  const std::string first = testing::internal::GetCapturedStderr();
  testing::internal::CaptureStderr();
  progress.update(2, 2000, {});
  const std::string second = testing::internal::GetCapturedStderr();
  testing::internal::CaptureStderr();
  progress.update(3, 2000, {});
  const std::string third = testing::internal::GetCapturedStderr();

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
  testing::internal::CaptureStderr();
  progress.update(1, 1000000000, {});  // surely > 1M items/s
  const std::string line = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(std::regex_search(line, std::regex(" [0-9.]+M items/s "))) << line;
}

// ---------------------------------------------------------------------------------------------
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

// ---------------------------------------------------------------------------------------------
namespace {
const DoctorReport& doctor_report() {
  static const DoctorReport report = run_doctor();
  return report;
}
}  // namespace

TEST(Doctor, ReportsWhatTheProcessRunsOn) {
  const DoctorReport& r = doctor_report();
  EXPECT_TRUE(std::regex_match(r.torch_version, std::regex(R"([0-9]+\.[0-9]+\.[0-9]+.*)"))) << r.torch_version;
  EXPECT_EQ(r.threads, at::get_num_threads());
  ASSERT_FALSE(r.blas_library.empty());
  EXPECT_TRUE(fs::exists(r.blas_library)) << r.blas_library;
  EXPECT_EQ(fs::path(r.blas_library), fs::canonical(r.blas_library));  // the real path
  EXPECT_GT(r.gemm_gflops, 0.0);
  EXPECT_LT(r.gemm_gflops, 1e5);
  // Debian's libblas.so.3 alternatives link decides what LibTorch loads.
  const fs::path system_blas = "/usr/lib/x86_64-linux-gnu/libblas.so.3";
  if (fs::exists(system_blas) && !std::getenv("LD_LIBRARY_PATH") && !std::getenv("LD_PRELOAD")) {
    EXPECT_EQ(r.blas_library, fs::canonical(system_blas).string());
  }
}

TEST(Doctor, KindFollowsThePath) {
  const DoctorReport& r = doctor_report();
  const std::string& p = r.blas_library;
  if (p.find("openblas-openmp") != std::string::npos) {
    EXPECT_EQ(r.blas_kind, "openblas-openmp");
  } else if (p.find("openblas-pthread") != std::string::npos) {
    EXPECT_EQ(r.blas_kind, "openblas-pthread");
  } else if (p.find("/blas/") != std::string::npos) {
    EXPECT_EQ(r.blas_kind, "reference");
  } else {
    EXPECT_TRUE(r.blas_kind == "openblas-openmp" || r.blas_kind == "openblas-pthread" || r.blas_kind == "reference" ||
                r.blas_kind == "unknown")
        << r.blas_kind;
  }
  EXPECT_EQ(r.slow_blas, r.blas_kind != "openblas-openmp");
  const std::string text = format_doctor(r);
  EXPECT_NE(text.find("blas " + p + " (" + r.blas_kind + ")\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("WARNING") != std::string::npos, r.slow_blas) << text;
}

TEST(Doctor, FormatShowsLinesAndWarnsOnSlowBlas) {
  DoctorReport r;
  r.torch_version = "1.13.1";
  r.threads = 2;
  r.blas_library = "/usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3";
  r.blas_kind = "openblas-openmp";
  r.gemm_gflops = 95.34;
  EXPECT_EQ(format_doctor(r),
            "libtorch 1.13.1\n"
            "threads 2 (torch::set_num_threads / --threads)\n"
            "blas /usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3 (openblas-openmp)\n"
            "gemm 95.3 GFLOP/s (float32 1024^3, 2 threads)\n");
  r.blas_library = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3";
  r.blas_kind = "reference";
  r.gemm_gflops = 4.9;
  r.threads = 1;
  r.slow_blas = true;
  const std::string text = format_doctor(r);
  EXPECT_NE(text.find("gemm 4.9 GFLOP/s (float32 1024^3, 1 thread)\n"), std::string::npos);
  EXPECT_NE(text.find("WARNING: "), std::string::npos) << text;
  EXPECT_NE(text.find("apt-get install libopenblas0-openmp; scripts/setup.sh does it"), std::string::npos) << text;
  EXPECT_NE(text.find("~20x slower with the reference BLAS"), std::string::npos) << text;
}
