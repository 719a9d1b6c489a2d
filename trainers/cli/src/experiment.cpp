// `m2as experiment`: a grid of settings × seeds trained, evaluated and reported over seeds.
#include <fmt/format.h>

#include <memory>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/experiment/experiment.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string config, out;
  bool report_only = false;
  std::vector<int64_t> seeds;
  std::optional<int> threads;
};

}  // namespace

Command experiment_command() {
  return {
      "experiment",
      "train and evaluate a grid of settings x seeds, then report over seeds (docs/active_sensing.md#experiments)",
      [](CLI::App& app) {
        auto o = std::make_shared<Options>();
        app.add_option("--config", o->config, "experiment file, e.g. experiments/learnt_team.yaml")->required();
        app.add_option("--out", o->out, "folder of the runs and the report (finished runs are skipped)")->required();
        app.add_flag("--report-only", o->report_only, "only write the report of the runs that have finished");
        app.add_option("--seeds", o->seeds, "training seeds, comma-separated (default: the experiment file's seeds)")
            ->delimiter(',')
            ->check(whole_number(0));
        app.add_option("--threads", o->threads, "LibTorch threads of every run (default: each setting's config)")
            ->check(thread_count());
        CommandAction a;
        a.out_folder = [o] { return o->out; };
        a.run = [o] {
          auto spec = read_experiment(o->config);
          if (!o->seeds.empty()) spec.seeds = o->seeds;
          if (o->threads)
            for (auto& s : spec.settings) s.sets.push_back(fmt::format("threads={}", *o->threads));
          if (o->report_only)
            fmt::print("{}", write_experiment_report(spec, o->out));
          else
            run_experiment(spec, o->out);
        };
        return a;
      }};
}

}  // namespace m2as::trainers::cli
