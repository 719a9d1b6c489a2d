// Training on several processes with PyTorch's own distributed engine (docs/design.md#distributed):
// a c10d TCPStore for the rendezvous (as torch.distributed's `env://`) and a ProcessGroupGloo for
// the collectives. Launched by torchrun, Slurm or environment variables set by hand; without
// them a ProcessGroup is a single process whose collectives return their input.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "m2as/trainers/run/config.h"

namespace m2as::trainers {

/// The config's `distributed.*` keys.
struct DistributedOptions {
  /// Seconds a collective (or the rendezvous) waits for the other ranks before it fails and names
  /// the ranks that did not answer.
  TORCH_ARG(double, timeout_seconds) = 60.0;
  /// Network interface Gloo uses (e.g. eth0); empty: $GLOO_SOCKET_IFNAME, else the address the
  /// host name resolves to (as torch.distributed does).
  TORCH_ARG(std::string, interface) = "";
  /// Compare a hash of the parameters of every rank after every pretraining step and every
  /// training round, and stop with an m2as::Error naming the rank that differs (a check for the
  /// data-parallel code and a tool for debugging; one small allreduce each).
  TORCH_ARG(bool, check_parameters) = false;
};

/// Reads the `distributed.*` keys (docs/design.md#distributed).
DistributedOptions read_distributed_options(Config& config);

/// Where this process stands, read from the launcher's environment variables: RANK, WORLD_SIZE,
/// LOCAL_RANK, MASTER_ADDR, MASTER_PORT (torchrun, or set by hand), else Slurm's SLURM_PROCID,
/// SLURM_NTASKS, SLURM_LOCALID with MASTER_ADDR / MASTER_PORT.
struct LaunchInfo {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  /// torchrun serves the store itself (TORCHELASTIC_USE_AGENT_STORE=True): every rank is a client,
  /// under the key prefix /worker/attempt_<TORCHELASTIC_RESTART_COUNT>.
  bool agent_store = false;
  int restart_count = 0;
  std::string launcher = "none";  ///< none | environment | torchrun | slurm

  /// m2as::Error naming the variable when one is missing, malformed or out of range.
  static LaunchInfo from_environment();
  bool distributed() const { return world_size > 1; }
  std::string describe() const;
};

/// The processes of one run. Collectives are in place, block, and every failure (a rank lost,
/// killed or silent past the timeout) is an m2as::Error naming the ranks that did not answer.
class ProcessGroup {
 public:
  /// One process: rank 0 of 1, every collective a no-op.
  ProcessGroup();
  /// Joins the run the environment describes (LaunchInfo::from_environment); a single process
  /// when it describes none.
  static ProcessGroup join(const DistributedOptions& options);
  static ProcessGroup join(const DistributedOptions& options, const LaunchInfo& launch);

  int rank() const;
  int world_size() const;
  bool is_main() const { return rank() == 0; }
  bool distributed() const { return world_size() > 1; }
  /// "rank 1/2: " for messages of a distributed run, "" otherwise.
  std::string tag() const;
  /// Added to every failure message (e.g. which checkpoint is kept and how to resume).
  void set_failure_note(std::string note);

  /// Sums every tensor over the ranks, in place; tensors of one dtype travel in a few flat buckets.
  void allreduce_sum(const std::vector<torch::Tensor>& tensors);
  /// Sums then divides by the world size (data-parallel gradients).
  void allreduce_mean(const std::vector<torch::Tensor>& tensors);
  /// Overwrites every tensor with root's.
  void broadcast(const std::vector<torch::Tensor>& tensors, int root = 0);
  /// Root's bytes on every rank.
  std::string broadcast_bytes(const std::string& bytes, int root = 0);
  /// On root: every rank's bytes by rank; elsewhere: empty.
  std::vector<std::string> gather_bytes(const std::string& bytes, int root = 0);
  void barrier();
  /// m2as::Error naming the ranks whose `tensors` differ from rank 0's in any bit (`what` says
  /// what they are, e.g. "the parameters after step 12").
  void check_equal(const std::vector<torch::Tensor>& tensors, const std::string& what);

 private:
  struct State;
  std::shared_ptr<State> s_;
};

/// The interrupt (core/interrupt.h) every rank agrees on at a safe point: the signal when any
/// rank received SIGINT or SIGTERM, else 0 (one small allreduce when distributed).
int agreed_interrupt(ProcessGroup& group);

/// `read` run on the main rank (e.g. a checkpoint file's bytes), its result on every rank; an
/// m2as::Error it throws is thrown on every rank.
std::string read_on_main(ProcessGroup& group, const std::function<std::string()>& read);

/// Whether this LibTorch has c10d with the Gloo backend (what `m2as doctor` reports).
bool gloo_available(std::string* detail = nullptr);

/// Rows [begin, end) of a global batch of `n` rows that `rank` of `world` takes: contiguous,
/// disjoint, sizes differing by at most one.
std::pair<int64_t, int64_t> shard_rows(int64_t n, int rank, int world);

}  // namespace m2as::trainers
