// `m2as render-episode`: one episode of the perceived environment (docs/design.md#perceived-environment) played
// greedily by a trained policy, drawn frame by frame as docs/design.md#rendering asks — the robots travelling their
// shortest paths, the rays of the robots that observed, which modalities have seen each PoI and what each observation
// was worth (KL), and each PoI's class posterior under the checkpoint's naive-Bayes classifier
// (docs/design.md#evaluation) on its current embedding.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/arg.h>

namespace m2as::trainers {

/// Example: `RenderEpisodeOptions().policy("oracle").width(1200).video(false)`.
struct RenderEpisodeOptions {
  /// Who plays: any name of agents/policy_registry.h: `dqn` (the checkpoint's agent, greedy) or a
  /// baseline (`random` is seeded from the run's seed).
  TORCH_ARG(std::string, policy) = "dqn";
  /// Frame width in pixels, legend included (>= 200).
  TORCH_ARG(int, width) = 1000;
  /// Width of the legend panel (it holds the title: step, team return, path length); at most
  /// half the width.
  TORCH_ARG(int, legend_width) = 320;
  /// Also write DIR/episode.avi (MJPG) when OpenCV's videoio can; frames per second.
  TORCH_ARG(bool, video) = true;
  TORCH_ARG(double, fps) = 1.0;
  /// One line per frame on stderr.
  TORCH_ARG(bool, progress) = true;
  /// `--set` overrides of the run's world.*, env.* and evaluate.* keys (RLCheckpoint::restore),
  /// e.g. another map.
  TORCH_ARG(std::vector<std::string>, sets) = std::vector<std::string>{};
};

/// Plays one episode of the checkpoint's world (its config's `world` and `env` sections; one
/// world, reset with `seed`) and writes into `out_dir` (created if missing):
///  - frame_000.png (the start), frame_001.png … frame_T.png (after each of the T joint steps);
///  - episode.csv: `step,robot,modality,action,object,true_class,distance,kl,robot_reward,
///    team_reward,turn`, one row per observation (action `observe`) and per NOP a robot chose
///    (action `NOP`, no object): step from 1, true_class the PoI's class, distance in metres,
///    kl the raw KL of the embedding before and after, robot_reward the robot's own reward
///    (scale · KL − λ_d · distance, what it learns from with env.team_reward individual),
///    team_reward that of the whole joint step, turn the robot's place in the step's order with
///    env.decide_in_turn (1 decides first; 0 when the robots decide at once), which the frames'
///    titles also write ("in turn: 1 camera -> 3, 2 lidar -> NOP, …");
///  - the last frame marks every PoI [right] or [wrong: c] by the evaluation's classifier;
///  - episode.avi, the frames as an MJPG video, where OpenCV can write one (else a note on
///    stderr and no video).
/// Files are written to temporary names and renamed. m2as::Error naming the path for a missing
/// or unreadable checkpoint or a folder that cannot be created or written, and naming the
/// policy for an unknown one. The same checkpoint, seed and options give the same files.
void render_episode(const std::string& checkpoint, uint64_t seed, const std::string& out_dir,
                    const RenderEpisodeOptions& options = {});

}  // namespace m2as::trainers
