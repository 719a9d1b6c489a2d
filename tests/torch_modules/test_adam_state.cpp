// Tests of torch_modules/src/adam_state.cpp: Adam's state by parameter position round-trips into
// an optimizer over other tensors (other addresses) exactly, gives the same bytes for the same
// state, and LibTorch's own format still loads (older checkpoints).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sstream>
#include <string>

#include "m2as/core/error.h"
#include "m2as/torch_modules/adam_state.h"
#include "test_util.h"

using m2as::testing::error_of;
using m2as::torch_modules::load_adam_state;
using m2as::torch_modules::save_adam_state;

namespace {

struct Trained {
  torch::nn::Linear net{nullptr};
  std::unique_ptr<torch::optim::Adam> adam;
};

// A small net with `steps` Adam steps on a fixed batch (seeded), amsgrad as asked.
Trained trained(int steps, bool amsgrad = false) {
  torch::manual_seed(5);
  Trained s{torch::nn::Linear(3, 2), nullptr};
  s.adam = std::make_unique<torch::optim::Adam>(s.net->parameters(),
                                                torch::optim::AdamOptions(0.01).amsgrad(amsgrad).weight_decay(0.1));
  const auto x = torch::randn({8, 3}), y = torch::randn({8, 2});
  for (int i = 0; i < steps; ++i) {
    s.adam->zero_grad();
    torch::mse_loss(s.net(x), y).backward();
    s.adam->step();
  }
  return s;
}

std::string bytes_of(const torch::optim::Adam& adam) {
  torch::serialize::OutputArchive a;
  save_adam_state(adam, a);
  std::ostringstream out;
  a.save_to(out);
  return out.str();
}

void copy_parameters(Trained& from, Trained& to) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < from.net->parameters().size(); ++i) to.net->parameters()[i].copy_(from.net->parameters()[i]);
}

void one_step(Trained& s) {
  torch::manual_seed(9);
  const auto x = torch::randn({8, 3}), y = torch::randn({8, 2});
  s.adam->zero_grad();
  torch::mse_loss(s.net(x), y).backward();
  s.adam->step();
}

}  // namespace

TEST(AdamState, RoundTripsIntoOtherTensorsExactlyAndGivesTheSameBytes) {
  for (bool amsgrad : {false, true}) {
    Trained a = trained(3, amsgrad);
    const std::string bytes = bytes_of(*a.adam);
    EXPECT_TRUE(bytes == bytes_of(*a.adam)) << "two saves of one state differ";
    Trained b = trained(0, amsgrad);  // other tensors, no state, another lr
    copy_parameters(a, b);
    static_cast<torch::optim::AdamOptions&>(b.adam->param_groups()[0].options()).lr(0.5);
    std::istringstream in(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    load_adam_state(*b.adam, archive);
    EXPECT_DOUBLE_EQ(static_cast<torch::optim::AdamOptions&>(b.adam->param_groups()[0].options()).lr(), 0.01);
    one_step(a);
    one_step(b);
    for (size_t i = 0; i < a.net->parameters().size(); ++i)
      EXPECT_TRUE(torch::equal(a.net->parameters()[i], b.net->parameters()[i]))
          << "parameter " << i << " amsgrad " << amsgrad;
    EXPECT_TRUE(bytes_of(*a.adam) == bytes_of(*b.adam));
  }
}

TEST(AdamState, ReadsLibTorchsOwnFormatAndRefusesAnotherModel) {
  Trained a = trained(2);
  torch::serialize::OutputArchive theirs;
  a.adam->save(theirs);
  std::ostringstream out;
  theirs.save_to(out);
  Trained b = trained(0);
  copy_parameters(a, b);
  {
    std::istringstream in(out.str());
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    load_adam_state(*b.adam, archive);  // LibTorch's format, into the optimizer over b's parameters
  }
  one_step(a);
  one_step(b);
  for (size_t i = 0; i < a.net->parameters().size(); ++i)
    EXPECT_TRUE(torch::equal(a.net->parameters()[i], b.net->parameters()[i])) << i;

  torch::nn::Linear other(4, 2);
  torch::optim::Adam other_adam(other->parameters());
  std::istringstream in(bytes_of(*a.adam));
  torch::serialize::InputArchive archive;
  archive.load_from(in);
  EXPECT_NE(error_of([&] { load_adam_state(other_adam, archive); }).find("parameter 0 does not fit (sizes 2 x 4"),
            std::string::npos);
}
