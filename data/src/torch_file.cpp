// LibTorch files read whole, their container and their tensors checked (data/torch_file.h).
#include "m2as/data/torch_file.h"

#include <c10/core/CPUAllocator.h>
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <vector>

#include "m2as/core/error.h"

namespace m2as::data {
namespace {

namespace fs = std::filesystem;

// Elements a tensor spans from its storage offset (0 for an empty tensor); -1 on overflow.
int64_t extent(const torch::Tensor& t) {
  if (t.numel() == 0) return 0;
  __int128 last = t.storage_offset();
  for (int64_t d = 0; d < t.dim(); ++d) last += static_cast<__int128>(t.size(d) - 1) * t.stride(d);
  if (last + 1 > std::numeric_limits<int64_t>::max()) return -1;
  return static_cast<int64_t>(last + 1);
}

void check_tensor(const torch::Tensor& t, uint64_t max_bytes, const ReadBuffers& read, const std::string& where,
                  const std::string& name) {
  if (!t.defined() || t.is_sparse() || t.is_mkldnn() || t.is_quantized())
    return;  // nothing to check (undefined), or a layout our files never hold: LibTorch's own checks apply
  const uint64_t nbytes = t.storage().nbytes();
  if (nbytes > max_bytes)
    throw Error(
        fmt::format("{}: tensor {} claims a storage of {} bytes, more than the file holds ({} bytes in its "
                    "largest entry): a corrupted file?",
                    where, name, nbytes, max_bytes));
  // A storage LibTorch moved off the CPU (a CUDA build honouring a 'cuda' location) is a new one.
  if (read.recording() && nbytes > 0 && t.device().is_cpu()) {
    const int64_t buffer = read.size_at(t.storage().data_ptr().get());
    if (buffer < 0)
      throw Error(
          fmt::format("{}: tensor {} has a storage that was not read from the file: a corrupted file?", where, name));
    if (nbytes > static_cast<uint64_t>(buffer))
      throw Error(
          fmt::format("{}: tensor {} claims a storage of {} bytes, but its record in the file holds {} bytes: "
                      "a corrupted file?",
                      where, name, nbytes, buffer));
  }
  for (int64_t d = 0; d < t.dim(); ++d) {
    if (t.stride(d) < 0 || t.size(d) < 0)
      throw Error(fmt::format("{}: tensor {} has a negative size or stride: a corrupted file?", where, name));
  }
  const int64_t elements = extent(t);
  const uint64_t item = t.element_size();
  if (elements < 0 || static_cast<uint64_t>(elements) > nbytes / item)
    throw Error(
        fmt::format("{}: tensor {} of sizes {} claims more elements than its storage of {} bytes holds: "
                    "a corrupted file?",
                    where, name, fmt::join(t.sizes(), " x "), nbytes));
}

void walk(const c10::IValue& v, uint64_t max_bytes, const ReadBuffers& read, const std::string& where,
          const std::string& name, int depth) {
  if (depth > 64) throw Error(fmt::format("{}: value {} is nested more than 64 levels deep", where, name));
  if (v.isTensor()) {
    check_tensor(v.toTensor(), max_bytes, read, where, name);
  } else if (v.isTensorList()) {
    int64_t i = 0;
    for (const auto& t : v.toTensorVector()) check_tensor(t, max_bytes, read, where, fmt::format("{}[{}]", name, i++));
  } else if (v.isList()) {
    int64_t i = 0;
    for (const auto& e : v.toListRef()) walk(e, max_bytes, read, where, fmt::format("{}[{}]", name, i++), depth + 1);
  } else if (v.isTuple()) {
    int64_t i = 0;
    for (const auto& e : v.toTupleRef().elements())
      walk(e, max_bytes, read, where, fmt::format("{}[{}]", name, i++), depth + 1);
  } else if (v.isGenericDict()) {
    for (const auto& e : v.toGenericDict()) {
      const std::string key = e.key().isString() ? e.key().toStringRef() : "?";
      walk(e.value(), max_bytes, read, where, fmt::format("{}['{}']", name, key), depth + 1);
    }
  } else if (v.isObject()) {
    const auto object = v.toObject();
    for (size_t i = 0; i < object->slots().size(); ++i)
      walk(object->getSlot(i), max_bytes, read, where, fmt::format("{}.{}", name, i), depth + 1);
  }
}

// Walks a pickle's opcodes (Python's pickle protocols 0 to 5) as Python's unpickler would, with
// the stack's depth but not its values (docs/design.md#reliability), and refuses:
// - a length that does not fit in the bytes left: LibTorch's unpickler allocates a claimed length
//   before reading it, and a flipped bit in a string's length asked for 4 GB (fuzz_dataset, a
//   timeout);
// - a memo index past the entries put so far: LibTorch grows its memo to any index LONG_BINPUT
//   names, and 0x2aaaaaab asked for 10 GB (fuzz_dataset, out of memory); picklers number memo
//   entries in order;
// - an opcode that takes more values than the stack holds above the last MARK, or a pop to a MARK
//   that is not there: LibTorch's unpickler pops without looking, and a REDUCE on a short stack
//   freed memory twice (fuzz_dataset, AddressSanitizer);
// - a pickle that does not end with STOP on one value.
void check_pickle(const char* p, uint64_t n, const std::string& fail_prefix, const std::string& entry) {
  const auto fail = [&](const std::string& what) {
    throw Error(fmt::format("{}: pickle '{}' {}", fail_prefix, entry, what));
  };
  uint64_t at = 0, puts = 0, start = 0;  // start: where the current opcode is
  uint64_t depth = 0;                    // values above the last MARK
  std::vector<uint64_t> frames;          // the depth below each open MARK
  unsigned char op = 0;
  const auto need = [&](uint64_t k) {
    if (k > n - at) fail(fmt::format("claims {} bytes for opcode 0x{:02x} at {} with {} left", k, op, start, n - at));
  };
  const auto skip = [&](uint64_t k) { need(k), at += k; };
  const auto length = [&](int bytes) {
    need(static_cast<uint64_t>(bytes));
    uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[at + i]);
    at += bytes;
    return v;
  };
  const auto line = [&] {
    const void* end = std::memchr(p + at, '\n', n - at);
    if (end == nullptr) fail(fmt::format("has an unterminated argument for opcode 0x{:02x} at {}", op, start));
    at = static_cast<uint64_t>(static_cast<const char*>(end) - p) + 1;
  };
  const auto pop = [&](uint64_t k) {  // takes k values, all above the last MARK
    if (depth < k)
      fail(fmt::format("takes {} value(s) for opcode 0x{:02x} at {} with {} on the stack", k, op, start, depth));
    depth -= k;
  };
  const auto pop_mark = [&] {  // takes the values down to the last MARK, and the MARK
    if (frames.empty()) fail(fmt::format("has no MARK for opcode 0x{:02x} at {}", op, start));
    const uint64_t items = depth;
    depth = frames.back();
    frames.pop_back();
    return items;
  };
  const auto put = [&](uint64_t index) {
    pop(1), ++depth;
    if (index > puts)
      fail(fmt::format("puts memo entry {} at {} after {} entries: a pickler numbers them in order", index, start,
                       puts));
    ++puts;
  };
  while (at < n) {
    start = at;
    op = static_cast<unsigned char>(p[at++]);
    switch (op) {
      case '.':  // STOP
        if (depth != 1 || !frames.empty())
          fail(fmt::format("stops at {} with {} value(s) and {} open MARK(s), not one value", start, depth,
                           frames.size()));
        return;
      case '(':  // MARK
        frames.push_back(depth), depth = 0;
        break;
      case 0x80:  // PROTO
        skip(1);
        break;
      case 0x95:  // FRAME
        skip(8);
        break;
      // Values pushed from the opcode's argument.
      case 'N':
      case ')':
      case ']':
      case '}':
      case 0x88:
      case 0x89:
      case 0x8f:
      case 0x97:
        ++depth;
        break;
      case 'K':
      case 'h':
      case 0x82:
        skip(1), ++depth;
        break;
      case 'M':
      case 0x83:
        skip(2), ++depth;
        break;
      case 'J':
      case 'j':
      case 0x84:
        skip(4), ++depth;
        break;
      case 'G':
        skip(8), ++depth;
        break;
      case 'C':
      case 'U':
      case 0x8a:
      case 0x8c:
        skip(length(1)), ++depth;
        break;
      case 'X':
      case 'B':
      case 'T':
      case 0x8b:
        skip(length(4)), ++depth;
        break;
      case 0x8d:
      case 0x8e:
      case 0x96:
        skip(length(8)), ++depth;
        break;
      case 'I':
      case 'L':
      case 'S':
      case 'V':
      case 'F':
      case 'g':
      case 'P':
        line(), ++depth;
        break;
      case 'c':  // GLOBAL
        line(), line(), ++depth;
        break;
      // The memo.
      case 'q':
        put(length(1));
        break;
      case 'r':
        put(length(4));
        break;
      case 'p': {
        const uint64_t from = at;
        line();
        uint64_t index = 0;
        for (uint64_t i = from; i + 1 < at && index <= puts; ++i) {
          if (p[i] < '0' || p[i] > '9') fail(fmt::format("has a PUT at {} without a memo index", start));
          index = index * 10 + static_cast<uint64_t>(p[i] - '0');
        }
        put(index);
        break;
      }
      case 0x94:  // MEMOIZE
        put(puts);
        break;
      // Values taken and made.
      case '0':  // POP
        pop(1);
        break;
      case '1':  // POP_MARK
        pop_mark();
        break;
      case '2':  // DUP
        pop(1), depth += 2;
        break;
      case 'Q':
      case 0x85:
      case 0x98:
        pop(1), ++depth;
        break;
      case 'R':
      case 0x81:
      case 0x86:
      case 0x93:
        pop(2), ++depth;
        break;
      case 0x87:
      case 0x92:
        pop(3), ++depth;
        break;
      case 'a':  // APPEND: a value onto the list below it
      case 'b':  // BUILD: a state onto the object below it
        pop(2), ++depth;
        break;
      case 's':  // SETITEM
        pop(3), ++depth;
        break;
      case 't':
      case 'l':
      case 'd':
      case 0x91:
        pop_mark(), ++depth;
        break;
      case 'i':  // INST: module and name on their lines, arguments down to the MARK
        line(), line(), pop_mark(), ++depth;
        break;
      case 'o':  // OBJ: the class and its arguments down to the MARK
        if (pop_mark() == 0) fail(fmt::format("has an OBJ at {} without its class", start));
        ++depth;
        break;
      case 'e':  // APPENDS, ADDITEMS: values down to the MARK onto the collection below it
      case 0x90:
        pop_mark(), pop(1), ++depth;
        break;
      case 'u':  // SETITEMS: key-value pairs down to the MARK into the dict below it
        if (pop_mark() % 2 != 0) fail(fmt::format("has a SETITEMS at {} with a key but no value", start));
        pop(1), ++depth;
        break;
      default:
        fail(fmt::format("has an unknown opcode 0x{:02x} at {}", op, start));
    }
  }
  fail("ends before its STOP opcode");
}

}  // namespace

ZipSummary check_torch_bytes(const std::string& bytes, const std::string& name, const std::string& kind) {
  const std::string where = fmt::format("{}: not a readable {} file", name, kind);
  const ZipSummary zip = check_zip_archive(bytes.data(), bytes.size(), where);
  // What LibTorch's PyTorchStreamReader checks after opening the archive: one folder holding the
  // entries, and a version record it can read. Its constructor throws past the zip reader it has
  // opened, which then leaks (LibTorch 1.13), so these are checked here first.
  const auto fail = [&](const std::string& what) {
    throw Error(fmt::format("{}: {} ({} bytes)", where, what, bytes.size()));
  };
  if (zip.list.empty()) fail("the archive holds no entries");
  const auto slash = zip.list.front().name.find('/');
  if (slash == std::string::npos || slash == 0)
    fail(fmt::format("its first entry '{}' is not in a folder, as LibTorch's archives are", zip.list.front().name));
  const std::string folder = zip.list.front().name.substr(0, slash + 1);
  // LibTorch looks names up in any case (check_zip_archive refused names equal but for case).
  const auto same = [](const std::string& a, const std::string& b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
             return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
           });
  };
  const ZipSummary::Entry* version = nullptr;
  for (const auto& e : zip.list) {
    if (same(e.name, folder + ".data/version") || (same(e.name, folder + "version") && version == nullptr))
      version = &e;
  }
  if (version == nullptr) fail(fmt::format("no version record ('{}version')", folder));
  if (version->method != 0 || version->size == 0 || version->size > 32) fail("its version record is damaged");
  std::string text = bytes.substr(version->offset, version->size);
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos || text.size() > 3 ||
      std::stoi(text) < 1 || std::stoi(text) > 10)
    fail(fmt::format("its version record reads '{}', not a file format version LibTorch 1.13 reads (1 to 10)",
                     text.substr(0, 32)));
  for (const auto& e : zip.list) {
    const bool pickle = e.name.size() > 4 && (e.name.compare(e.name.size() - 4, 4, ".pkl") == 0 ||
                                              e.name.compare(e.name.size() - 4, 4, "_pkl") == 0);
    if (pickle && e.method == 0) check_pickle(bytes.data() + e.offset, e.size, where, e.name);
  }
  return zip;
}

TorchFile read_torch_file(const std::string& path, const std::string& kind) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (!fs::exists(status)) throw Error(fmt::format("{}: no such {} file", path, kind));
  if (fs::is_directory(status)) throw Error(fmt::format("{}: expected a {} file, got a folder", path, kind));
  if (!fs::is_regular_file(status))
    throw Error(fmt::format("{}: expected a {} file, got something else (a device or a pipe?)", path, kind));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot open the {} file: {}", path, kind, std::strerror(errno)));
  TorchFile file;
  file.bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(fmt::format("{}: read error in the {} file", path, kind));
  file.zip = check_torch_bytes(file.bytes, path, kind);
  return file;
}

void check_tensor_storage(const c10::IValue& value, uint64_t max_storage_bytes, const ReadBuffers& read,
                          const std::string& where) {
  walk(value, max_storage_bytes, read, where, "", 0);
}

void check_archive_storage(torch::serialize::InputArchive& archive, uint64_t max_storage_bytes, const ReadBuffers& read,
                           const std::string& where) {
  for (const auto& key : archive.keys()) {
    c10::IValue v;
    if (archive.try_read(key, v)) walk(v, max_storage_bytes, read, where, "'" + key + "'", 0);
  }
}

// Hands every allocation to the CPU allocator it replaced and notes its size in the innermost
// ReadBuffers of the allocating thread; other threads' allocations pass through unrecorded.
class RecordingAllocator final : public c10::Allocator {
 public:
  c10::DataPtr allocate(size_t n) const override {
    c10::DataPtr p = base->allocate(n);
    if (ReadBuffers* r = innermost) r->sizes_[p.get()] = n;
    return p;
  }
  c10::DeleterFnPtr raw_deleter() const override { return base->raw_deleter(); }

  c10::Allocator* base = nullptr;
  static thread_local ReadBuffers* innermost;
};

thread_local ReadBuffers* RecordingAllocator::innermost = nullptr;

namespace {

// Never destroyed: storages made while it was installed keep a pointer to it.
RecordingAllocator& recorder() {
  static auto* r = new RecordingAllocator;
  return *r;
}

std::recursive_mutex& read_mutex() {
  static auto* m = new std::recursive_mutex;
  return *m;
}

int read_depth = 0;  // guarded by read_mutex()

}  // namespace

ReadBuffers::ReadBuffers() {
  read_mutex().lock();
  RecordingAllocator& rec = recorder();
  if (read_depth++ == 0) {
    c10::Allocator* now = c10::GetCPUAllocator();
    if (now != &rec) {
      rec.base = now;
      c10::SetCPUAllocator(&rec, 0);  // refused if another allocator took a higher priority
    }
  }
  recording_ = c10::GetCPUAllocator() == &rec;
  outer_ = RecordingAllocator::innermost;
  RecordingAllocator::innermost = this;
}

ReadBuffers::~ReadBuffers() {
  RecordingAllocator::innermost = outer_;
  if (--read_depth == 0 && c10::GetCPUAllocator() == &recorder()) c10::SetCPUAllocator(recorder().base, 0);
  read_mutex().unlock();
}

int64_t ReadBuffers::size_at(const void* data) const {
  const auto it = sizes_.find(data);
  return it == sizes_.end() ? -1 : static_cast<int64_t>(it->second);
}

std::string error_text(const std::exception& e, size_t max_chars) {
  std::string w = e.what();
  if (auto* c10_error = dynamic_cast<const c10::Error*>(&e)) w = c10_error->what_without_backtrace();
  const auto nl = w.find('\n');
  if (nl != std::string::npos) w = w.substr(0, nl);
  return w.substr(0, max_chars);
}

}  // namespace m2as::data
