// `m2as render-episode`: frames, a CSV log and a video of one greedy episode
// (docs/design.md#rendering, on the perceived environment with the classifier of
// docs/design.md#metrics), drawn by an observer of the rollout.
#include "m2as/trainers/rl/render_episode.h"

#include <fmt/format.h>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>
#include <optional>
#include <regex>

#include "m2as/agents/policy_registry.h"
#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/envs/world/render.h"
#include "m2as/trainers/evaluation/rollout.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/run/config.h"
#include "m2as/trainers/run/provenance.h"
#include "m2as/trainers/run/run_folder.h"

namespace fs = std::filesystem;

namespace m2as::trainers {
namespace {

std::string frame_name(int i) { return fmt::format("frame_{:03d}.png", i); }

// What the frames accumulate over the episode: the paths driven, which modalities really
// observed each PoI (the visit bits also count PoIs a NOP gave up on), the step's KL per PoI.
struct EpisodeTrace {
  std::vector<std::vector<Eigen::Vector2d>> paths;  // per robot
  std::vector<int64_t> observed;                    // per PoI: bit m = modality m observed it
  std::vector<double> kl_this_step;                 // per PoI
  std::vector<std::optional<envs::Pose2>> sensor_poses;
  /// At the end only: per PoI, its final class (the belief's arg max; −1 before the end).
  std::vector<int64_t> final_class;
  /// env.decide_in_turn: the step's decisions in their order ("1 camera → 3, 2 lidar → NOP, …"); else empty.
  std::string order;
};

// Class posteriors of the PoIs, one vector per PoI sized as the class table (classes the
// classifier never saw get 0); empty when the classifier has more classes. The environment's
// class belief when it has one (each PoI's class filter: the prior before any observation), else the joint classifier
// on the current means.
std::vector<std::vector<double>> class_probabilities(const envs::PerceivedEnv& env,
                                                     const torch_modules::GaussianNaiveBayes& gnb) {
  const auto belief = env.class_log_belief(0);
  const auto p = (belief.defined() ? belief.exp() : gnb.predict_proba(env.mu(0))).to(torch::kDouble).contiguous();
  const int N = static_cast<int>(p.size(0)), C = static_cast<int>(p.size(1));
  const int classes = env.world(0).classes.size();
  std::vector<std::vector<double>> out(N);
  if (C > classes) return out;
  const auto a = p.accessor<double, 2>();
  for (int n = 0; n < N; ++n) {
    out[n].assign(classes, 0.0);
    for (int c = 0; c < C; ++c) out[n][c] = a[n][c];
  }
  return out;
}

cv::Mat draw_frame(const envs::PerceivedEnv& env, const torch_modules::GaussianNaiveBayes& gnb,
                   const EpisodeTrace& trace, const std::vector<std::string>& letters, int step,
                   envs::RenderOptions base) {
  const envs::World& w = env.world(0);
  std::vector<std::string> labels(w.num_objects());
  for (int n = 0; n < w.num_objects(); ++n) {
    std::string s = std::to_string(n);
    if (trace.observed[n] != 0) {
      s += ":";
      for (size_t m = 0; m < letters.size(); ++m)
        if (trace.observed[n] & (int64_t{1} << m)) s += " " + letters[m];
    }
    if (trace.kl_this_step[n] > 0) s += fmt::format(" +{:.2f}", trace.kl_this_step[n]);
    if (n < static_cast<int>(trace.final_class.size()) && trace.final_class[n] >= 0)
      s += trace.final_class[n] == w.objects[n].class_id ? " [right]"
                                                         : fmt::format(" [wrong: {}]", trace.final_class[n]);
    labels[n] = s;
  }
  std::vector<envs::Rgb> colours;
  for (const auto& r : w.robots) colours.push_back(envs::modality_colour(r.modality));
  const auto& stats = env.stats(0);
  std::string title = fmt::format("step {}  return {:.2f}  path {:.1f} m", step, stats.team_return, stats.path_length);
  if (!trace.order.empty()) title += "\nin turn: " + trace.order;
  if (!trace.final_class.empty()) {
    int right = 0;
    for (int n = 0; n < w.num_objects(); ++n) right += trace.final_class[n] == w.objects[n].class_id;
    title += fmt::format("\nend: {} of {} PoIs classified right", right, w.num_objects());
  }
  return envs::render_world(w, base.paths(trace.paths)
                                   .path_colours(colours)
                                   .sensor_poses(trace.sensor_poses)
                                   .object_labels(labels)
                                   .object_probabilities(class_probabilities(env, gnb))
                                   .title(title));
}

// Removes frame_NNN.png files of an earlier, longer episode in the same folder.
void remove_stale_frames(const std::string& out_dir, int last) {
  static const std::regex pattern("frame_([0-9]{3,})\\.png");
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out_dir, ec)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (std::regex_match(name, m, pattern) && std::stoll(m[1].str()) > last) fs::remove(entry.path(), ec);
  }
}

// The frames as an MJPG .avi (OpenCV's built-in writer first, then any backend); written to a
// temporary name and renamed. Returns false, with the reason, where no writer opens.
bool write_video(const std::vector<cv::Mat>& frames, const std::string& path, double fps, std::string& why) {
  if (frames.empty()) {
    why = "no frames";
    return false;
  }
  bool opened = false;
  try {
    write_atomically(path, [&](const std::string& tmp) {
      const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
      cv::VideoWriter writer;
      try {
        if (!writer.open(tmp, cv::CAP_OPENCV_MJPEG, fourcc, fps, frames.front().size()))
          writer.open(tmp, cv::CAP_ANY, fourcc, fps, frames.front().size());
      } catch (const cv::Exception& e) {
        why = e.what();
      }
      if (!writer.isOpened()) throw Error(why.empty() ? "OpenCV's videoio cannot open an MJPG writer" : why);
      opened = true;
      for (const auto& f : frames) writer.write(f);
      writer.release();
    });
  } catch (const Error& e) {
    if (opened) throw;
    why = e.what();
    return false;
  }
  return true;
}

// Observer: draws a frame at the start and after every joint step, and logs every observation.
class EpisodeRecorder : public RolloutObserver {
 public:
  EpisodeRecorder(const torch_modules::GaussianNaiveBayes& gnb, std::vector<std::string> letters,
                  envs::RenderOptions base, std::string out_dir, const RenderEpisodeOptions& o, uint64_t seed)
      : gnb_(gnb),
        letters_(std::move(letters)),
        base_(std::move(base)),
        out_dir_(std::move(out_dir)),
        o_(o),
        seed_(seed) {}

  void on_reset(const envs::PerceivedEnv& env, int) override {
    const int K = env.num_robots(), N = env.num_objects();
    trace_.paths.assign(K, {});
    for (int k = 0; k < K; ++k) trace_.paths[k].push_back(env.world(0).robots[k].pose.position);
    trace_.observed.assign(N, 0);
    trace_.kl_this_step.assign(N, 0.0);
    trace_.sensor_poses.assign(K, std::nullopt);
    trace_.final_class.clear();
    if (class_probabilities(env, gnb_).front().empty())
      fmt::print(stderr, "render-episode: the classifier has more classes than the world's table; no class bars\n");
    emit(env, 0, fmt::format("start of seed {} ({} robots, {} PoIs, policy {})", seed_, K, N, o_.policy()));
  }

  void on_step(const envs::PerceivedEnv& env, const RolloutStep& s) override {
    steps_ = static_cast<int>(s.step);
    const double team = s.result.team_reward[0].item<double>();
    std::fill(trace_.kl_this_step.begin(), trace_.kl_this_step.end(), 0.0);
    std::fill(trace_.sensor_poses.begin(), trace_.sensor_poses.end(), std::nullopt);
    std::string what;
    const envs::World& w = env.world(0);
    // The robots that decided this step and chose NOP (action I): a row each, with no PoI.
    const auto rows = s.rows.accessor<int64_t, 1>();
    const auto actions = s.actions.accessor<int64_t, 1>();
    // Deciding in turn: each deciding robot's place in the step's order (the rows are in robot order), else 0.
    const bool in_turn = env.options().decide_in_turn();
    std::vector<int> turn(env.num_robots(), 0);
    for (int64_t j = 0; j < s.rows.numel(); ++j)
      if (in_turn) turn[rows[j] % env.num_robots()] = static_cast<int>(j) + 1;
    trace_.order.clear();
    for (int64_t j = 0; j < s.rows.numel(); ++j) {
      const int robot = static_cast<int>(rows[j] % env.num_robots());
      const auto modality = envs::modality_name(w.robots[robot].modality);
      if (in_turn) {
        const auto& events = env.last_events(0);
        const auto it = std::find_if(events.begin(), events.end(), [&](const auto& e) { return e.robot == robot; });
        const bool observed = it != events.end() && it->object >= 0;
        trace_.order += fmt::format("{}{} {} -> {}", j == 0 ? "" : ", ", j + 1, modality,
                                    observed ? std::to_string(it->object) : std::string("NOP"));
      }
      if (actions[j] == env.num_candidates())
        csv_ += fmt::format("{},{},{},NOP,,,0,0,{},{},{}\n", s.step, robot, modality,
                            s.result.robot_reward[rows[j]].item<double>(), team, turn[robot]);
    }
    for (const auto& ev : env.last_events(0)) {
      const auto modality = envs::modality_name(w.robots[ev.robot].modality);
      if (ev.object < 0) continue;
      auto& path = trace_.paths[ev.robot];
      for (const auto& p : ev.path)
        if (path.empty() || (path.back() - p).norm() > 1e-9) path.push_back(p);
      trace_.observed[ev.object] |= int64_t{1} << env.head_of(ev.robot);
      trace_.kl_this_step[ev.object] += ev.kl;
      // Where it sensed from: its new pose, moved onto the standoff circle facing the PoI.
      trace_.sensor_poses[ev.robot] = envs::observation_pose(w, ev.object, w.robots[ev.robot].pose.position);
      csv_ += fmt::format("{},{},{},observe,{},{},{},{},{},{},{}\n", s.step, ev.robot, modality, ev.object,
                          w.objects[ev.object].class_id, ev.distance, ev.kl,
                          s.result.robot_reward[ev.robot].item<double>(), team, turn[ev.robot]);
      what += fmt::format("{}{} -> PoI {} ({:.2f} m, KL {:.3f})", what.empty() ? "" : "; ", modality, ev.object,
                          ev.distance, ev.kl);
    }
    emit(env, steps_, fmt::format("step {}: {}; team reward {:.3f}", s.step, what.empty() ? "all NOP" : what, team));
  }

  // The last frame again, marking which PoIs ended classified right (the arg max of the final class belief, as
  // docs/design.md#metrics scores them; the joint classifier on the final embeddings without a belief).
  void on_end(const envs::PerceivedEnv& env, int) override {
    const auto belief = env.class_log_belief(0);
    const auto pred = belief.defined() ? belief.argmax(1) : gnb_.predict(env.mu(0));
    trace_.final_class.assign(env.num_objects(), -1);
    for (int n = 0; n < env.num_objects(); ++n) trace_.final_class[n] = pred[n].item<int64_t>();
    if (o_.video() && !frames_.empty()) frames_.pop_back();
    int right = 0;
    for (int n = 0; n < env.num_objects(); ++n) right += trace_.final_class[n] == env.world(0).objects[n].class_id;
    emit(env, steps_, fmt::format("end: {} of {} PoIs classified right", right, env.num_objects()));
  }

  const std::string& csv() const { return csv_; }
  const std::vector<cv::Mat>& frames() const { return frames_; }
  int steps() const { return steps_; }

 private:
  void emit(const envs::PerceivedEnv& env, int step, const std::string& what) {
    cv::Mat f = draw_frame(env, gnb_, trace_, letters_, step, base_);
    if (base_.height() == 0) base_.height(f.rows);  // every frame the same size (the video needs it)
    const std::string path = (fs::path(out_dir_) / frame_name(step)).string();
    write_image(f, path);
    if (o_.video()) frames_.push_back(f);
    if (o_.progress()) fmt::print(stderr, "render-episode: {}: {}\n", path, what);
  }

  const torch_modules::GaussianNaiveBayes& gnb_;
  std::vector<std::string> letters_;
  envs::RenderOptions base_;
  std::string out_dir_;
  const RenderEpisodeOptions& o_;
  uint64_t seed_;
  EpisodeTrace trace_;
  std::vector<cv::Mat> frames_;
  std::string csv_ = "step,robot,modality,action,object,true_class,distance,kl,robot_reward,team_reward,turn\n";
  int steps_ = 0;
};

}  // namespace

void render_episode(const std::string& checkpoint, uint64_t seed, const std::string& out_dir,
                    const RenderEpisodeOptions& o) {
  if (!(o.fps() > 0.0)) throw Error(fmt::format("render-episode: fps: expected a positive number, got {}", o.fps()));
  const auto run = RLCheckpoint::read(checkpoint).restore(o.sets());
  const auto& cfg = run.config;
  torch::set_num_threads(cfg.threads);
  auto policy = agents::make_policy(o.policy(), agents::PolicyContext()
                                                    .network(run.agent->online())
                                                    .seed(cfg.seed)
                                                    .threshold(cfg.evaluate.mia_threshold())
                                                    .travel_cost(cfg.env.travel_cost())
                                                    .reward_scale(cfg.env.reward_scale()));
  auto env = run.make_env(1);

  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir))
    throw Error(fmt::format("{}: cannot create the folder: {}", out_dir, ec ? ec.message() : "not a directory"));

  env.record_paths(true);
  std::vector<std::string> letters;
  for (const auto& name : run.vae->modality_names())
    letters.push_back(std::string(1, static_cast<char>(std::toupper(static_cast<unsigned char>(name.at(0))))));

  const auto base = envs::RenderOptions().width(o.width()).legend_width(std::min(o.legend_width(), o.width() / 2));
  EpisodeRecorder recorder(run.classifier, letters, base, out_dir, o, seed);
  play(env, *policy, {seed}, 1, {&recorder});
  write_file_atomic((fs::path(out_dir) / "episode.csv").string(), recorder.csv());
  write_run_provenance(out_dir, {{"checkpoint", checkpoint}}, cfg.threads, false);
  remove_stale_frames(out_dir, recorder.steps());

  std::string video = "no video";
  if (o.video()) {
    const std::string path = (fs::path(out_dir) / "episode.avi").string();
    std::string why;
    if (write_video(recorder.frames(), path, o.fps(), why))
      video = path;
    else
      fmt::print(stderr, "render-episode: no video ({}); the frames are the episode\n", why);
  }
  const auto& stats = env.stats(0);
  fmt::print(stderr, "render-episode: {} steps, {} observations, path {:.2f} m, team return {:.4f}; {} frames, {}\n",
             stats.steps, stats.observations, stats.path_length, stats.team_return, recorder.steps() + 1, video);
}

}  // namespace m2as::trainers
