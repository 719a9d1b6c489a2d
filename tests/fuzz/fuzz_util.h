// Shared by the libFuzzer harnesses (docs/design.md#reliability): the loaders take paths, so a
// harness writes the fuzzer's bytes into a private folder and hands over the path, as a user
// would. An m2as::Error (or any std::exception) is the loader doing its job; a crash, a
// sanitizer report, a leak or a hang is a finding.
#pragma once

#include <torch/torch.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "zip_util.h"

namespace m2as::fuzz {

/// A folder of this process's own, made once (removed at exit). Never destroyed itself, so that
/// the exit handler that removes it still has its name.
inline const std::string& scratch_folder() {
  static const std::string* folder = [] {
    std::string pattern = (std::filesystem::temp_directory_path() / "m2as-fuzz-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    auto* name = new std::string(pattern);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(*folder, ec);
    });
    torch::set_num_threads(1);
    return name;
  }();
  return *folder;
}

/// Writes `size` bytes to `name` in the scratch folder and returns its path.
inline std::string write_input(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = scratch_folder() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) std::abort();
  return path;
}

/// Runs `load` on `path` holding the input, then (when the repair changes it) on the input with
/// its zip CRCs repaired.
template <class Load>
void with_and_without_crc_repair(const std::string& name, const uint8_t* data, size_t size, Load load) {
  const std::string raw(reinterpret_cast<const char*>(data), size);
  const std::string path = write_input(name, data, size);
  load(path);
  const std::string repaired = m2as::testing::repair_zip_crcs(raw);
  if (repaired != raw) {
    write_input(name, reinterpret_cast<const uint8_t*>(repaired.data()), repaired.size());
    load(path);
  }
}

}  // namespace m2as::fuzz
