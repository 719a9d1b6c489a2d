// The quasi-Monte-Carlo rule of docs/design.md#expected-gains: a shifted Fibonacci lattice mapped to the 2-D standard
// normal, the draws of the belief gains' lattice estimate (PerceivedEnv::expected_gains).
#pragma once

#include <torch/torch.h>

namespace m2as::envs {

/// The shifted Fibonacci lattice rule for the 2-D standard normal: n points (n a Fibonacci
/// number) of a rank-1 lattice in the unit square, shifted by `shift` [2] mod 1 and mapped through
/// the normal quantile, double [n, 2]. Their mean of f estimates E[f(ε)], ε ~ N(0, I₂), with an
/// error that falls faster than random draws' 1/√n, also for the near piecewise-constant gains of
/// docs/design.md#expected-gains; another shift gives an independent estimate of the same size.
torch::Tensor lattice_normal(int n, const torch::Tensor& shift);

}  // namespace m2as::envs
