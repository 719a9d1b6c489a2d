// The YAML of the 2D environment (docs/design.md#world) and of its data set (docs/design.md#data-sets `env`), mapped
// onto envs::WorldOptions and envs::EnvDataOptions in this one place (docs/design.md#interfaces: library users never
// need YAML). Keys, under `world` (defaults are the option structs' defaults; configs/env.yaml writes them all out):
//
//   map: ""                          ROS map_server YAML; empty: a procedural map. A relative
//                                    path is relative to the working directory (not to the
//                                    config file), as the command line's paths are.
//   generator: {width, height, resolution, wall_thickness, min_room_size, door_width, obstacles,
//               obstacle_min_size, obstacle_max_size, round_obstacle_fraction, robot_radius}
//               (generator.robot_radius defaults to robots.radius)
//   objects: {count, size_min, size_max, edgy_size_scale, object_clearance, wall_clearance,
//             class_ids: [..], max_attempts}
//   robots: {modalities: [camera, lidar, proximity], radius, object_clearance, robot_clearance,
//            max_attempts}
//   observation: {standoff, position_noise, heading_noise}
//   sensors: camera: {width, fov, max_range, shading: flat|surface_distance|lambert,
//                     attenuation, ambient, wall_colour: [r, g, b], background: [r, g, b], noise}
//            lidar: {beams, fov, max_range, noise}
//            proximity: {beams, fov, max_range, wall_reflectivity, no_hit, noise}
//            (angles in radians, distances in metres)
//   distance_scale: 0                metres; 0: the map's diagonal
//   colours: {name: [r, g, b]}       each channel in [0, 1]
//   materials: {name: reflectivity}  in [0, 1]
//   classes: [{name, colour, shape: round|edgy, material}, ...]
//
// `colours`, `materials` and `classes` each replace the default (docs/design.md#world's table) when given,
// so the resolved config shows the whole table in use.
#pragma once

#include <string>

#include "m2as/envs/perceived/env_data.h"
#include "m2as/envs/world/world.h"
#include "m2as/trainers/run/config.h"

namespace m2as::trainers {

/// Reads every key under `prefix` (range checks through Config, the class table's names and
/// the cross-field checks of WorldOptions::validate), throwing m2as::Error that names the file
/// and the full key, e.g. `configs/env.yaml: key 'world.classes[2].colour': unknown colour
/// 'blue' (known: green, red)`. Does not check for unknown keys (the caller does, once).
envs::WorldOptions read_world_options(Config& config, const std::string& prefix = "world");

/// What `m2as generate-data --config` makes.
struct EnvDataConfig {
  envs::WorldOptions world;
  envs::EnvDataOptions data;
  /// The configuration as read (world and data sections), defaults included.
  std::string resolved_yaml;
};

/// `data: {dataset: env, samples, test_fraction, seed (default: the top-level seed),
/// generate: {worlds, balanced, max_world_failures}}` plus the `world` section, then rejects
/// unknown keys under `world` and `data`. Other sections (model, train, eval, ...) belong to
/// `m2as pretrain` and are left alone, as is `data.dir` (pretrain's input folder). The keys
/// under `data.generate` are read only here (pretrain ignores them, and `world`).
EnvDataConfig read_env_data_config(Config& config);

/// read_world_options, then rejects unknown keys under `world` (for commands that read only the
/// world, as `m2as render-world`).
envs::WorldOptions read_world_section(Config& config);

}  // namespace m2as::trainers
