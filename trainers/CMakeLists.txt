# trainers/: the layer that reads configs, writes run folders and prints progress, in rooms that
# are CMake targets of their own, so the build keeps the layering a reader sees (each room links
# only the rooms below it):
#   run         config files, process group, run folder, provenance, checkpoint files, metrics, RunSession
#   plot        PNG charts
#   evaluation  the rollout loop, statistics, decision metrics, the policy evaluator, reports
#   world       the world's YAML, generate-data, render-world
#   vae         pretraining the M²VAE (config, loop, checkpoint, evaluation, class belief, export)
#   rl          RL training (config, learner, round metrics, checkpoint, export, train, evaluate, render)
#   experiment  settings × seeds trained, evaluated and reported
#   cli         the `m2as` command: a table of sub-commands, one file each
function(m2as_room name room)
  m2as_library(${name} trainers/${room} ${ARGN})
endfunction()

m2as_room(m2as_trainers_run run
  run/src/config.cpp run/src/process_group.cpp run/src/run_folder.cpp run/src/provenance.cpp
  run/src/machine.cpp run/src/checkpoint_file.cpp run/src/metrics_log.cpp run/src/progress.cpp
  run/src/run_session.cpp)
target_link_libraries(m2as_trainers_run PUBLIC m2as_data m2as_core torch fmt::fmt yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto)

m2as_room(m2as_trainers_plot plot plot/src/plot.cpp)
target_link_libraries(m2as_trainers_plot PUBLIC torch PRIVATE m2as_core m2as_opencv fmt::fmt)

m2as_room(m2as_trainers_evaluation evaluation
  evaluation/src/episode_seeds.cpp evaluation/src/rollout.cpp evaluation/src/statistics.cpp
  evaluation/src/decision_metrics.cpp evaluation/src/policy_evaluation.cpp evaluation/src/evaluation_report.cpp)
target_link_libraries(m2as_trainers_evaluation PUBLIC m2as_agents m2as_perceived_env m2as_data nlohmann_json::nlohmann_json
  PRIVATE m2as_core fmt::fmt)

m2as_room(m2as_trainers_world world world/src/world_config.cpp world/src/generate_data.cpp world/src/render_world.cpp)
target_link_libraries(m2as_trainers_world PUBLIC m2as_trainers_run m2as_perceived_env PRIVATE m2as_opencv)

m2as_room(m2as_trainers_vae vae
  vae/src/pretrain_config.cpp vae/src/pretrain.cpp vae/src/vae_checkpoint.cpp vae/src/vae_evaluation.cpp
  vae/src/class_belief_fit.cpp vae/src/vae_export.cpp)
target_link_libraries(m2as_trainers_vae PUBLIC m2as_trainers_run m2as_torch_modules m2as_perceived_env m2as_data
  PRIVATE m2as_trainers_plot)

m2as_room(m2as_trainers_rl rl
  rl/src/rl_config.cpp rl/src/learner.cpp rl/src/slot_permutation.cpp rl/src/round_metrics.cpp
  rl/src/training_plots.cpp rl/src/rl_checkpoint.cpp rl/src/policy_export.cpp rl/src/train.cpp
  rl/src/evaluate_run.cpp rl/src/render_episode.cpp rl/src/curiosity_probe.cpp)
target_link_libraries(m2as_trainers_rl PUBLIC m2as_trainers_vae m2as_trainers_evaluation m2as_trainers_world
  m2as_trainers_plot m2as_trainers_run m2as_agents PRIVATE m2as_opencv)

m2as_room(m2as_trainers_experiment experiment experiment/src/experiment.cpp)
target_link_libraries(m2as_trainers_experiment PUBLIC m2as_trainers_rl PRIVATE m2as_trainers_plot)

m2as_room(m2as_trainers_cli cli
  cli/src/options.cpp cli/src/command_table.cpp cli/src/command_line.cpp cli/src/doctor.cpp
  cli/src/generate_data.cpp cli/src/render_world.cpp cli/src/pretrain.cpp cli/src/export.cpp cli/src/train.cpp
  cli/src/evaluate.cpp cli/src/compare.cpp cli/src/experiment.cpp cli/src/render_episode.cpp)
target_link_libraries(m2as_trainers_cli PUBLIC m2as_trainers_experiment CLI11::CLI11)

# m2as_trainers: every room, for LibTorch users who link the whole layer.
add_library(m2as_trainers INTERFACE)
target_link_libraries(m2as_trainers INTERFACE m2as_trainers_run m2as_trainers_plot m2as_trainers_evaluation
  m2as_trainers_world m2as_trainers_vae m2as_trainers_rl m2as_trainers_experiment m2as_trainers_cli)

add_executable(m2as_cli cli/main.cpp)
set_target_properties(m2as_cli PROPERTIES OUTPUT_NAME m2as)
target_link_libraries(m2as_cli PRIVATE m2as_trainers_cli)
target_precompile_headers(m2as_cli REUSE_FROM m2as_pch_exe)
