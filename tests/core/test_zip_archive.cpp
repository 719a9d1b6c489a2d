// Tests of core/src/zip_archive.cpp, the container check of LibTorch files
// (docs/design.md#reliability): archives built byte by byte here (so each field is known) and
// archives written by torch::pickle_save, every truncation and every flipped bit of the data.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <zlib.h>

#include <cstdint>
#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/core/zip_archive.h"
#include "test_util.h"

using m2as::check_zip_archive;
using m2as::testing::error_of;

namespace {

struct Entry {
  std::string name, data;       // data: the bytes in the file (deflated for method 8)
  uint16_t method = 0;          // 0 stored, 8 deflated (TorchScript's code files)
  int64_t claimed_size = -1;    // the size the headers claim (-1: the real one)
  int64_t claimed_offset = -1;  // the local header offset the central directory claims
  bool zip64 = false;           // sizes and offset in a zip64 extra field
  std::string plain;            // method 8: the inflated bytes (CRC and size are theirs)
};

void put(std::string& s, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint32_t crc_of(const std::string& d) {
  return static_cast<uint32_t>(
      ::crc32(::crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(d.data()), static_cast<uInt>(d.size())));
}

// A zip archive as PKWARE's APPNOTE lays it out; `zip64_end` adds the zip64 end record and its
// locator, as torch::save does.
std::string make_zip(const std::vector<Entry>& entries, bool zip64_end = false) {
  std::string out;
  std::vector<uint64_t> offsets;
  for (const auto& e : entries) {
    offsets.push_back(out.size());
    const uint64_t size = e.claimed_size >= 0 ? static_cast<uint64_t>(e.claimed_size) : e.data.size();
    const std::string& plain = e.method == 8 ? e.plain : e.data;
    put(out, 0x04034b50, 4), put(out, 20, 2), put(out, 0, 2), put(out, e.method, 2), put(out, 0, 4);
    put(out, crc_of(plain), 4), put(out, size, 4), put(out, e.method == 8 ? plain.size() : size, 4);
    put(out, e.name.size(), 2), put(out, 0, 2);
    out += e.name + e.data;
  }
  const uint64_t cd_offset = out.size();
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const uint64_t size = e.claimed_size >= 0 ? static_cast<uint64_t>(e.claimed_size) : e.data.size();
    const uint64_t offset = e.claimed_offset >= 0 ? static_cast<uint64_t>(e.claimed_offset) : offsets[i];
    const std::string& plain = e.method == 8 ? e.plain : e.data;
    const uint64_t inflated = e.method == 8 ? plain.size() : size;
    std::string extra;
    if (e.zip64)
      put(extra, 1, 2), put(extra, 24, 2), put(extra, inflated, 8), put(extra, size, 8), put(extra, offset, 8);
    put(out, 0x02014b50, 4), put(out, 45, 2), put(out, 45, 2), put(out, 0, 2), put(out, e.method, 2), put(out, 0, 4);
    put(out, crc_of(plain), 4);
    put(out, e.zip64 ? 0xffffffffu : size, 4), put(out, e.zip64 ? 0xffffffffu : inflated, 4);
    put(out, e.name.size(), 2), put(out, extra.size(), 2), put(out, 0, 2), put(out, 0, 2), put(out, 0, 2);
    put(out, 0, 4), put(out, e.zip64 ? 0xffffffffu : offset, 4);
    out += e.name + extra;
  }
  const uint64_t cd_size = out.size() - cd_offset;
  if (zip64_end) {
    const uint64_t at = out.size();
    put(out, 0x06064b50, 4), put(out, 44, 8), put(out, 45, 2), put(out, 45, 2), put(out, 0, 4), put(out, 0, 4);
    put(out, entries.size(), 8), put(out, entries.size(), 8), put(out, cd_size, 8), put(out, cd_offset, 8);
    put(out, 0x07064b50, 4), put(out, 0, 4), put(out, at, 8), put(out, 1, 4);
  }
  put(out, 0x06054b50, 4), put(out, 0, 2), put(out, 0, 2);
  put(out, zip64_end ? 0xffff : entries.size(), 2), put(out, zip64_end ? 0xffff : entries.size(), 2);
  put(out, zip64_end ? 0xffffffffu : cd_size, 4), put(out, zip64_end ? 0xffffffffu : cd_offset, 4), put(out, 0, 2);
  return out;
}

// Raw deflate (zip method 8) of `plain`.
std::string deflated(const std::string& plain) {
  z_stream z{};
  deflateInit2(&z, 9, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&z, plain.size()), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(plain.data()));
  z.avail_in = static_cast<uInt>(plain.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

std::string error_for(const std::string& bytes) {
  return error_of([&] { check_zip_archive(bytes.data(), bytes.size(), "f.pt"); });
}

std::string pickled_dataset() {
  c10::Dict<std::string, at::Tensor> d;
  d.insert("x", torch::arange(24, torch::kFloat).reshape({6, 4}));
  d.insert("label", torch::arange(6, torch::kLong));
  const auto bytes = torch::pickle_save(c10::IValue(d));
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

TEST(ZipArchive, AcceptsWhatItWasBuiltFromAndCountsEntriesAndBytes) {
  const std::string zip = make_zip({{"a/data.pkl", "hello"}, {"a/data/0", std::string(300, 'x')}});
  const auto summary = check_zip_archive(zip.data(), zip.size(), "f.pt");
  EXPECT_EQ(summary.entries, 2u);
  EXPECT_EQ(summary.data_bytes, 305u);
  EXPECT_EQ(summary.largest_entry, 300u);
  const std::string zip64 = make_zip({{"a/data.pkl", "hello", 0, -1, -1, true}, {"a/v", "3"}}, true);
  EXPECT_EQ(check_zip_archive(zip64.data(), zip64.size(), "f.pt").entries, 2u);
}

TEST(ZipArchive, AcceptsTorchPickleSaveAndCountsItsRecords) {
  const std::string bytes = pickled_dataset();
  const auto summary = check_zip_archive(bytes.data(), bytes.size(), "f.pt");
  EXPECT_EQ(summary.entries, 4u);         // data.pkl, two tensors' storages, version
  EXPECT_GE(summary.largest_entry, 96u);  // 24 floats, or the pickle
  EXPECT_GE(summary.data_bytes, 96u + 48u);
}

TEST(ZipArchive, RefusesEmptyForeignAndShortInputWithTheFileName) {
  EXPECT_NE(error_for("").find("f.pt: the file is empty"), std::string::npos) << error_for("");
  EXPECT_NE(error_for("hello world, not a zip").find("does not start like a zip archive"), std::string::npos);
  EXPECT_NE(error_for("PK\x03\x04xx").find("too short"), std::string::npos) << error_for("PK\x03\x04xx");
}

TEST(ZipArchive, EveryTruncationOfATorchFileIsRefused) {
  const std::string bytes = pickled_dataset();
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut = bytes.substr(0, n);
    const std::string msg = error_for(cut);
    EXPECT_EQ(msg.rfind("f.pt: ", 0), 0u) << "length " << n << ": " << msg;
  }
}

TEST(ZipArchive, EveryFlippedBitInAnEntrysDataFailsItsCrc) {
  const std::string zip = make_zip({{"a/data/0", std::string("\x01\x02\x03\x04\x05\x06\x07\x08", 8)}});
  const size_t start = 30 + std::string("a/data/0").size();
  for (size_t i = start; i < start + 8; ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string flipped = zip;
      flipped[i] = static_cast<char>(flipped[i] ^ (1 << bit));
      EXPECT_NE(error_for(flipped).find("fails its CRC-32 check"), std::string::npos) << i << ":" << bit;
    }
  }
}

TEST(ZipArchive, EveryFlippedBitOfATorchFileIsRefusedOrHarmless) {
  // A flip in a field the reader never uses (a time stamp, a version) may pass; a flip that passes
  // must leave every entry's data where it was, so the summary is unchanged.
  const std::string bytes = pickled_dataset();
  const auto good = check_zip_archive(bytes.data(), bytes.size(), "f.pt");
  int refused = 0;
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string flipped = bytes;
      flipped[i] = static_cast<char>(flipped[i] ^ (1 << bit));
      try {
        const auto s = check_zip_archive(flipped.data(), flipped.size(), "f.pt");
        EXPECT_EQ(s.entries, good.entries) << i << ":" << bit;
        EXPECT_EQ(s.data_bytes, good.data_bytes) << i << ":" << bit;
      } catch (const m2as::Error&) {
        ++refused;
      }
    }
  }
  EXPECT_GT(refused, static_cast<int>(bytes.size()) * 4) << "most flips must be refused";
}

TEST(ZipArchive, SizesAndOffsetsPastTheFileAreRefusedBeforeAnyRead) {
  // A stored size of 2^62 (what a flipped bit in a zip64 field claims) and offsets past the end.
  Entry huge{"a/data/0", "abcd", 0, int64_t{1} << 62, -1, true};
  const std::string big = make_zip({huge}, true);
  EXPECT_NE(error_for(big).find("entry 'a/data/0' claims 4611686018427387904 bytes"), std::string::npos)
      << error_for(big);
  Entry far{"a/data/0", "abcd", 0, -1, 1 << 20};
  EXPECT_NE(error_for(make_zip({far})).find("its header at offset 1048576 is outside the file"), std::string::npos)
      << error_for(make_zip({far}));
  std::string bad_cd = make_zip({{"a", "b"}});
  bad_cd[bad_cd.size() - 6] = '\x7f';  // the central directory's offset, far past the end
  EXPECT_NE(error_for(bad_cd).find("central directory"), std::string::npos) << error_for(bad_cd);
}

TEST(ZipArchive, DeflatedEntriesAreInflatedAndCheckedOtherMethodsRefused) {
  // TorchScript archives deflate their code files: accepted when they inflate to the size and CRC
  // they claim; a flipped bit, a size that deflate cannot give, or another method is refused.
  const std::string plain(5000, 'c');
  Entry code{"a/code/m.py", deflated(plain), 8};
  code.plain = plain;
  const std::string zip = make_zip({code});
  EXPECT_EQ(check_zip_archive(zip.data(), zip.size(), "f.pt").data_bytes, 5000u);
  Entry flipped = code;
  flipped.data[flipped.data.size() / 2] ^= 0x04;
  EXPECT_NE(error_for(make_zip({flipped})).find("fails its CRC-32 check"), std::string::npos)
      << error_for(make_zip({flipped}));
  Entry bomb = code;
  bomb.plain = std::string(10000000, 'c');  // claims 10^7 bytes from a few dozen
  bomb.data = code.data;
  EXPECT_NE(error_for(make_zip({bomb})).find("more than deflate can give"), std::string::npos)
      << error_for(make_zip({bomb}));
  Entry bzip{"a/data/0", "abcd", 12};
  bzip.plain = "abcd";
  EXPECT_NE(error_for(make_zip({bzip})).find("uses compression method 12"), std::string::npos)
      << error_for(make_zip({bzip}));
}

TEST(ZipArchive, WhatLibTorchsReaderWouldReadOtherwiseIsRefused) {
  // Found by fuzz_dataset: LibTorch's zip reader (miniz) finds names in any case, reads a folder
  // entry as empty, refuses a strongly encrypted entry only after opening the archive (and leaks
  // it), and takes the last end signature whatever its comment length says.
  const std::string good = make_zip({{"a/data/0", "abcd"}, {"a/version", "3\n"}});
  ASSERT_NO_THROW(check_zip_archive(good.data(), good.size(), "f.pt"));
  const size_t cd = good.find("PK\x01\x02");
  const size_t second_cd = good.find("PK\x01\x02", cd + 1);
  ASSERT_NE(second_cd, std::string::npos);

  EXPECT_NE(error_for(make_zip({{"a/data/0", "abcd"}, {"a/DATA/0", "efgh"}}))
                .find("two entries are named 'a/DATA/0' (LibTorch's names ignore case)"),
            std::string::npos);
  EXPECT_NE(error_for(make_zip({{"a/data/0", "abcd"}, {"a/data/0", "efgh"}})).find("two entries are named"),
            std::string::npos);
  EXPECT_NE(error_for(make_zip({{"a/", ""}, {"a/version", "3\n"}})).find("entry 'a/' is a folder entry"),
            std::string::npos);
  EXPECT_NE(error_for(make_zip({{std::string("a/ver\0x", 7), "3\n"}})).find("entry 1's name holds a NUL byte"),
            std::string::npos);

  // General purpose flags: encrypted, patch data, strong encryption, masked directory.
  for (const uint16_t flag : {0x1, 0x20, 0x40, 0x2000}) {
    std::string flagged = good;
    flagged[second_cd + 8] = static_cast<char>(flag & 0xff);
    flagged[second_cd + 9] = static_cast<char>(flag >> 8);
    EXPECT_NE(error_for(flagged).find(fmt::format("entry 'a/version' is encrypted or a patch (flags 0x{:04x})", flag)),
              std::string::npos)
        << error_for(flagged);
  }
  std::string descriptor = good;  // 0x8 and 0x800 (data descriptor, UTF-8), which LibTorch sets, pass
  descriptor[second_cd + 8] = 0x08;
  descriptor[second_cd + 9] = 0x08;
  EXPECT_NO_THROW(check_zip_archive(descriptor.data(), descriptor.size(), "f.pt"));
  std::string folder = good;
  folder[second_cd + 38] = 0x10;  // external attributes: the DOS folder bit
  EXPECT_NE(error_for(folder).find("entry 'a/version' is a folder entry"), std::string::npos) << error_for(folder);

  // A second end record inside the first one's comment: miniz reads the second.
  std::string commented = good;
  commented[commented.size() - 2] = 26;                               // a 26-byte comment ...
  commented += std::string("PK\x05\x06", 4) + std::string(22, '\0');  // ... holding an end signature
  EXPECT_NE(error_for(commented).find("claims a 0-byte comment, but 4 bytes follow it"), std::string::npos)
      << error_for(commented);
}
