// Tests of core/src/atomic_file.cpp, the one way m2as writes an output (docs/design.md#interfaces):
// write_file_atomic replaces the file and leaves no temporary one; write_atomically keeps the old
// file and removes its temporary file when the writer fails, with a message that names the path.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "test_util.h"

namespace fs = std::filesystem;
using namespace m2as;
using m2as::testing::error_of;
using m2as::testing::read_text;
using m2as::testing::TempDir;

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

namespace {

/// The names in `dir`, sorted.
std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST(WriteAtomically, TheWriterGetsATemporaryNameBesideThePathWithItsExtension) {
  TempDir dir;
  const auto path = dir.file("frame.png");
  std::string given;
  write_atomically(path, [&](const std::string& tmp) {
    given = tmp;
    std::ofstream(tmp) << "pixels";
  });
  EXPECT_EQ(read_text(path), "pixels");
  EXPECT_NE(given, path);
  EXPECT_EQ(fs::path(given).parent_path(), fs::path(path).parent_path());
  EXPECT_EQ(fs::path(given).extension(), ".png");  // writers that pick the format by it see the real one
  EXPECT_EQ(entries(dir.path), std::vector<std::string>{"frame.png"});
}

TEST(WriteAtomically, AWriterThatThrowsLeavesTheOldFileAndNoTemporary) {
  TempDir dir;
  const auto path = dir.file("checkpoint.pt");
  write_file_atomic(path, "old");
  // Another exception: wrapped, naming the path and the writer's reason.
  const auto wrapped = error_of([&] {
    write_atomically(path, [](const std::string& tmp) {
      std::ofstream(tmp) << "half a fi";
      throw std::runtime_error("disk on fire");
    });
  });
  EXPECT_NE(wrapped.find(path), std::string::npos) << wrapped;
  EXPECT_NE(wrapped.find("disk on fire"), std::string::npos) << wrapped;
  EXPECT_EQ(read_text(path), "old");
  EXPECT_EQ(entries(dir.path), std::vector<std::string>{"checkpoint.pt"});
  // An m2as::Error keeps its message (the writer has named the path itself).
  const auto kept = error_of([&] {
    write_atomically(path, [&](const std::string& tmp) {
      std::ofstream(tmp) << "half";
      throw Error(path + ": cannot encode the model");
    });
  });
  EXPECT_EQ(kept, path + ": cannot encode the model");
  EXPECT_EQ(read_text(path), "old");
  EXPECT_EQ(entries(dir.path), std::vector<std::string>{"checkpoint.pt"});
}

TEST(WriteAtomically, AWriterThatWritesNothingIsAnErrorNamingThePath) {
  TempDir dir;
  const auto path = dir.file("summary.json");
  write_file_atomic(path, "old");
  const auto msg = error_of([&] { write_atomically(path, [](const std::string&) {}); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_EQ(read_text(path), "old");
  EXPECT_EQ(entries(dir.path), std::vector<std::string>{"summary.json"});
}

TEST(WriteAtomically, ATargetThatCannotBeReplacedKeepsItsPlaceAndNoTemporary) {
  TempDir dir;
  const auto path = dir.file("blocked.csv");
  fs::create_directories(fs::path(path) / "inside");  // a non-empty folder of that name is in the way
  const auto msg = error_of([&] { write_atomically(path, [](const std::string& tmp) { std::ofstream(tmp) << "x"; }); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("cannot replace"), std::string::npos) << msg;
  EXPECT_TRUE(fs::is_directory(fs::path(path) / "inside"));
  EXPECT_EQ(entries(dir.path), std::vector<std::string>{"blocked.csv"});
}
