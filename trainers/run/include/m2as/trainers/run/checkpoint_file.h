// A run's LibTorch files on disk (docs/design.md#reliability): a checkpoint is serialised in
// memory and written atomically after the one it replaces is kept as its previous one, so a kill
// at any moment leaves both complete; --resume takes the latest, or the previous one when the
// latest does not read; TorchScript exports are written the same way.
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <functional>
#include <string>

#include "m2as/trainers/run/process_group.h"

namespace m2as::trainers {

/// Where the checkpoint before `path` is kept: OUT/checkpoint.pt -> OUT/checkpoint.previous.pt.
std::string previous_checkpoint_path(const std::string& path);

/// Writes the checkpoint `archive` to `path` atomically (core/atomic_file.h), after keeping the
/// checkpoint it replaces as previous_checkpoint_path(path) (a hard link, renamed into place), so
/// that a kill at any moment leaves `path` and its previous one complete. m2as::Error naming the
/// file and the reason (a full disk, say) leaves both as they were. Without `keep_previous`
/// (checkpoint.best.pt) only `path` is written.
void save_archive(torch::serialize::OutputArchive& archive, const std::string& path, bool keep_previous = true);

/// Writes a TorchScript module to `path` atomically; m2as::Error naming the path and `what`.
void save_module(const torch::jit::Module& module, const std::string& path, const std::string& what);

/// The checkpoint a --resume starts from: `path` when `parse(bytes, name)` accepts it, else the
/// previous one (docs/design.md#reliability), saying on stderr why the latest was passed over;
/// a damaged latest is moved aside to OUT/checkpoint.damaged.pt so that the next save does not
/// keep it as the previous one. m2as::Error naming both files when neither reads.
struct ResumeCheckpoint {
  std::string path;   ///< the file the bytes came from
  std::string bytes;  ///< its contents
};
ResumeCheckpoint pick_resume_checkpoint(
    const std::string& path, const std::function<void(const std::string& bytes, const std::string& name)>& parse);

/// The same, picked by the main rank of `group` and broadcast as bytes when distributed, so no
/// shared disk is needed.
ResumeCheckpoint pick_resume_checkpoint(
    ProcessGroup& group, const std::string& path,
    const std::function<void(const std::string& bytes, const std::string& name)>& parse);

}  // namespace m2as::trainers
