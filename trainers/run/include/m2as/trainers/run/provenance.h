// What produced a run folder (docs/design.md#run-folders): the m2as version and commit, the
// command line, the machine (LibTorch, threads, the BLAS really loaded) and every input with its
// size and SHA-256, kept as OUT/run.json.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace m2as::trainers {

/// One input of a run, recorded with its size and SHA-256 in run.json.
struct RunInput {
  /// What it is: "config", "vae", "checkpoint", "data/train.pt", …
  std::string role;
  std::string path;
};

/// The process's command line, as the `m2as` command received it (main() sets it; empty when
/// the library is called from other code).
void set_command_line(int argc, const char* const* argv);
const std::vector<std::string>& command_line();

/// SHA-256 of `bytes` as 64 lower-case hex digits (OpenSSL).
std::string sha256_hex(const std::string& bytes);
/// SHA-256 of a file; m2as::Error naming it when it cannot be read.
std::string sha256_file(const std::string& path);

/// What produced a run: {"m2as": {"version", "commit"}, "command": [...], "cwd", "host",
/// "started" (UTC, ISO 8601), "libtorch", "threads", "blas": {"library", "kind"},
/// "inputs": [{"role", "path", "bytes", "sha256"}]}.
nlohmann::json run_provenance(const std::vector<RunInput>& inputs, int threads);

/// Writes a run_provenance() record as OUT/run.json (atomically). A resumed run keeps the file's
/// first record and appends its own to its "resumes" list; another command writing into a folder
/// that a different command made (evaluate into a training run's folder) appends to "later".
void write_run_provenance(const std::string& out_dir, const nlohmann::json& record, bool resumed);
/// The same for a record made now.
void write_run_provenance(const std::string& out_dir, const std::vector<RunInput>& inputs, int threads, bool resumed);

}  // namespace m2as::trainers
