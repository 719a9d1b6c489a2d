// Tests of trainers/cli: the table of `m2as` sub-commands and the command line parsed against it
// (docs/design.md#interfaces): every command is there with its help, a parsed command names its
// action and the folder it writes, usage errors the parser cannot see exit 2 before any work,
// and a mistyped command names the nearest one.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "m2as/trainers/cli/command.h"
#include "test_util.h"

using namespace m2as::trainers::cli;

namespace {

ParsedCommandLine parse(std::vector<std::string> args) {
  args.insert(args.begin(), "m2as");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  auto parsed = parse_command_line(static_cast<int>(argv.size()), argv.data());
  ::testing::internal::GetCapturedStdout();
  ::testing::internal::GetCapturedStderr();
  return parsed;
}

const std::string kConfig = std::string(M2AS_SOURCE_DIR) + "/configs/env.yaml";

}  // namespace

TEST(CommandTable, HoldsEveryCommandInTheOrderOfTheHelpEachWithItsLine) {
  std::vector<std::string> names;
  for (const auto& c : command_table()) {
    names.push_back(c.name);
    EXPECT_FALSE(c.help.empty()) << c.name;
    EXPECT_EQ(c.subcommands.empty(), static_cast<bool>(c.define)) << c.name;
  }
  EXPECT_EQ(names, (std::vector<std::string>{"doctor", "generate-data", "render-world", "pretrain", "export", "train",
                                             "evaluate", "experiment", "compare", "render-episode"}));
  const auto& exp = command_table()[4];
  ASSERT_EQ(exp.subcommands.size(), 2u);
  EXPECT_EQ(exp.subcommands[0].name, "vae");
  EXPECT_EQ(exp.subcommands[1].name, "policy");
}

TEST(CommandTable, AParsedCommandNamesItsActionAndTheFolderItWrites) {
  auto train = parse({"train", "--config", kConfig, "--vae", "v.pt", "--out", "runs/rl"});
  ASSERT_TRUE(train.action) << train.status;
  EXPECT_EQ(train.command, "train");
  EXPECT_EQ(train.action->out_folder(), "runs/rl");
  auto policy = parse({"export", "policy", "--checkpoint", "c.pt", "--out", "a/b/policy.pt"});
  ASSERT_TRUE(policy.action);
  EXPECT_EQ(policy.command, "export policy");
  EXPECT_EQ(policy.action->out_folder(), "a/b");
  auto world = parse({"render-world", "--config", kConfig, "--out", "world.png"});
  ASSERT_TRUE(world.action);
  EXPECT_EQ(world.action->out_folder(), "");  // the working folder: nothing to remove
  auto doctor = parse({"doctor"});
  ASSERT_TRUE(doctor.action);
  EXPECT_EQ(doctor.action->out_folder(), "");
}

TEST(CommandTable, UsageErrorsTheParserCannotSeeExitTwoBeforeAnyWork) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"train", "--config", kConfig, "--out", "o"},  // no --vae and no --resume
           {"generate-data", "--config", kConfig, "--dataset", "mog", "--out", "o"},
           {"evaluate", "--checkpoint", "c.pt", "--out", "o", "--policies", "dqn,bogus"},
           {"evaluate", "--checkpoint", "c.pt", "--out", "o", "--policies", ","},
           {"trian"},
           {"export", "polcy"},
           {"render-episode", "--checkpoint", "c.pt", "--out", "o", "--fps", "0"}}) {
    const auto parsed = parse(args);
    EXPECT_FALSE(parsed.action) << args[0];
    EXPECT_EQ(parsed.status, kExitUsageError) << args[0];
  }
  EXPECT_TRUE(parse({"train", "--config", kConfig, "--out", "o", "--resume"}).action);  // --resume needs no --vae
}

TEST(CommandTable, HelpAndVersionEndTheCommandLineWithStatusZero) {
  for (const auto& args : std::vector<std::vector<std::string>>{{"--help"}, {"--version"}, {"train", "--help"}}) {
    const auto parsed = parse(args);
    EXPECT_FALSE(parsed.action);
    EXPECT_EQ(parsed.status, 0) << args[0];
  }
  for (const auto& c : command_table()) {
    std::vector<std::string> args{c.name};
    if (!c.subcommands.empty()) args.push_back(c.subcommands[0].name);
    args.push_back("--help");
    EXPECT_EQ(parse(args).status, 0) << c.name;
  }
}

TEST(CommandTable, AMistypedCommandNamesTheNearestOne) {
  CLI::App app;
  for (const char* name : {"train", "pretrain", "evaluate", "export"}) app.add_subcommand(name);
  EXPECT_EQ(nearest_subcommand(app, "trian"), "train");
  EXPECT_EQ(nearest_subcommand(app, "evalute"), "evaluate");
  EXPECT_EQ(nearest_subcommand(app, "exp"), "export");  // a prefix
  EXPECT_FALSE(nearest_subcommand(app, "zzzzzz").has_value());
}
