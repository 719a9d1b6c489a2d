// Checkpoint and export files: atomic writes, the previous checkpoint, the resume pick
// (docs/design.md#reliability).
#include "m2as/trainers/run/checkpoint_file.h"

#include <fmt/format.h>

#include <filesystem>
#include <optional>
#include <sstream>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/data/torch_file.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

// OUT/NAME.pt -> OUT/NAME.`tag`.pt
std::string tagged_path(const std::string& path, const char* tag) {
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + "." + tag + p.extension().string())).string();
}

// The current checkpoint becomes the previous one: a hard link under a temporary name, renamed
// over the old previous one (a copy where the file system has no hard links).
void keep_previous(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return;
  const std::string previous = previous_checkpoint_path(path);
  const std::string link = previous + ".link.tmp";
  fs::remove(link, ec);
  fs::create_hard_link(path, link, ec);
  if (ec) {
    write_file_atomic(previous, data::read_torch_file(path, "checkpoint").bytes);
    return;
  }
  fs::rename(link, previous, ec);
  if (ec) {
    fs::remove(link, ec);
    throw Error(fmt::format("{}: cannot keep the previous checkpoint as '{}': {}", path, previous, ec.message()));
  }
}

}  // namespace

std::string previous_checkpoint_path(const std::string& path) { return tagged_path(path, "previous"); }

void save_archive(torch::serialize::OutputArchive& archive, const std::string& path, bool keep_previous_file) {
  // Serialised in memory first: the bytes then depend on the contents only (a file written by
  // LibTorch names its zip folder after the temporary file), so the same run gives the same file.
  std::ostringstream out;
  try {
    archive.save_to(out);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: cannot write the checkpoint: {}", path, data::error_text(e)));
  }
  if (keep_previous_file) keep_previous(path);
  write_file_atomic(path, out.str());
}

void save_module(const torch::jit::Module& module, const std::string& path, const std::string& what) {
  // Serialised in memory, then written atomically: a failed export leaves no partial file under
  // `path`, and the bytes depend on the module only (not on a temporary file's name).
  std::ostringstream out;
  try {
    module.save(out);
  } catch (const c10::Error& e) {
    throw Error(fmt::format("{}: cannot write the {}: {}", path, what, e.what_without_backtrace()));
  }
  write_file_atomic(path, out.str());
}

ResumeCheckpoint pick_resume_checkpoint(const std::string& path,
                                        const std::function<void(const std::string&, const std::string&)>& parse) {
  const auto attempt = [&](const std::string& file, std::string& why) -> std::optional<ResumeCheckpoint> {
    try {
      ResumeCheckpoint ck{file, data::read_torch_file(file, "checkpoint").bytes};
      parse(ck.bytes, file);
      return ck;
    } catch (const Error& e) {
      why = e.what();
      return std::nullopt;
    }
  };
  std::string latest_why, previous_why;
  if (auto ck = attempt(path, latest_why)) return *ck;
  const std::string previous = previous_checkpoint_path(path);
  std::error_code ec;
  if (!fs::exists(previous, ec)) throw Error(latest_why);  // nothing to fall back to: the latest's own error
  auto ck = attempt(previous, previous_why);
  if (!ck)
    throw Error(
        fmt::format("{}: cannot resume: the latest checkpoint does not read ({}) and neither does the "
                    "previous one ({})",
                    path, latest_why, previous_why));
  if (fs::exists(path, ec)) {
    const std::string damaged = tagged_path(path, "damaged");
    fs::rename(path, damaged, ec);
    fmt::print(stderr,
               "m2as: {}\nm2as: resuming from the previous checkpoint {} instead (the damaged file is kept as {})\n",
               latest_why, previous, damaged);
  } else {
    fmt::print(stderr, "m2as: {}\nm2as: resuming from the previous checkpoint {} instead\n", latest_why, previous);
  }
  return *ck;
}

ResumeCheckpoint pick_resume_checkpoint(
    ProcessGroup& group, const std::string& path,
    const std::function<void(const std::string& bytes, const std::string& name)>& parse) {
  if (!group.distributed()) return pick_resume_checkpoint(path, parse);
  return {path, read_on_main(group, [&] { return pick_resume_checkpoint(path, parse).bytes; })};
}

}  // namespace m2as::trainers
