// libFuzzer harness: an RL checkpoint (trainers/rl/rl_checkpoint.h) read from a file and the run
// rebuilt from it, replay included, as `m2as train --resume`, `evaluate` and `export-policy` do.
#include "fuzz_util.h"
#include "m2as/trainers/rl/rl_checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  m2as::fuzz::with_and_without_crc_repair("checkpoint.pt", data, size, [](const std::string& path) {
    try {
      const auto ck = m2as::trainers::RLCheckpoint::read(path);
      m2as::trainers::TrainedRun run = ck.restore();
      m2as::envs::PerceivedEnv env = run.make_env(1);
      m2as::agents::ReplayBuffer replay(run.config.replay_options(env));
      ck.restore_rank(0, *run.agent, replay);
    } catch (const std::exception&) {
    }
  });
  return 0;
}
