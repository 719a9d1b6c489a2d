// Zip container check (PKWARE APPNOTE 6.3: local headers, central directory, end records and
// their zip64 forms), bounded by the buffer at every read.
#include "m2as/core/zip_archive.h"

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <vector>

#include "m2as/core/error.h"

namespace m2as {
namespace {

constexpr uint32_t kLocalHeader = 0x04034b50, kCentralHeader = 0x02014b50, kEnd = 0x06054b50;
constexpr uint32_t kEnd64 = 0x06064b50, kEnd64Locator = 0x07064b50;
constexpr size_t kEndSize = 22, kEnd64Size = 56, kLocatorSize = 20, kCentralSize = 46, kLocalSize = 30;

// Little-endian reads at an offset the caller has checked.
class Bytes {
 public:
  Bytes(const char* data, size_t size, const std::string& where) : data_(data), size_(size), where_(where) {}
  size_t size() const { return size_; }
  bool fits(uint64_t offset, uint64_t length) const { return offset <= size_ && length <= size_ - offset; }
  uint64_t read(uint64_t offset, int bytes) const {
    uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(data_[offset + i]);
    return v;
  }
  uint16_t u16(uint64_t o) const { return static_cast<uint16_t>(read(o, 2)); }
  uint32_t u32(uint64_t o) const { return static_cast<uint32_t>(read(o, 4)); }
  uint64_t u64(uint64_t o) const { return read(o, 8); }
  const char* at(uint64_t o) const { return data_ + o; }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(fmt::format("{}: {} ({} bytes)", where_, what, size_));
  }

 private:
  const char* data_;
  size_t size_;
  const std::string& where_;
};

uint32_t crc32_of(const char* data, uint64_t size) {
  uLong crc = ::crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const uInt chunk = static_cast<uInt>(std::min<uint64_t>(size, 1u << 30));
    crc = ::crc32(crc, reinterpret_cast<const Bytef*>(data), chunk);
    data += chunk;
    size -= chunk;
  }
  return static_cast<uint32_t>(crc);
}

// Inflates a raw deflate stream (zip method 8) of `size` bytes, at most `expected` bytes out;
// returns false unless it ends exactly at `expected` bytes with CRC-32 `crc`.
bool inflate_matches(const char* data, uint64_t size, uint64_t expected, uint32_t crc) {
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) return false;
  std::vector<unsigned char> out(1 << 16);
  uLong running = ::crc32(0L, Z_NULL, 0);
  uint64_t produced = 0;
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  z.avail_in = static_cast<uInt>(std::min<uint64_t>(size, 1u << 30));
  int rc = Z_OK;
  while (rc == Z_OK) {
    z.next_out = out.data();
    z.avail_out = static_cast<uInt>(out.size());
    rc = inflate(&z, Z_NO_FLUSH);
    const uint64_t n = out.size() - z.avail_out;
    produced += n;
    if (produced > expected) break;
    running = ::crc32(running, out.data(), static_cast<uInt>(n));
    if (rc == Z_OK && n == 0 && z.avail_in == 0) break;  // input ended before the stream did
  }
  inflateEnd(&z);
  return rc == Z_STREAM_END && produced == expected && static_cast<uint32_t>(running) == crc;
}

struct Directory {
  uint64_t entries = 0, offset = 0, size = 0, end = 0;  // end: where the end records start
};

Directory find_directory(const Bytes& b) {
  if (b.size() < 4 || b.u32(0) != kLocalHeader)
    b.fail(b.size() == 0 ? "the file is empty"
                         : "it does not start like a zip archive (torch::save and Python's torch.save write one)");
  if (b.size() < kEndSize) b.fail("too short for a zip archive: cut short?");
  // The end record is the last 22 bytes unless a comment follows it (at most 65535 bytes).
  // LibTorch's zip reader (miniz) takes the last end signature with a record's room after it, and
  // ignores the comment length; that record must be the one whose comment ends the file.
  uint64_t end = b.size();
  const uint64_t lowest = b.size() > kEndSize + 0xffff ? b.size() - kEndSize - 0xffff : 0;
  for (uint64_t pos = b.size() - kEndSize + 1; pos-- > lowest;) {
    if (b.u32(pos) == kEnd) {
      end = pos;
      break;
    }
  }
  if (end == b.size()) b.fail("no end-of-archive record: the file was cut short or its end overwritten");
  if (end + kEndSize + b.u16(end + 20) != b.size())
    b.fail(fmt::format("the end-of-archive record at offset {} claims a {}-byte comment, but {} bytes follow it", end,
                       b.u16(end + 20), b.size() - end - kEndSize));
  Directory d;
  d.end = end;
  d.entries = b.u16(end + 10);
  d.size = b.u32(end + 12);
  d.offset = b.u32(end + 16);
  if (b.u16(end + 4) != 0 || b.u16(end + 6) != 0 || b.u16(end + 8) != d.entries)
    b.fail("the end record describes a multi-volume archive");
  const bool zip64 = d.entries == 0xffff || d.size == 0xffffffffu || d.offset == 0xffffffffu;
  if (end >= kLocatorSize && b.u32(end - kLocatorSize) == kEnd64Locator) {
    const uint64_t at = b.u64(end - kLocatorSize + 8);
    if (!b.fits(at, kEnd64Size) || at + kEnd64Size > end - kLocatorSize || b.u32(at) != kEnd64)
      b.fail(fmt::format("the zip64 end record's offset {} points outside the file or at other bytes", at));
    d.entries = b.u64(at + 32);
    d.size = b.u64(at + 40);
    d.offset = b.u64(at + 48);
    if (b.u64(at + 24) != d.entries) b.fail("the zip64 end record describes a multi-volume archive");
    d.end = at;
  } else if (zip64) {
    b.fail("the end record asks for a zip64 record that is not there");
  }
  if (!b.fits(d.offset, d.size) || d.offset + d.size > d.end)
    b.fail(fmt::format("the central directory ({} bytes at offset {}) does not fit before the end records at {}",
                       d.size, d.offset, d.end));
  if (d.entries > d.size / kCentralSize)
    b.fail(fmt::format("the end record claims {} entries in a central directory of {} bytes", d.entries, d.size));
  return d;
}

}  // namespace

ZipSummary check_zip_archive(const char* data, size_t size, const std::string& where) {
  const Bytes b(data, size, where);
  const Directory d = find_directory(b);
  ZipSummary summary;
  uint64_t pos = d.offset;
  const uint64_t directory_end = d.offset + d.size;
  for (uint64_t i = 0; i < d.entries; ++i) {
    if (pos + kCentralSize > directory_end || b.u32(pos) != kCentralHeader)
      b.fail(fmt::format("central directory entry {} of {} is missing or damaged", i + 1, d.entries));
    const uint16_t flags = b.u16(pos + 8), method = b.u16(pos + 10);
    const uint32_t crc = b.u32(pos + 16);
    uint64_t compressed = b.u32(pos + 20), uncompressed = b.u32(pos + 24);
    const uint16_t name_len = b.u16(pos + 28), extra_len = b.u16(pos + 30), comment_len = b.u16(pos + 32);
    uint64_t local = b.u32(pos + 42);
    const uint64_t next = pos + kCentralSize + name_len + extra_len + comment_len;
    if (next > directory_end) b.fail(fmt::format("central directory entry {} runs past the directory", i + 1));
    const std::string name(b.at(pos + kCentralSize), name_len);
    // What LibTorch's reader would misread: a name it cuts at a NUL byte, a folder entry (read as
    // empty), an encrypted or patch entry (refused only once LibTorch opened the archive).
    if (name.find('\0') != std::string::npos) b.fail(fmt::format("entry {}'s name holds a NUL byte", i + 1));
    if ((!name.empty() && name.back() == '/') || (b.u32(pos + 38) & 0x10))
      b.fail(fmt::format("entry '{}' is a folder entry; LibTorch's archives hold none", name));
    if (flags & (0x1 | 0x20 | 0x40 | 0x2000))
      b.fail(fmt::format("entry '{}' is encrypted or a patch (flags 0x{:04x})", name, flags));
    // zip64 extra field: the 64-bit forms of the fields that hold 0xffffffff, in this order.
    const uint64_t extra_end = pos + kCentralSize + name_len + extra_len;
    for (uint64_t e = pos + kCentralSize + name_len; e < extra_end;) {
      if (e + 4 > extra_end) b.fail(fmt::format("entry '{}': damaged extra field", name));
      const uint16_t id = b.u16(e), len = b.u16(e + 2);
      if (e + 4 + len > extra_end) b.fail(fmt::format("entry '{}': damaged extra field", name));
      if (id == 0x0001) {
        uint64_t f = e + 4;
        auto take = [&](uint64_t& field) {
          if (field != 0xffffffffu) return;
          if (f + 8 > e + 4 + len) b.fail(fmt::format("entry '{}': zip64 field missing", name));
          field = b.u64(f);
          f += 8;
        };
        take(uncompressed);
        take(compressed);
        take(local);
      }
      e += 4 + len;
    }
    // torch::save stores tensors and pickles; a TorchScript archive deflates its code files.
    if (method != 0 && method != 8)
      b.fail(
          fmt::format("entry '{}' uses compression method {}; LibTorch writes only stored (0) or deflated (8) "
                      "entries",
                      name, method));
    if (method == 0 && compressed != uncompressed)
      b.fail(fmt::format("entry '{}' claims {} bytes stored but {} bytes of data", name, compressed, uncompressed));
    if (method == 8 && uncompressed > compressed * 1032 + 64)  // deflate expands at most 1032:1
      b.fail(fmt::format("entry '{}' claims {} bytes from {} deflated bytes, more than deflate can give", name,
                         uncompressed, compressed));
    if (!b.fits(local, kLocalSize) || local + kLocalSize > d.offset || b.u32(local) != kLocalHeader)
      b.fail(fmt::format("entry '{}': its header at offset {} is outside the file or damaged", name, local));
    const uint64_t start = local + kLocalSize + b.u16(local + 26) + b.u16(local + 28);
    if (start > d.offset || compressed > d.offset - start)
      b.fail(
          fmt::format("entry '{}' claims {} bytes at offset {}, past the data of a {}-byte file: cut short or "
                      "corrupted",
                      name, compressed, start, size));
    if (method == 0 ? crc32_of(b.at(start), compressed) != crc
                    : !inflate_matches(b.at(start), compressed, uncompressed, crc))
      b.fail(fmt::format("entry '{}' fails its CRC-32 check: the file is corrupted", name));
    summary.data_bytes += uncompressed;
    summary.largest_entry = std::max(summary.largest_entry, uncompressed);
    summary.list.push_back({name, start, compressed, method});
    pos = next;
  }
  // LibTorch finds an entry by its name in any case, so two names that differ only in case (or not
  // at all) leave it to chance which one it reads.
  std::set<std::string> names;
  for (const auto& e : summary.list) {
    std::string lower = e.name;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (!names.insert(lower).second)
      b.fail(fmt::format("two entries are named '{}' (LibTorch's names ignore case)", e.name));
  }
  summary.entries = d.entries;
  return summary;
}

}  // namespace m2as
