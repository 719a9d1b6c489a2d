// `m2as render-episode`: one episode of a trained policy drawn frame by frame (docs/design.md#rendering).
#include <fmt/format.h>

#include <memory>

#include "commands.h"
#include "m2as/agents/policy_registry.h"
#include "m2as/trainers/cli/command.h"
#include "m2as/trainers/cli/options.h"
#include "m2as/trainers/evaluation/episode_seeds.h"
#include "m2as/trainers/rl/render_episode.h"

namespace m2as::trainers::cli {
namespace {

struct Options {
  std::string checkpoint, out, policy = "dqn";
  int64_t seed = static_cast<int64_t>(kFirstEvaluationSeed);
  int width = 1000;
  double fps = 1.0;
  bool no_video = false;
  std::optional<int> threads;
  std::vector<std::string> sets;
};

}  // namespace

Command render_episode_command() {
  return {"render-episode", "frames, episode.csv and a video of one greedy episode of a trained policy",
          [](CLI::App& app) {
            auto o = std::make_shared<Options>();
            app.add_option("--checkpoint", o->checkpoint, "checkpoint.pt of `m2as train`")->required();
            app.add_option("--seed", o->seed,
                           fmt::format("the episode's seed (evaluation seeds start at {})", kFirstEvaluationSeed))
                ->check(whole_number(0));
            app.add_option("--out", o->out, "folder for frame_NNN.png, episode.csv and episode.avi")->required();
            app.add_option("--policy", o->policy, "who plays: " + agents::policy_names_text())
                ->check(CLI::IsMember(agents::policy_names()));
            app.add_option("--width", o->width, "frame width in pixels")->check(whole_number(200, 20000));
            app.add_option("--fps", o->fps, "frames per second of episode.avi")->check(real_number(0, 240, true));
            app.add_option("--threads", o->threads, "LibTorch threads (default: the run's)")->check(thread_count());
            app.add_flag("--no-video", o->no_video, "write only the frames and episode.csv");
            app.add_option("--set", o->sets,
                           "override a world.*, env.* or evaluate.* key of the run: --set world.map=maps/office.yaml");
            CommandAction a;
            a.out_folder = [o] { return o->out; };
            a.run = [o] {
              auto sets = o->sets;
              if (o->threads) sets.push_back(fmt::format("threads={}", *o->threads));
              render_episode(
                  o->checkpoint, static_cast<uint64_t>(o->seed), o->out,
                  RenderEpisodeOptions().policy(o->policy).width(o->width).fps(o->fps).video(!o->no_video).sets(sets));
            };
            return a;
          }};
}

}  // namespace m2as::trainers::cli
