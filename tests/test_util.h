// Small helpers shared by the test files: temporary folders, a file's text, the message of an
// m2as::Error, and where the ROS maps are.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "m2as/core/error.h"

namespace m2as::testing {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// An empty folder <tmp>/m2as_test_<name>_<pid> (removed first if it exists), left in place.
inline std::filesystem::path fresh_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("m2as_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// A fresh, empty folder named after the running test, removed with everything in it at scope end.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::string test = info ? std::string(info->test_suite_name()) + "_" + info->name() : "setup";
    path = std::filesystem::temp_directory_path() /
           ("m2as_test_" + std::to_string(::getpid()) + "_" + test + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// The path of `name` in the folder.
  std::string file(const std::string& name) const { return (path / name).string(); }
  /// Writes `text` to `name` in the folder; returns its path.
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return file(name);
  }
};

/// The whole file as bytes ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The message of the m2as::Error that f throws; a marker when it throws nothing or another
/// exception (so that a check for a part of the message fails).
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("(not an m2as::Error: ") + e.what() + ")";
  }
  return "(no error)";
}

/// Debian's Python with its LibTorch (python3-torch) for the interoperability tests.
inline const char* kPython = "/usr/bin/python3";

/// The first lines of such a test's Python script: without python3-torch it prints "no torch" and
/// exits 0, and the test skips (one Python start instead of a probe and the script).
inline const char* kPythonTorchPrelude =
    "import sys\n"
    "try:\n"
    "    import torch\n"
    "except ImportError:\n"
    "    print('no torch')\n"
    "    sys.exit(0)\n";

/// Runs `body` (after kPythonTorchPrelude) as dir/check.py with `args`, and returns what it
/// printed (stdout and stderr); a failed exit adds a test failure. "no torch\n" means: skip.
inline std::string run_python_check(const std::filesystem::path& dir, const std::string& body,
                                    const std::vector<std::string>& args) {
  const auto script = dir / "check.py", out = dir / "out.txt";
  std::ofstream(script) << kPythonTorchPrelude << body;
  std::string cmd = std::string(kPython) + " " + script.string();
  for (const auto& a : args) cmd += " " + a;
  cmd += " > " + out.string() + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << read_text(out);
  return read_text(out);
}

/// configs/env.yaml of the source tree.
inline std::string env_config_path() { return std::string(M2AS_SOURCE_DIR) + "/configs/env.yaml"; }

/// The ROS maps of the source tree's maps/ folder (maps/NOTICE.md).
inline std::filesystem::path maps_dir() { return std::filesystem::path(M2AS_SOURCE_DIR) / "maps"; }

}  // namespace m2as::testing
