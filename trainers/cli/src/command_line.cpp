// The `m2as` command line (docs/design.md#interfaces): the table's commands as CLI11
// sub-commands, a mistyped command's nearest name, and exceptions turned into one-line messages
// and exit statuses.
#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <memory>

#include "m2as/core/error.h"
#include "m2as/core/interrupt.h"
#include "m2as/core/version.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/run/run_folder.h"

namespace m2as::trainers::cli {
namespace {

const char* const kExitCodesText =
    "Exit status: 0 done; 1 a run error (a file, a config key or a value found wrong: the message names it, nothing "
    "good is overwritten); 2 a usage error (the command line); 128+N stopped by signal N after writing a checkpoint "
    "(130 Ctrl-C, 143 SIGTERM: run the same command with --resume, not --force).";

// Levenshtein distance, for "did you mean".
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// A word where a sub-command is expected that names none: a one-line usage error with the nearest.
std::optional<std::string> unknown_subcommand(const CLI::App& app, int argc, char** argv) {
  const CLI::App* level = &app;
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return std::nullopt;  // options: CLI11 judges them
    const auto subs = level->get_subcommands([](const CLI::App*) { return true; });
    if (subs.empty()) return std::nullopt;
    const auto it = std::find_if(subs.begin(), subs.end(), [&](const CLI::App* s) { return s->get_name() == word; });
    if (it != subs.end()) {
      level = *it;
      continue;
    }
    std::vector<std::string> names;
    for (const auto* s : subs) names.push_back(s->get_name());
    const auto near = nearest_subcommand(*level, word);
    const std::string where = level == &app ? "m2as" : "m2as " + level->get_name();
    return fmt::format("unknown command '{}'{} ({} has: {})", word,
                       near ? fmt::format("; did you mean '{} {}'?", where, *near) : std::string(), where,
                       fmt::join(names, ", "));
  }
  return std::nullopt;
}

int usage_error(const std::string& what) {
  fmt::print(stderr, "m2as: {} (m2as --help lists the commands, m2as COMMAND --help their options)\n", what);
  return kExitUsageError;
}

// Every command of `table` as a sub-command of `app`, its action kept by name once chosen.
struct Defined {
  std::string name;
  CLI::App* app = nullptr;
  CommandAction action;
};
void define_commands(CLI::App& app, const std::vector<Command>& table, const std::string& prefix,
                     std::vector<Defined>& defined) {
  for (const auto& command : table) {
    auto* sub = app.add_subcommand(command.name, command.help);
    if (!command.subcommands.empty()) {
      sub->require_subcommand(1);
      define_commands(*sub, command.subcommands, prefix + command.name + " ", defined);
    } else {
      defined.push_back({prefix + command.name, sub, command.define(*sub)});
    }
  }
}

// The CLI11 application of the table (kept alive with the parsed actions, whose options live in it).
std::shared_ptr<CLI::App> make_app() {
  auto app = std::make_shared<CLI::App>(
      "m2as: learning active sensing with a perceived environment (M2VAE + multi-headed DQN)");
  app->require_subcommand(1);
  app->option_defaults()->always_capture_default();
  app->set_version_flag(
      "--version", fmt::format("m2as {} (commit {}), LibTorch {}", m2as::version(), m2as::git_commit(), TORCH_VERSION));
  app->footer(kExitCodesText);
  return app;
}

}  // namespace

std::optional<std::string> nearest_subcommand(const CLI::App& app, const std::string& word) {
  std::optional<std::string> best;
  size_t best_distance = std::max<size_t>(2, word.size() / 3) + 1;
  for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    const size_t d = edit_distance(word, sub->get_name());
    const bool prefix = sub->get_name().rfind(word, 0) == 0 && word.size() >= 2;
    if (prefix || d < best_distance) {
      best = sub->get_name();
      best_distance = prefix ? 0 : d;
    }
  }
  return best;
}

ParsedCommandLine parse_command_line(int argc, char** argv) {
  ParsedCommandLine out;
  out.app = make_app();
  auto& app = *out.app;
  std::vector<Defined> defined;
  define_commands(app, command_table(), "", defined);
  if (const auto unknown = unknown_subcommand(app, argc, argv)) {
    out.status = usage_error(*unknown);
    return out;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    out.status = app.exit(e);
    return out;
  } catch (const CLI::CallForAllHelp& e) {
    out.status = app.exit(e);
    return out;
  } catch (const CLI::CallForVersion& e) {
    out.status = app.exit(e);
    return out;
  } catch (const CLI::ParseError& e) {
    out.status = usage_error(e.what());
    return out;
  }
  for (auto& d : defined)
    if (d.app->parsed()) {
      out.command = d.name;
      out.action = d.action;
    }
  if (out.action)
    if (const auto error = out.action->usage_error(); !error.empty()) {
      out.action.reset();
      out.status = usage_error(error);
    }
  return out;
}

int run_command_line(int argc, char** argv) {
  const ParsedCommandLine parsed = parse_command_line(argc, argv);
  if (!parsed.action) return parsed.status;
  NewFolderGuard folder_guard(parsed.action->out_folder());
  try {
    parsed.action->run();
    folder_guard.dismiss();
    return 0;
  } catch (const Interrupted& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return 128 + e.signal();
  } catch (const Error& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return kExitRunError;
  } catch (const c10::Error& e) {
    fmt::print(stderr, "m2as: LibTorch error: {}\n", e.what_without_backtrace());
    return kExitRunError;
  } catch (const std::exception& e) {
    fmt::print(stderr, "m2as: {}\n", e.what());
    return kExitRunError;
  }
}

}  // namespace m2as::trainers::cli
