// The shifted Fibonacci lattice rule of docs/design.md#expected-gains (see lattice.h).
#include "m2as/envs/perceived/lattice.h"

#include <cmath>
#include <cstdint>
#include <tuple>
#include <utility>

#include <fmt/format.h>

#include "m2as/core/error.h"

namespace m2as::envs {

torch::Tensor lattice_normal(int n, const torch::Tensor& shift) {
  // The Fibonacci lattice: n = F_k points (i / n, i · F_{k−1} / n) mod 1, the rank-1 lattice of
  // the lowest discrepancy in two dimensions (Niederreiter 1992, §5), shifted by `shift` mod 1
  // (Cranley & Patterson 1976) and mapped through the normal quantile z = √2 erfinv(2u − 1).
  int64_t previous = 1, current = 2;
  while (current < n) std::tie(previous, current) = std::make_pair(current, previous + current);
  if (n < 3 || current != n)
    throw Error(
        fmt::format("lattice rule: {} points is not a Fibonacci number >= 3 (e.g. 144, 233, 377, 610, 987)", n));
  if (shift.numel() != 2) throw Error("lattice rule: the shift must have two values");
  auto i = torch::arange(n, torch::kDouble);
  auto u = torch::stack({i / n, (i * static_cast<double>(previous)).remainder(n) / n}, 1);
  u = (u + shift.to(torch::kDouble).view({1, 2})).remainder(1.0);
  return (2.0 * u - 1.0).erfinv() * std::sqrt(2.0);
}

}  // namespace m2as::envs
