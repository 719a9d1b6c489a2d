// c10d rendezvous and Gloo collectives for data-parallel training (docs/design.md#distributed).
#include "m2as/trainers/run/process_group.h"

#include <fmt/format.h>

// Debian's LibTorch is built with Gloo (USE_C10D_GLOO), but its installed headers do not say so.
#define USE_C10D_GLOO 1
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/data/torch_file.h"

namespace m2as::trainers {
namespace {

constexpr int64_t kBucketBytes = 16 << 20;  // a few flat buffers per allreduce, not one call per tensor

const char* env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? v : nullptr;
}

int env_int(const char* name, int lo, int hi) {
  const char* v = env(name);
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v, &end, 10);
  if (errno != 0 || end == v || *end != '\0' || x < lo || x > hi)
    throw Error(
        fmt::format("distributed: environment variable {}='{}' is not an integer in [{}, {}]", name, v, lo, hi));
  return static_cast<int>(x);
}

std::string rank_list(const std::vector<int>& ranks) {
  std::string s = ranks.size() == 1 ? "rank " : "ranks ";
  for (size_t i = 0; i < ranks.size(); ++i) s += (i ? ", " : "") + std::to_string(ranks[i]);
  return s;
}

}  // namespace

DistributedOptions read_distributed_options(Config& c) {
  DistributedOptions o;
  o.timeout_seconds(c.get_double("distributed.timeout_seconds", o.timeout_seconds(), 1.0, 86400.0));
  o.interface(c.get_string("distributed.interface", o.interface()));
  o.check_parameters(c.get_bool("distributed.check_parameters", o.check_parameters()));
  return o;
}

int agreed_interrupt(ProcessGroup& group) {
  const int own = interrupt_signal();
  if (!group.distributed()) return own;
  auto flag = torch::tensor({static_cast<double>(own > 0)}, torch::kDouble);
  group.allreduce_sum({flag});
  return flag.item<double>() > 0 ? (own > 0 ? own : SIGTERM) : 0;
}

std::string read_on_main(ProcessGroup& group, const std::function<std::string()>& read) {
  if (!group.distributed()) return read();
  std::string result = "K";  // K + the result, or E + the error message
  if (group.is_main()) {
    try {
      result += read();
    } catch (const Error& e) {
      result = std::string("E") + e.what();
    }
  }
  result = group.broadcast_bytes(result);
  if (result.empty() || result[0] != 'K')
    throw Error(result.empty() ? std::string("distributed: the main rank sent nothing") : result.substr(1));
  return result.substr(1);
}

LaunchInfo LaunchInfo::from_environment() {
  LaunchInfo l;
  const bool torch_vars = env("WORLD_SIZE") || env("RANK");
  const bool slurm_vars = !torch_vars && env("SLURM_PROCID") && env("SLURM_NTASKS") && env("MASTER_ADDR");
  if (!torch_vars && !slurm_vars) return l;
  if (torch_vars) {
    for (const char* v : {"RANK", "WORLD_SIZE"})
      if (!env(v))
        throw Error(fmt::format("distributed: {} is set but {} is not (set RANK and WORLD_SIZE together)",
                                env("RANK") ? "RANK" : "WORLD_SIZE", v));
    l.world_size = env_int("WORLD_SIZE", 1, 65536);
    l.rank = env_int("RANK", 0, l.world_size - 1);
    l.local_rank = env("LOCAL_RANK") ? env_int("LOCAL_RANK", 0, 65535) : l.rank;
    l.launcher = env("TORCHELASTIC_RUN_ID") || env("TORCHELASTIC_RESTART_COUNT") ? "torchrun" : "environment";
  } else {
    l.world_size = env_int("SLURM_NTASKS", 1, 65536);
    l.rank = env_int("SLURM_PROCID", 0, l.world_size - 1);
    l.local_rank = env("SLURM_LOCALID") ? env_int("SLURM_LOCALID", 0, 65535) : 0;
    l.launcher = "slurm";
  }
  if (l.world_size > 1) {
    if (!env("MASTER_ADDR") || !env("MASTER_PORT"))
      throw Error(
          fmt::format("distributed: WORLD_SIZE={} needs MASTER_ADDR and MASTER_PORT (the address and port of "
                      "rank 0's store, e.g. MASTER_ADDR=127.0.0.1 MASTER_PORT=29500)",
                      l.world_size));
    l.master_addr = env("MASTER_ADDR");
    l.master_port = env_int("MASTER_PORT", 1, 65535);
  }
  const char* agent = env("TORCHELASTIC_USE_AGENT_STORE");
  l.agent_store = agent && std::string(agent) == "True";
  if (l.agent_store)
    l.restart_count = env("TORCHELASTIC_RESTART_COUNT") ? env_int("TORCHELASTIC_RESTART_COUNT", 0, 1 << 30) : 0;
  return l;
}

std::string LaunchInfo::describe() const {
  if (!distributed()) return "single process (no RANK / WORLD_SIZE in the environment)";
  return fmt::format("rank {} of {} (local rank {}), store {}:{} {}, launched by {}", rank, world_size, local_rank,
                     master_addr, master_port,
                     agent_store ? fmt::format("served by torchrun's agent (attempt {})", restart_count)
                                 : std::string(rank == 0 ? "served by this rank" : "served by rank 0"),
                     launcher);
}

std::pair<int64_t, int64_t> shard_rows(int64_t n, int rank, int world) {
  const int64_t base = n / world, extra = n % world;
  const int64_t begin = rank * base + std::min<int64_t>(rank, extra);
  return {begin, begin + base + (rank < extra ? 1 : 0)};
}

bool gloo_available(std::string* detail) {
  try {
    auto device = ::c10d::ProcessGroupGloo::createDeviceForInterface("lo");
    if (detail) *detail = "c10d with the Gloo backend (TCP transport)";
    return device != nullptr;
  } catch (const std::exception& e) {
    if (detail) *detail = "c10d is linked but Gloo cannot open a device: " + data::error_text(e);
    return false;
  }
}

struct ProcessGroup::State {
  LaunchInfo launch;
  DistributedOptions options;
  c10::intrusive_ptr<::c10d::Store> store;
  c10::intrusive_ptr<::c10d::ProcessGroupGloo> pg;
  std::string note;
  bool failed = false;

  std::string where() const { return fmt::format("rank {} of {}", launch.rank, launch.world_size); }

  // The ranks that do not answer: each survivor marks itself in the store, then waits a moment
  // for the others' marks. A lost store means its server is lost (rank 0 unless torchrun's agent).
  [[noreturn]] void fail(const std::string& what, const std::exception& e) {
    failed = true;
    std::string lost;
    const auto grace = std::chrono::milliseconds(
        static_cast<int64_t>(1000 * std::min(10.0, std::max(1.0, options.timeout_seconds() / 6))));
    try {
      store->setTimeout(grace);
      store->set(fmt::format("m2as/failed/{}", launch.rank), std::vector<uint8_t>{1});
      std::vector<int> missing;
      const auto deadline = std::chrono::steady_clock::now() + grace;
      do {
        missing.clear();
        for (int r = 0; r < launch.world_size; ++r)
          if (r != launch.rank && !store->check({fmt::format("m2as/failed/{}", r)})) missing.push_back(r);
        if (missing.empty()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      } while (std::chrono::steady_clock::now() < deadline);
      lost = missing.empty() ? "every rank reports the failure (a network problem?)"
                             : rank_list(missing) + " did not answer (lost, killed or stopped)";
    } catch (const std::exception&) {
      lost = launch.agent_store
                 ? "torchrun's store does not answer (the launcher is gone)"
                 : fmt::format("rank 0 did not answer (lost, killed or stopped; its store at {}:{} is gone)",
                               launch.master_addr, launch.master_port);
    }
    // The group's threads may still wait on the lost peer: leave it to the process's exit.
    if (pg) pg.release();
    if (store) store.release();
    throw Error(fmt::format("distributed: {}: {} failed: {} (Gloo: {}; timeout {} s){}", where(), what, lost,
                            data::error_text(e), options.timeout_seconds(), note.empty() ? "" : "; " + note));
  }

  // The Gloo group, or an m2as::Error once a collective has failed (the group is gone then).
  ::c10d::ProcessGroupGloo& group() {
    if (failed || !pg)
      throw Error(fmt::format("distributed: {}: a collective failed earlier; the process group is gone", where()));
    return *pg;
  }

  void wait(const c10::intrusive_ptr<::c10d::Work>& work, const std::string& what) {
    try {
      work->wait();
    } catch (const std::exception& e) {
      fail(what, e);
    }
  }
};

ProcessGroup::ProcessGroup() : s_(std::make_shared<State>()) {}

ProcessGroup ProcessGroup::join(const DistributedOptions& options) {
  return join(options, LaunchInfo::from_environment());
}

ProcessGroup ProcessGroup::join(const DistributedOptions& options, const LaunchInfo& launch) {
  ProcessGroup g;
  g.s_->launch = launch;
  g.s_->options = options;
  if (!launch.distributed()) return g;
  if (!(options.timeout_seconds() > 0))
    throw Error(fmt::format("key 'distributed.timeout_seconds': must be positive, got {}", options.timeout_seconds()));
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(1000 * options.timeout_seconds()));
  auto& s = *g.s_;
  try {
    ::c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(launch.master_port);
    so.isServer = !launch.agent_store && launch.rank == 0;
    so.numWorkers = launch.agent_store ? c10::nullopt : c10::optional<std::size_t>(launch.world_size);
    so.waitWorkers = false;  // who is missing is named below
    so.timeout = timeout;
    so.multiTenant = true;
    auto tcp = c10::make_intrusive<::c10d::TCPStore>(launch.master_addr, so);
    if (launch.agent_store)
      s.store = c10::make_intrusive<::c10d::PrefixStore>(fmt::format("/worker/attempt_{}", launch.restart_count), tcp);
    else
      s.store = tcp;
  } catch (const std::exception& e) {
    throw Error(fmt::format("distributed: {}: cannot reach the store at {}:{} within {} s: {}", s.where(),
                            launch.master_addr, launch.master_port, options.timeout_seconds(), data::error_text(e)));
  }
  // Every rank announces itself; a rank that never comes is named.
  std::vector<std::string> keys;
  for (int r = 0; r < launch.world_size; ++r) keys.push_back(fmt::format("m2as/joined/{}", r));
  try {
    s.store->set(keys[launch.rank], std::vector<uint8_t>{1});
    s.store->wait(keys, timeout);
  } catch (const std::exception& e) {
    std::vector<int> missing;
    try {
      for (int r = 0; r < launch.world_size; ++r)
        if (!s.store->check({keys[r]})) missing.push_back(r);
    } catch (const std::exception&) {
    }
    throw Error(
        fmt::format("distributed: {}: {} did not join within {} s at {}:{} (are all WORLD_SIZE={} processes "
                    "started, with the same MASTER_ADDR / MASTER_PORT?): {}",
                    s.where(), missing.empty() ? std::string("a rank") : rank_list(missing), options.timeout_seconds(),
                    launch.master_addr, launch.master_port, launch.world_size, data::error_text(e)));
  }
  try {
    auto gloo = ::c10d::ProcessGroupGloo::Options::create(timeout);
    std::string iface = options.interface();
    if (iface.empty() && env("GLOO_SOCKET_IFNAME")) iface = env("GLOO_SOCKET_IFNAME");
    gloo->devices.push_back(iface.empty() ? ::c10d::ProcessGroupGloo::createDefaultDevice()
                                          : ::c10d::ProcessGroupGloo::createDeviceForInterface(iface));
    gloo->threads = 1;
    s.pg = c10::make_intrusive<::c10d::ProcessGroupGloo>(c10::make_intrusive<::c10d::PrefixStore>("m2as/gloo", s.store),
                                                         launch.rank, launch.world_size, gloo);
  } catch (const std::exception& e) {
    throw Error(
        fmt::format("distributed: {}: cannot connect the Gloo process group (interface '{}'; set "
                    "distributed.interface or GLOO_SOCKET_IFNAME): {}",
                    s.where(), options.interface(), data::error_text(e)));
  }
  g.barrier();
  return g;
}

int ProcessGroup::rank() const { return s_->launch.rank; }
int ProcessGroup::world_size() const { return s_->launch.world_size; }
std::string ProcessGroup::tag() const {
  return distributed() ? fmt::format("rank {}/{}: ", rank(), world_size()) : std::string();
}
void ProcessGroup::set_failure_note(std::string note) { s_->note = std::move(note); }

void ProcessGroup::allreduce_sum(const std::vector<torch::Tensor>& tensors) {
  if (!distributed() || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  // Buckets of one dtype up to kBucketBytes, each one flat buffer and one call.
  std::map<c10::ScalarType, std::vector<std::vector<size_t>>> buckets;
  std::map<c10::ScalarType, int64_t> fill;
  for (size_t i = 0; i < tensors.size(); ++i) {
    const auto& t = tensors[i];
    if (!t.defined()) throw Error("distributed: allreduce of an undefined tensor");
    auto& list = buckets[t.scalar_type()];
    const int64_t bytes = t.numel() * static_cast<int64_t>(t.element_size());
    if (list.empty() || fill[t.scalar_type()] + bytes > kBucketBytes) {
      list.emplace_back();
      fill[t.scalar_type()] = 0;
    }
    list.back().push_back(i);
    fill[t.scalar_type()] += bytes;
  }
  for (auto& [type, list] : buckets)
    for (const auto& bucket : list) {
      std::vector<torch::Tensor> flat;
      for (size_t i : bucket) flat.push_back(tensors[i].reshape({-1}));
      std::vector<torch::Tensor> buffer{torch::cat(flat)};
      s_->wait(s_->group().allreduce(buffer), "allreduce");
      int64_t offset = 0;
      for (size_t i : bucket) {
        const auto& t = tensors[i];
        t.copy_(buffer[0].narrow(0, offset, t.numel()).view(t.sizes()));
        offset += t.numel();
      }
    }
}

void ProcessGroup::allreduce_mean(const std::vector<torch::Tensor>& tensors) {
  if (!distributed()) return;
  allreduce_sum(tensors);
  torch::NoGradGuard no_grad;
  for (const auto& t : tensors) t.div_(world_size());
}

void ProcessGroup::broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (!distributed() || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  std::map<c10::ScalarType, std::vector<size_t>> by_type;
  for (size_t i = 0; i < tensors.size(); ++i) by_type[tensors[i].scalar_type()].push_back(i);
  for (auto& [type, idx] : by_type) {
    std::vector<torch::Tensor> flat;
    for (size_t i : idx) flat.push_back(tensors[i].reshape({-1}));
    std::vector<torch::Tensor> buffer{torch::cat(flat)};
    ::c10d::BroadcastOptions o;
    o.rootRank = root;
    s_->wait(s_->group().broadcast(buffer, o), "broadcast");
    int64_t offset = 0;
    for (size_t i : idx) {
      tensors[i].copy_(buffer[0].narrow(0, offset, tensors[i].numel()).view(tensors[i].sizes()));
      offset += tensors[i].numel();
    }
  }
}

std::string ProcessGroup::broadcast_bytes(const std::string& bytes, int root) {
  if (!distributed()) return bytes;
  auto size = torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kLong);
  broadcast({size}, root);
  if (size.item<int64_t>() == 0) return {};
  auto data = torch::empty({size.item<int64_t>()}, torch::kUInt8);
  if (rank() == root) std::memcpy(data.data_ptr(), bytes.data(), bytes.size());
  std::vector<torch::Tensor> buffer{data};
  ::c10d::BroadcastOptions o;
  o.rootRank = root;
  s_->wait(s_->group().broadcast(buffer, o), "broadcast");
  return std::string(reinterpret_cast<const char*>(data.data_ptr()), static_cast<size_t>(data.numel()));
}

std::vector<std::string> ProcessGroup::gather_bytes(const std::string& bytes, int root) {
  if (!distributed()) return {bytes};
  constexpr int kSizeTag = 17, kDataTag = 18;
  if (rank() != root) {
    std::vector<torch::Tensor> size{torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kLong)};
    s_->wait(s_->group().send(size, root, kSizeTag), "send");
    if (bytes.empty()) return {};
    std::vector<torch::Tensor> data{torch::empty({static_cast<int64_t>(bytes.size())}, torch::kUInt8)};
    std::memcpy(data[0].data_ptr(), bytes.data(), bytes.size());
    s_->wait(s_->group().send(data, root, kDataTag), "send");
    return {};
  }
  std::vector<std::string> out(world_size());
  out[root] = bytes;
  for (int r = 0; r < world_size(); ++r) {
    if (r == root) continue;
    std::vector<torch::Tensor> size{torch::empty({1}, torch::kLong)};
    s_->wait(s_->group().recv(size, r, kSizeTag), fmt::format("receive from rank {}", r));
    if (size[0].item<int64_t>() == 0) continue;
    std::vector<torch::Tensor> data{torch::empty({size[0].item<int64_t>()}, torch::kUInt8)};
    s_->wait(s_->group().recv(data, r, kDataTag), fmt::format("receive from rank {}", r));
    out[r].assign(reinterpret_cast<const char*>(data[0].data_ptr()), static_cast<size_t>(data[0].numel()));
  }
  return out;
}

void ProcessGroup::check_equal(const std::vector<torch::Tensor>& tensors, const std::string& what) {
  if (!distributed()) return;
  uint64_t h = 1469598103934665603ull;  // FNV-1a over every byte
  for (const auto& t : tensors) {
    auto c = t.detach().contiguous();
    const auto* p = static_cast<const unsigned char*>(c.data_ptr());
    const size_t n = static_cast<size_t>(c.numel()) * c.element_size();
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  auto hashes = torch::zeros({world_size()}, torch::kLong);
  hashes[rank()] = static_cast<int64_t>(h);
  allreduce_sum({hashes});
  std::vector<int> differ;
  for (int r = 1; r < world_size(); ++r)
    if (hashes[r].item<int64_t>() != hashes[0].item<int64_t>()) differ.push_back(r);
  if (!differ.empty())
    throw Error(fmt::format("distributed: {}: {} of {} differ from rank 0's (distributed.check_parameters)",
                            s_->where(), what, rank_list(differ)));
}

void ProcessGroup::barrier() {
  if (!distributed()) return;
  s_->wait(s_->group().barrier(), "barrier");
}

}  // namespace m2as::trainers
