// Uses one piece of each m2as library through the installed package: an M2VAE loss
// (torch_modules), the MoG generator (data), a grid map (envs/world), a policy state's layout
// (envs/perceived) and format_duration (trainers). Exit code 0 only if the loss is finite, the
// bimodal model has its 3 subsets and the map and layout have their sizes.
#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "m2as/data/mog.h"
#include "m2as/envs/perceived/state_layout.h"
#include "m2as/envs/world/grid_map.h"
#include "m2as/torch_modules/m2vae.h"
#include "m2as/trainers/run/progress.h"

int main() {
  torch::manual_seed(1);
  m2as::torch_modules::M2VAE vae(
      m2as::torch_modules::M2VAEOptions({{"a", 2}, {"b", 2}}).trunk_hidden({8}).fusion_hidden({4}).decoder_hidden({8}));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  const auto loss = vae->loss(std::vector<torch::Tensor>{torch::rand({4, 2}), torch::rand({4, 2})}, gen);
  const double total = loss.total.item<double>();

  std::cout << "subsets:";
  for (const auto& name : vae->subset_names()) std::cout << ' ' << name;
  std::cout << "\nloss: " << total << '\n';

  const auto [train, test] = m2as::data::make_mog(m2as::data::MogOptions().samples(100));
  std::cout << "mog: " << train.size() << " train, " << test.size() << " test\n";
  const m2as::envs::GridMap map(4, 3, 0.5);
  const int state_dim = m2as::envs::StateLayout(4, 2, 3, false, false).dim();
  std::cout << "map: " << map.width() << " x " << map.height() << ", state: " << state_dim << '\n';
  std::cout << "duration: " << m2as::trainers::format_duration(3725.0) << '\n';

  const bool ok = std::isfinite(total) && vae->subset_names().size() == 3 && train.size() + test.size() == 100 &&
                  map.width() == 4 && map.height() == 3 && state_dim == 12;
  std::cout << (ok ? "OK" : "FAILED") << std::endl;
  return ok ? 0 : 1;
}
