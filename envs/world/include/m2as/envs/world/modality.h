// The sensing modalities of docs/design.md#notation (M = 3): each robot carries exactly one.
#pragma once

#include <array>
#include <string>

#include "m2as/core/enum_names.h"

namespace m2as::envs {

enum class Modality { kCamera = 0, kLidar = 1, kProximity = 2 };

/// All modalities in their canonical order (camera, lidar, proximity), the order of the data
/// set's keys and of the DQN heads.
constexpr std::array<Modality, 3> kModalities = {Modality::kCamera, Modality::kLidar, Modality::kProximity};

/// "camera" / "lidar" / "proximity".
std::string modality_name(Modality m);
/// Parses a modality name; m2as::Error naming `where` for anything else.
Modality parse_modality(const std::string& name, const std::string& where);

}  // namespace m2as::envs

namespace m2as {
/// camera, lidar, proximity.
template <>
const EnumNames<envs::Modality>& enum_names<envs::Modality>();
}  // namespace m2as
