// The `mog` data set of docs/design.md#data-sets: the bimodal mixture of Gaussians of the FUSION paper
// (Korthals et al. 2019). Modality `a`: class c on the unit circle at θ_c, θ = linspace(0, 2π, 10)
// with the end point included (classes 0 and 9 coincide); modality `b`: a grid where 5, 6, 7 and
// 8, 0 coincide. Isotropic Gaussian noise, then per-dimension min-max normalisation to [0, 1].
#include "m2as/data/mog.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "m2as/core/error.h"

namespace m2as::data {

namespace {

constexpr int64_t kClasses = 10;

// Centres of modality `b` per class (docs/design.md#data-sets).
const double kCentresB[kClasses][2] = {
    {1.0, 0.25},      // 0 (with 8)
    {0.0, 0.5},       // 1
    {0.0, 1.0},       // 2
    {1.0 / 3, 0.25},  // 3
    {1.0 / 3, 0.75},  // 4
    {2.0 / 3, 0.5},   // 5 (with 6, 7)
    {2.0 / 3, 0.5},   // 6
    {2.0 / 3, 0.5},   // 7
    {1.0, 0.25},      // 8 (with 0)
    {1.0, 0.75},      // 9
};

// Each column to [0, 1] over all rows; a constant column becomes 0.
torch::Tensor min_max(const torch::Tensor& x) {
  const torch::Tensor lo = std::get<0>(x.min(0, true));
  const torch::Tensor range = std::get<0>(x.max(0, true)) - lo;
  return (x - lo) / torch::where(range > 0, range, torch::ones_like(range));
}

}  // namespace

std::pair<Dataset, Dataset> make_mog(const MogOptions& o) {
  const std::string where = "mog options";
  if (o.samples() <= 0) {
    throw Error(fmt::format("{}: 'samples': expected a positive integer, got {}", where, o.samples()));
  }
  if (!(o.noise_a() >= 0.0) || !std::isfinite(o.noise_a())) {
    throw Error(fmt::format("{}: 'noise_a': expected a finite sd >= 0, got {}", where, o.noise_a()));
  }
  if (!(o.noise_b() >= 0.0) || !std::isfinite(o.noise_b())) {
    throw Error(fmt::format("{}: 'noise_b': expected a finite sd >= 0, got {}", where, o.noise_b()));
  }
  if (!(o.test_fraction() >= 0.0 && o.test_fraction() <= 1.0)) {
    throw Error(fmt::format("{}: 'test_fraction': expected a number in [0, 1], got {}", where, o.test_fraction()));
  }

  // Everything below is drawn from this one generator, in this order: labels, noise of `a`,
  // noise of `b`, the seed of the split.
  at::Generator gen = at::make_generator<at::CPUGeneratorImpl>(o.seed());
  const auto f64 = torch::TensorOptions().dtype(torch::kDouble);
  const int64_t n = o.samples();
  const torch::Tensor labels = torch::randint(0, kClasses, {n}, gen, torch::kLong);

  const torch::Tensor theta = torch::linspace(0.0, 2.0 * M_PI, kClasses, f64);
  const torch::Tensor centres_a = torch::stack({theta.cos(), theta.sin()}, 1);  // [10, 2]
  const torch::Tensor centres_b = torch::from_blob(const_cast<double*>(&kCentresB[0][0]), {kClasses, 2}, f64).clone();

  torch::Tensor a = centres_a.index_select(0, labels) + torch::randn({n, 2}, gen, f64) * o.noise_a();
  torch::Tensor b = centres_b.index_select(0, labels) + torch::randn({n, 2}, gen, f64) * o.noise_b();

  Dataset all;
  all.modalities = {"a", "b"};
  all.inputs["a"] = min_max(a).to(torch::kFloat).contiguous();
  all.inputs["b"] = min_max(b).to(torch::kFloat).contiguous();
  all.labels = labels;
  all.validate("mog");

  const int64_t split_seed =
      torch::randint(std::numeric_limits<int64_t>::max(), {1}, gen, torch::kLong).item<int64_t>();
  return split_dataset(all, o.test_fraction(), static_cast<uint64_t>(split_seed));
}

}  // namespace m2as::data
