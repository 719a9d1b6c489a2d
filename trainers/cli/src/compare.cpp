// `m2as compare`: paired differences pooled over several evaluations (docs/design.md#metrics).
#include <fmt/format.h>

#include <algorithm>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/rl/evaluate_run.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::vector<std::string> evaluations;
  std::string reference = "dqn", out;
  std::vector<std::string> added;  // NAME=DIR,DIR,...

  // The --add options as (name, folders).
  std::vector<std::pair<std::string, std::vector<std::string>>> others() const {
    std::vector<std::pair<std::string, std::vector<std::string>>> out;
    for (const auto& a : added) {
      const auto eq = a.find('=');
      std::vector<std::string> dirs;
      std::string rest = a.substr(eq + 1);
      for (size_t start = 0; start <= rest.size();) {
        const auto comma = std::min(rest.find(',', start), rest.size());
        if (comma > start) dirs.push_back(rest.substr(start, comma - start));
        start = comma + 1;
      }
      out.emplace_back(a.substr(0, eq), dirs);
    }
    return out;
  }
};

}  // namespace

Command compare_command() {
  return {"compare",
          "pool the paired differences of several evaluation folders (runs of other seeds or M2VAEs) with two-stage "
          "bootstrap intervals (docs/design.md#metrics)",
          [](CLI::App& app) {
            auto o = std::make_shared<Options>();
            app.add_option("--evaluations", o->evaluations,
                           "evaluation folders of `m2as evaluate`, comma-separated, each with the reference and the "
                           "policies on the same episodes")
                ->delimiter(',')
                ->required();
            app.add_option("--reference", o->reference, "the policy every other one is compared with");
            app.add_option("--out", o->out, "folder for comparison.json and comparison.md")->required();
            app.add_option("--add", o->added,
                           "NAME=DIR,DIR,...: also compare the reference policy of these folders (one per run, in "
                           "the order of --evaluations) under NAME, e.g. a control setting's learnt team")
                ->check([](const std::string& v) {
                  const auto eq = v.find('=');
                  return eq == std::string::npos || eq == 0 || eq + 1 == v.size()
                             ? std::string("expected NAME=DIR,DIR,...")
                             : std::string();
                });
            CommandAction a;
            a.out_folder = [o] { return o->out; };
            a.run = [o] { fmt::print("{}", run_compare(o->evaluations, o->reference, o->out, o->others())); };
            return a;
          }};
}

}  // namespace m2as::trainers::cli
