// Subset combinatorics of docs/design.md#m2vae.
#include "m2as/torch_modules/subsets.h"

#include <algorithm>
#include <stdexcept>

namespace m2as::torch_modules {

std::vector<int> subset_members(SubsetMask mask) {
  std::vector<int> out;
  for (int m = 0; m < 32; ++m)
    if (mask & (1u << m)) out.push_back(m);
  return out;
}

int subset_size(SubsetMask mask) { return __builtin_popcount(mask); }

std::vector<SubsetMask> enumerate_subsets(int num_modalities) {
  if (num_modalities < 1 || num_modalities > 16)
    throw std::invalid_argument("enumerate_subsets: need 1..16 modalities");
  std::vector<SubsetMask> out;
  for (SubsetMask s = 1; s < (1u << num_modalities); ++s) out.push_back(s);
  std::stable_sort(out.begin(), out.end(), [](SubsetMask a, SubsetMask b) {
    if (subset_size(a) != subset_size(b)) return subset_size(a) < subset_size(b);
    return subset_members(a) < subset_members(b);
  });
  return out;
}

std::string subset_name(SubsetMask mask, const std::vector<std::string>& names) {
  std::string out;
  for (int m : subset_members(mask)) {
    if (m >= static_cast<int>(names.size()))
      throw std::invalid_argument("subset_name: member beyond the modality list");
    if (!out.empty()) out += '_';
    out += names[m];
  }
  return out;
}

static double binomial(int n, int k) {
  double r = 1.0;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

double subset_weight(SubsetMask mask, int num_modalities, Weighting weighting) {
  if (weighting == Weighting::kUniform) return 1.0;
  const int k = subset_size(mask);
  return 1.0 / (k * binomial(num_modalities, k));
}

std::vector<std::pair<SubsetMask, SubsetMask>> mutual_pairs(int num_modalities) {
  std::vector<std::pair<SubsetMask, SubsetMask>> out;
  const auto all = enumerate_subsets(num_modalities);
  for (SubsetMask b : all) {
    if (subset_size(b) < 2) continue;
    for (SubsetMask a : all)
      if ((a & b) == a && subset_size(a) == subset_size(b) - 1) out.emplace_back(b, a);
  }
  return out;
}

}  // namespace m2as::torch_modules
