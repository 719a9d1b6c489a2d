// The combinatorics of docs/design.md#m2vae: the 2^M − 1 non-empty subsets of the modalities, their names,
// the weights w_S of the bound and the mutual pairs A ⊂ B with |A| = |B| − 1.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace m2as::torch_modules {

/// A subset of modalities as a bit mask: bit m set when modality m is a member.
using SubsetMask = uint32_t;

/// How the subset ELBOs are weighted: `kDerived` from the complete marginal joint
/// log-likelihood, w_S = 1 / (|S| · C(M, |S|)); `kUniform` w_S = 1 (the reference Keras code).
enum class Weighting { kDerived, kUniform };

/// All non-empty subsets of M modalities, by size, then lexicographically by member index:
/// for M = 3: {0}, {1}, {2}, {0,1}, {0,2}, {1,2}, {0,1,2}.
std::vector<SubsetMask> enumerate_subsets(int num_modalities);

/// Member indices in increasing order.
std::vector<int> subset_members(SubsetMask mask);

/// Number of members |S|.
int subset_size(SubsetMask mask);

/// Member names joined by `_` in modality order: `a_b`, `camera_lidar`.
std::string subset_name(SubsetMask mask, const std::vector<std::string>& names);

/// w_S of docs/design.md#m2vae (derived: 1/(|S| C(M,|S|)); uniform: 1).
double subset_weight(SubsetMask mask, int num_modalities, Weighting weighting);

/// Every pair (B, A) with A ⊂ B, |A| = |B| − 1 ≥ 1, ordered by B then A (enumerate order).
std::vector<std::pair<SubsetMask, SubsetMask>> mutual_pairs(int num_modalities);

}  // namespace m2as::torch_modules
