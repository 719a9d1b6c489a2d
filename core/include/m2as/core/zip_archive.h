// The container check of every LibTorch file m2as reads (data sets, checkpoints;
// docs/design.md#reliability). LibTorch's zip reader trusts the offsets and sizes a file claims:
// a truncated file made it read past the end of the buffer, and a flipped bit in a size claimed
// exabytes. Its CRC checks are compiled out, so a flipped bit in a tensor's data goes unseen.
// This walks the zip structure that LibTorch writes (stored entries, deflated code files of
// TorchScript archives, zip64 end records) and checks every offset, size and CRC-32 against the
// bytes at hand before LibTorch sees them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace m2as {

/// What check_zip_archive found: the number of entries, the bytes of their data and the largest
/// entry (no tensor storage read from the file can be larger).
struct ZipSummary {
  uint64_t entries = 0;
  uint64_t data_bytes = 0;
  uint64_t largest_entry = 0;
  /// Each entry's name, where its data starts, its stored size and its method (0 stored, 8 deflated).
  struct Entry {
    std::string name;
    uint64_t offset = 0, size = 0;
    uint16_t method = 0;
  };
  std::vector<Entry> list;
};

/// Throws m2as::Error "`where`: <what is wrong> (<size> bytes)" unless `data` is a complete zip
/// archive whose entries are stored or deflated (what LibTorch writes), lie inside the file
/// before the central directory, inflate to the size they claim, and match their CRC-32.
ZipSummary check_zip_archive(const char* data, size_t size, const std::string& where);

}  // namespace m2as
