// Tests of data/src/torch_file.cpp (docs/design.md#reliability): LibTorch files read whole and
// checked, and tensors that claim more than their storage holds refused before any operation
// touches them: the three defects a sanitizer probe of the data set path found (a truncated file
// read past the buffer, a label that made the classifier loop over 16.8 M classes, a tensor that
// claimed 2^62 bytes), with the inputs that showed them.
#include <c10/core/CPUAllocator.h>
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "data/dataset_util.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/data/torch_file.h"
#include "test_util.h"
#include "zip_util.h"

namespace fs = std::filesystem;
using m2as::testing::error_of;
using m2as::testing::TempDir;

namespace {

// A stored data set's bytes: x float32 [6, 4], label int64 [6].
std::string stored(int64_t label0 = 0) {
  c10::Dict<std::string, at::Tensor> d;
  d.insert("x", torch::arange(24, torch::kFloat).reshape({6, 4}));
  auto labels = torch::arange(6, torch::kLong);
  labels[0] = label0;
  d.insert("label", labels);
  const auto bytes = torch::pickle_save(c10::IValue(d));
  return std::string(bytes.begin(), bytes.end());
}

std::string write(const TempDir& dir, const std::string& name, const std::string& bytes) {
  std::ofstream(dir.file(name), std::ios::binary) << bytes;
  return dir.file(name);
}

// The first tensor's persistent id in data.pkl, as LibTorch 1.13's pickler writes it:
// ('storage', FloatStorage, '0', 'cpu', K numel), offset K 0, sizes (K rows, K cols).
struct FirstTensor {
  size_t numel = 0, rows = 0;  // offsets of the one-byte values after their 'K' opcodes
};
FirstTensor locate(const std::string& bytes) {
  const std::string cpu(
      "X\x03\x00\x00\x00"
      "cpu",
      8);
  const size_t at = bytes.find(cpu);
  EXPECT_NE(at, std::string::npos);
  FirstTensor t;
  size_t p = at + cpu.size();
  EXPECT_EQ(bytes[p], 'q');  // BINPUT n
  p += 2;
  EXPECT_EQ(bytes[p], 'K');
  t.numel = p + 1;
  p += 2;
  EXPECT_EQ(bytes.substr(p, 2), "tQ");
  p += 2;
  EXPECT_EQ(bytes[p], 'q');
  p += 2;
  EXPECT_EQ(bytes.substr(p, 3), std::string("K\x00(", 3));
  p += 3;
  EXPECT_EQ(bytes[p], 'K');
  t.rows = p + 1;
  return t;
}

// A fuzz finding's input (tests/fuzz/regressions/dataset/NAME) with its zip CRCs repaired, as the
// harness also runs it, written into `dir`; "" when the input is missing.
std::string found_input(const TempDir& dir, const std::string& name) {
  const std::string input =
      m2as::testing::read_text(std::string(M2AS_SOURCE_DIR) + "/tests/fuzz/regressions/dataset/" + name);
  return input.empty() ? "" : write(dir, name + ".pt", m2as::testing::repair_zip_crcs(input));
}

// A stored zip archive of 'archive/data.pkl' holding `pickle` and 'archive/version' (APPNOTE's
// layout, without the data descriptors torch::save adds).
std::string zip_with_pickle(const std::string& pickle) {
  const std::vector<std::pair<std::string, std::string>> entries{{"archive/data.pkl", pickle},
                                                                 {"archive/version", "3\n"}};
  const auto put = [](std::string& s, uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  };
  std::string out, directory;
  for (const auto& [name, data] : entries) {
    const auto crc = static_cast<uint32_t>(
        ::crc32(::crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size())));
    std::string fields;  // version needed .. sizes, shared by both headers
    put(fields, 0, 2), put(fields, 0, 2), put(fields, 0, 4), put(fields, crc, 4);
    put(fields, data.size(), 4), put(fields, data.size(), 4), put(fields, name.size(), 2), put(fields, 0, 2);
    put(directory, 0x02014b50, 4), put(directory, 0, 2), put(directory, 0, 2);
    directory += fields;
    put(directory, 0, 2), put(directory, 0, 2), put(directory, 0, 2), put(directory, 0, 4),
        put(directory, out.size(), 4);
    directory += name;
    put(out, 0x04034b50, 4), put(out, 0, 2);
    out += fields + name + data;
  }
  const uint64_t at = out.size();
  out += directory;
  put(out, 0x06054b50, 4), put(out, 0, 4), put(out, entries.size(), 2), put(out, entries.size(), 2);
  put(out, directory.size(), 4), put(out, at, 4), put(out, 0, 2);
  return out;
}

}  // namespace

TEST(TorchFile, EveryTruncationOfADataSetIsRefusedWithTheFile) {
  // Defect 1: LibTorch's in-memory reader copied 4096 bytes past the end of a truncated file.
  TempDir dir;
  const std::string bytes = stored();
  for (size_t n = 0; n < bytes.size(); n += 7) {
    const std::string path = write(dir, "cut.pt", bytes.substr(0, n));
    const std::string msg = error_of([&] { m2as::data::load_dataset(path); });
    EXPECT_EQ(msg.rfind(path + ": not a readable data set file: ", 0), 0u) << n << ": " << msg;
  }
}

TEST(TorchFile, AFlippedBitInATensorIsCaughtByItsCrc) {
  TempDir dir;
  std::string bytes = stored();
  const size_t at = bytes.find(std::string("\x00\x00\x80\x3f", 4));  // 1.0f, x[0][1]
  ASSERT_NE(at, std::string::npos);
  bytes[at + 3] = static_cast<char>(bytes[at + 3] ^ 0x40);
  const std::string path = write(dir, "flip.pt", bytes);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "fails its CRC-32 check");
}

TEST(TorchFile, AFlippedBitInALabelIsRefusedEvenWithItsCrcRepaired) {
  // Defect 2: label 6 with bit 24 flipped (16 777 222) made pretraining fit 16.8 M classes.
  TempDir dir;
  std::string bytes = stored(6);
  const size_t at = bytes.find(std::string("\x06\0\0\0\0\0\0\0\x01\0\0\0\0\0\0\0", 16));  // labels 6, 1
  ASSERT_NE(at, std::string::npos);
  bytes[at + 3] = '\x01';
  const std::string path = write(dir, "label.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "expected class labels < 65536", "16777222 in row 0");
}

TEST(TorchFile, ATensorClaimingMoreRowsThanItsStorageIsRefused) {
  // Defect 3: sizes in the pickle that the storage does not hold (CRC repaired, as a deliberate
  // edit would): LibTorch 1.13 rebuilds the tensor anyway, and the first operation reads past the
  // storage or asks the allocator for the claimed size.
  TempDir dir;
  std::string bytes = stored();
  const FirstTensor t = locate(bytes);
  ASSERT_EQ(bytes[t.rows], '\x06');
  bytes[t.rows] = '\xc8';  // 200 rows of 4 floats over a storage of 24
  const std::string path = write(dir, "rows.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "tensor ['x']",
                        "claims more elements than its storage of 96 bytes holds");
}

TEST(TorchFile, AStorageClaimingMoreThanTheFileHoldsIsRefused) {
  TempDir dir;
  std::string bytes = stored();
  const FirstTensor t = locate(bytes);
  ASSERT_EQ(bytes[t.numel], '\x18');  // 24 elements
  bytes[t.numel] = '\xff';            // 255 floats: 1020 bytes, more than any entry
  const std::string path = write(dir, "numel.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "tensor ['x'] claims a storage of 1020 bytes");
}

TEST(TorchFile, AStorageClaimingMoreThanItsOwnRecordIsRefused) {
  // Found by fuzz_dataset (AddressSanitizer, a heap overflow in index_select): LibTorch 1.13 gives
  // a storage the size its pickle claims, not the size of the record it read. 26 floats (104
  // bytes) over the 96-byte record of 'x' pass the largest-entry bound (the pickle is larger).
  TempDir dir;
  std::string bytes = stored();
  const FirstTensor t = locate(bytes);
  bytes[t.numel] = '\x1a';
  const std::string path = write(dir, "numel.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path,
                        "tensor ['x'] claims a storage of 104 bytes, but its record in the file holds 96 bytes");
  // The input the fuzzer found: a second entry renamed to 'archive/data/1' (miniz picked it).
  const std::string found = found_input(dir, "crash-storage-past-its-record");
  ASSERT_FALSE(found.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(found), found, "two entries are named 'archive/data/1'");
}

TEST(TorchFile, TensorsAreCheckedAgainstTheirStorageThroughEveryContainer) {
  // A tensor whose sizes were set past its storage (as the unpickler does), inside a dict, a list
  // and a tuple; an honest view (offset, strides) passes; a storage larger than the buffer behind
  // it, or one not allocated while the buffers were recorded, is refused.
  std::optional<torch::Tensor> outside = torch::zeros({2});
  const m2as::data::ReadBuffers read;
  ASSERT_TRUE(read.recording());
  auto liar = torch::zeros({4});
  liar.unsafeGetTensorImpl()->set_sizes_contiguous({1 << 20});
  const auto view = torch::arange(12, torch::kFloat).reshape({3, 4}).slice(1, 1, 3);
  EXPECT_EQ(read.size_at(view.storage().data_ptr().get()), 48);
  EXPECT_NO_THROW(m2as::data::check_tensor_storage(c10::IValue(view), 48, read, "f"));
  c10::impl::GenericList list(c10::AnyType::get());
  list.push_back(c10::IValue(view));
  list.push_back(c10::IValue(liar));
  EXPECT_NE(error_of([&] {
              m2as::data::check_tensor_storage(c10::IValue(list), 1 << 30, read, "f");
            }).find("f: tensor [1] of sizes 1048576 claims more elements than its storage of 16 bytes"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              m2as::data::check_tensor_storage(c10::ivalue::Tuple::create({c10::IValue(liar)}), 1 << 30, read, "f");
            }).find("claims more elements"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              m2as::data::check_tensor_storage(c10::IValue(view), 40, read, "f");
            }).find("claims a storage of 48 bytes, more than the file holds (40 bytes"),
            std::string::npos);
  auto grown = torch::zeros({4});
  grown.storage().unsafeGetStorageImpl()->set_nbytes(64);
  EXPECT_NE(error_of([&] {
              m2as::data::check_tensor_storage(c10::IValue(grown), 1 << 30, read, "f");
            }).find("f: tensor  claims a storage of 64 bytes, but its record in the file holds 16 bytes"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              m2as::data::check_tensor_storage(c10::IValue(*outside), 1 << 30, read, "f");
            }).find("has a storage that was not read from the file"),
            std::string::npos);
}

TEST(TorchFile, ReadBuffersRecordOnlyTheirOwnThreadAndRestoreLibTorchsAllocator) {
  c10::Allocator* const before = c10::GetCPUAllocator();
  {
    const m2as::data::ReadBuffers outer;
    EXPECT_NE(c10::GetCPUAllocator(), before);
    const auto mine = torch::empty({10});
    torch::Tensor theirs;
    std::thread([&] { theirs = torch::empty({10}); }).join();
    EXPECT_EQ(outer.size_at(mine.storage().data_ptr().get()), 40);
    EXPECT_EQ(outer.size_at(theirs.storage().data_ptr().get()), -1);
    {
      const m2as::data::ReadBuffers inner;  // nested: the innermost records
      const auto nested = torch::empty({3});
      EXPECT_EQ(inner.size_at(nested.storage().data_ptr().get()), 12);
      EXPECT_EQ(outer.size_at(nested.storage().data_ptr().get()), -1);
    }
    EXPECT_NE(c10::GetCPUAllocator(), before);
  }
  EXPECT_EQ(c10::GetCPUAllocator(), before);
}

TEST(TorchFile, FoldersDevicesAndMissingFilesAreNamed) {
  TempDir dir;
  EXPECT_ERROR_CONTAINS(m2as::data::read_torch_file(dir.path.string(), "checkpoint"),
                        "expected a checkpoint file, got a folder");
  EXPECT_ERROR_CONTAINS(m2as::data::read_torch_file("/dev/null", "data set"),
                        "/dev/null: expected a data set file, got something else");
  EXPECT_ERROR_CONTAINS(m2as::data::read_torch_file(dir.file("none.pt"), "checkpoint"),
                        "none.pt: no such checkpoint file");
  const std::string empty = write(dir, "empty.pt", "");
  EXPECT_ERROR_CONTAINS(m2as::data::read_torch_file(empty, "data set"),
                        empty + ": not a readable data set file: the file is empty");
}

TEST(TorchFile, FuzzFindingAnArchiveWithoutItsVersionRecordIsRefusedBeforeLibTorchLeaks) {
  // Found by fuzz_dataset (LeakSanitizer): a mutation renamed the version record. LibTorch's
  // PyTorchStreamReader opened the zip, then threw from its constructor and leaked the reader's
  // state (563 bytes a file). The check now refuses the file before LibTorch opens it.
  TempDir dir;
  const std::string path = found_input(dir, "leak-missing-version-record");
  ASSERT_FALSE(path.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path,
                        "not a readable data set file: no version record ('archive/version')");
  // A version LibTorch 1.13 does not read, and an entry outside any folder.
  std::string bytes = stored();
  const size_t at = bytes.find("archive/version");
  ASSERT_NE(at, std::string::npos);
  const size_t value = bytes.find("3\n", at);
  ASSERT_NE(value, std::string::npos);
  bytes[value] = '9';
  bytes[value + 1] = '9';
  const std::string future = write(dir, "future.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(future), future, "its version record reads '99'");
  // Found the same way: the version record flagged as strongly encrypted, which LibTorch refuses
  // only after opening the archive (leaking 495 bytes).
  const std::string flagged = found_input(dir, "leak-strongly-encrypted-version-record");
  ASSERT_FALSE(flagged.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(flagged), flagged, "is encrypted or a patch (flags 0x0848)");
}

TEST(TorchFile, FuzzFindingAPickleStringClaimingGigabytesIsRefusedBeforeLibTorchAllocatesIt) {
  // Found by fuzz_dataset (a 20 s timeout): a flipped bit in a string's length in data.pkl made
  // LibTorch's unpickler allocate and fill gigabytes before noticing the pickle was shorter.
  TempDir dir;
  const std::string found = found_input(dir, "timeout-huge-pickle-length");
  ASSERT_FALSE(found.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(found), found,
                        "not a readable data set file: pickle 'archive/data.pkl'");
  // The same by hand: the key 'x' (BINUNICODE, length 1) claiming 0x7f000001 bytes.
  std::string bytes = stored();
  const size_t at = bytes.find(std::string("X\x01\x00\x00\x00x", 6));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 4] = '\x7f';
  const std::string path = write(dir, "long.pt", m2as::testing::repair_zip_crcs(bytes));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path,
                        "pickle 'archive/data.pkl' claims 2130706433 bytes for opcode 0x58");
}

TEST(TorchFile, FuzzFindingAHugeMemoIndexIsRefusedBeforeLibTorchGrowsItsMemo) {
  // Found by fuzz_dataset (out of memory): a LONG_BINPUT naming memo entry 0x2aaaaaab made
  // LibTorch's unpickler grow its memo to that many values, 10 GB.
  TempDir dir;
  const std::string found = found_input(dir, "oom-huge-memo-index");
  ASSERT_FALSE(found.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(found), found, "pickle 'archive/data.pkl' puts memo entry",
                        "a pickler numbers them in order");
}

TEST(TorchFile, FuzzFindingAnOpcodeTakingMoreValuesThanTheStackHoldsIsRefused) {
  // Found by fuzz_dataset (AddressSanitizer, a double free in LibTorch's unpickler): a string's
  // length grew from 1 to 122 and swallowed a tensor's opcodes, so that the REDUCE at the end
  // found one value on the stack where it takes two (LibTorch pops without looking). The walk
  // stops it earlier, at a memo index the swallowed opcodes would have put.
  using namespace std::string_literals;
  TempDir dir;
  const std::string found = found_input(dir, "crash-reduce-on-a-short-stack");
  ASSERT_FALSE(found.empty());
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(found), found,
                        "pickle 'archive/data.pkl' puts memo entry 18 at 322 after 10 entries");
  // By hand: REDUCE on one value, STOP on two, a TUPLE without its MARK, SETITEMS with a key
  // alone, a memo index out of order; then a pickle that passes ({1: 2}, memoized).
  const auto refusal = [&](const std::string& pickle) {
    return error_of([&] { m2as::data::check_torch_bytes(zip_with_pickle(pickle), "f", "data set"); });
  };
  const std::string prefix = "f: not a readable data set file: pickle 'archive/data.pkl' ";
  EXPECT_EQ(refusal("\x80\x02K\x01R."s), prefix + "takes 2 value(s) for opcode 0x52 at 4 with 1 on the stack");
  EXPECT_EQ(refusal("\x80\x02K\x01K\x02."s), prefix + "stops at 6 with 2 value(s) and 0 open MARK(s), not one value");
  EXPECT_EQ(refusal("\x80\x02K\x01t."s), prefix + "has no MARK for opcode 0x74 at 4");
  EXPECT_EQ(refusal("\x80\x02}(K\x01u."s), prefix + "has a SETITEMS at 6 with a key but no value");
  EXPECT_EQ(refusal("\x80\x02K\x01r\x07\x00\x00\x00."s),
            prefix + "puts memo entry 7 at 4 after 0 entries: a pickler numbers them in order");
  EXPECT_EQ(refusal("\x80\x02}(K\x01K\x02uq\x00."s), "(no error)");
}
