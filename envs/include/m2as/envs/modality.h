// The sensing modalities of SPEC §1 (M = 3): each robot carries exactly one.
#pragma once

#include <array>
#include <string>

namespace m2as::envs {

enum class Modality { camera = 0, lidar = 1, proximity = 2 };

/// All modalities in their canonical order (camera, lidar, proximity), the order of the data
/// set's keys and of the DQN heads.
constexpr std::array<Modality, 3> kModalities = {Modality::camera, Modality::lidar, Modality::proximity};

/// "camera" / "lidar" / "proximity".
std::string modality_name(Modality m);
/// Parses a modality name; throws m2as::Error naming `where` for anything else.
Modality parse_modality(const std::string& name, const std::string& where);

}  // namespace m2as::envs
