// Atomic file writes: temporary file, fsync, rename, fsync of the folder.
#include "m2as/core/atomic_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "m2as/core/error.h"

namespace m2as {
namespace {

namespace fs = std::filesystem;

std::string errno_text(int err) { return std::strerror(err); }

// A temporary name beside `path` that no other writer of this process uses at the same time.
std::string temporary_name(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  const fs::path p(path);
  // The extension stays last: writers that pick the format by it (images, videos) see the real one.
  return (p.parent_path() /
          fmt::format(".{}.{}.{}.tmp{}", p.stem().string(), ::getpid(), counter++, p.extension().string()))
      .string();
}

// fsync of an existing file or folder; returns errno or 0.
int sync_path(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) return errno;
  const int rc = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return rc;
}

}  // namespace

void write_atomically(const std::string& path, const std::function<void(const std::string& tmp)>& write) {
  const std::string tmp = temporary_name(path);
  auto discard = [&] {
    std::error_code ec;
    fs::remove(tmp, ec);
  };
  try {
    write(tmp);
  } catch (const Error&) {
    discard();
    throw;
  } catch (const std::exception& e) {
    discard();
    throw Error(fmt::format("{}: cannot write the file: {}", path, std::string(e.what()).substr(0, 300)));
  }
  if (const int err = sync_path(tmp, false); err != 0) {
    discard();
    throw Error(
        fmt::format("{}: cannot write the file (flushing '{}' to disk failed: {})", path, tmp, errno_text(err)));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    discard();
    throw Error(fmt::format("{}: cannot replace the file with '{}': {}", path, tmp, errno_text(err)));
  }
  // The rename itself is durable only once the folder's entry is on disk; a folder that cannot be
  // opened (some file systems) leaves the file written but the rename's durability to the system.
  const auto folder = fs::path(path).parent_path();
  sync_path(folder.empty() ? std::string(".") : folder.string(), true);
}

namespace {

// The fault-injection point of the tests (docs/design.md#reliability): with
// M2AS_FAULT_KILL_IN_WRITE=NAME:N in the environment, the N-th write_file_atomic of a file named
// NAME in this process writes half its bytes to the temporary file and then SIGKILLs the process.
bool kill_in_this_write(const std::string& path) {
  static const char* spec = std::getenv("M2AS_FAULT_KILL_IN_WRITE");
  if (spec == nullptr) return false;
  static std::atomic<int> count{0};
  const std::string s(spec);
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || fs::path(path).filename().string() != s.substr(0, colon)) return false;
  return ++count == std::atoi(s.c_str() + colon + 1);
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& bytes) {
  write_atomically(path, [&](const std::string& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f)
      throw Error(fmt::format("{}: cannot write the file (opening '{}' failed: {})", path, tmp, errno_text(errno)));
    if (kill_in_this_write(path)) {
      std::fwrite(bytes.data(), 1, bytes.size() / 2, f);
      std::fflush(f);
      ::kill(::getpid(), SIGKILL);
    }
    const size_t written = std::fwrite(bytes.data(), 1, bytes.size(), f);
    const bool ok = written == bytes.size() && std::fflush(f) == 0;
    const int err = errno;
    if (std::fclose(f) != 0 || !ok)
      throw Error(fmt::format("{}: writing {} bytes to '{}' failed after {}: {}", path, bytes.size(), tmp, written,
                              errno_text(err)));
  });
}

}  // namespace m2as
