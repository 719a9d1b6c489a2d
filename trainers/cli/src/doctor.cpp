// `m2as doctor`: LibTorch version, threads and the BLAS really in use (docs/design.md#numerics).
#include <fmt/format.h>
#include <torch/torch.h>

#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/run/machine.h"

namespace m2as::trainers::cli {

Command doctor_command() {
  return {
      "doctor", "LibTorch version, threads and the BLAS really in use", [](CLI::App& app) {
        auto threads = std::make_shared<std::optional<int>>();
        app.add_option("--threads", *threads, "threads to measure with (default: LibTorch's)")->check(thread_count());
        CommandAction a;
        a.run = [threads] {
          if (*threads) torch::set_num_threads(**threads);
          fmt::print("{}", format_doctor(run_doctor()));
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
