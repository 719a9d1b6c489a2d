// libFuzzer harness: a YAML config (trainers/run/config.h) parsed and read by each command's reader
// with its validation and unknown-key check: pretraining, data generation and RL training.
#include "fuzz_util.h"
#include "m2as/trainers/rl/rl_config.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/vae/pretrain_config.h"
#include "m2as/trainers/world/world_config.h"

namespace {

template <class Read>
void read_with(const std::string& path, Read read) {
  try {
    m2as::trainers::Config config = m2as::trainers::Config::load(path);
    read(config);
    config.resolved_yaml();
  } catch (const std::exception&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace m2as::trainers;
  const std::string path = m2as::fuzz::write_input("config.yaml", data, size);
  read_with(path, [](Config& c) { read_pretrain_config(c); });
  read_with(path, [](Config& c) { read_env_data_config(c); });
  read_with(path, [](Config& c) { read_rl_config(c); });
  return 0;
}
