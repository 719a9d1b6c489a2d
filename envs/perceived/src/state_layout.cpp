// The policy state's layout of docs/design.md#policy-state (see state_layout.h).
#include "m2as/envs/perceived/state_layout.h"

#include <cmath>

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::envs {

StateLayout::StateLayout(int candidates, int latent_dim, int num_modalities, bool include_sigma, bool include_visits,
                         bool include_entropy, bool include_legs, bool include_claims)
    : candidates_(candidates) {
  const int64_t I = candidates;
  auto add = [&](Field field, int64_t width) {
    const int64_t start = blocks_.empty() ? 0 : blocks_.back().start + I * blocks_.back().width;
    blocks_.push_back({field, width, start});
  };
  add(Field::kMean, latent_dim);
  add(Field::kDistance, 1);
  if (include_sigma) add(Field::kSigma, latent_dim);
  if (include_visits) add(Field::kVisits, num_modalities);
  if (include_entropy) add(Field::kEntropy, 1);
  if (include_claims) add(Field::kClaims, num_modalities);
  if (include_legs) add(Field::kLegs, I);
  std::vector<int64_t> slot, base, stride, offset;
  std::vector<uint8_t> pairwise;
  for (const Block& b : blocks_)
    for (int64_t i = 0; i < I; ++i)
      for (int64_t o = 0; o < b.width; ++o) {
        slot.push_back(i), base.push_back(b.start), stride.push_back(b.width), offset.push_back(o);
        pairwise.push_back(b.field == Field::kLegs);
      }
  dim_ = static_cast<int>(slot.size());
  slot_ = torch::tensor(slot), base_ = torch::tensor(base);
  stride_ = torch::tensor(stride), offset_ = torch::tensor(offset);
  pairwise_ = torch::tensor(std::vector<int64_t>(pairwise.begin(), pairwise.end())).to(torch::kBool);
}

const StateLayout::Block* StateLayout::block(Field field) const {
  for (const Block& b : blocks_)
    if (b.field == field) return &b;
  return nullptr;
}

std::vector<int64_t> StateLayout::block_widths() const {
  std::vector<int64_t> widths;
  for (const Block& b : blocks_) widths.push_back(b.width);
  return widths;
}

void StateLayout::write_slot(float* row, int slot, const SlotValues& values) const {
  for (const Block& b : blocks_) {
    float* out = row + b.start + slot * b.width;
    switch (b.field) {
      case Field::kMean:
        for (int64_t d = 0; d < b.width; ++d) out[d] = values.mu[d];
        break;
      case Field::kDistance:
        out[0] = static_cast<float>(values.distance);
        break;
      case Field::kSigma:
        for (int64_t d = 0; d < b.width; ++d) out[d] = std::exp(0.5f * values.logvar[d]);
        break;
      case Field::kVisits:
        for (int64_t m = 0; m < b.width; ++m) out[m] = (values.observed >> m) & 1 ? 1.f : 0.f;
        break;
      case Field::kEntropy:
        out[0] = static_cast<float>(values.entropy);
        break;
      case Field::kClaims:  // 0 when the batch is built; PerceivedEnv::claimed_states writes them
        break;
      case Field::kLegs:
        for (int64_t j = 0; j < b.width; ++j) out[j] = values.legs[j];
        break;
    }
  }
}

torch::Tensor StateLayout::permutation_columns(const torch::Tensor& perm) const {
  if (perm.dim() != 2 || perm.size(1) != candidates_)
    throw Error(fmt::format("state layout: slot permutations must be [B, {}], one of the {} slots per row", candidates_,
                            candidates_));
  const int64_t B = perm.size(0);
  auto expand = [&](const torch::Tensor& row) { return row.unsqueeze(0).expand({B, dim_}); };
  const auto p = perm.to(torch::kLong);
  // In the legs block the offset names a slot as well: entry (i, j) takes what (perm[i], perm[j]) held.
  const auto offset =
      torch::where(expand(pairwise_), p.gather(1, expand(offset_.clamp_max(candidates_ - 1))), expand(offset_));
  return expand(base_) + expand(stride_) * p.gather(1, expand(slot_)) + offset;
}

}  // namespace m2as::envs
