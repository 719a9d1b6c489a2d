// Tests of torch_modules/src/naive_bayes.cpp, the Gaussian naive Bayes of the coherence and the class
// belief: two separated Gaussians, the fitted means and the class priors.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "m2as/torch_modules/naive_bayes.h"

using namespace m2as;

TEST(NaiveBayes, SeparatesTwoGaussiansAndKnowsItsPriors) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  auto X = torch::cat({at::randn({300, 2}, gen) * 0.2, at::randn({100, 2}, gen) * 0.2 + 3.0});
  auto y = torch::cat({torch::zeros({300}, torch::kLong), torch::ones({100}, torch::kLong)});
  torch_modules::GaussianNaiveBayes gnb;
  gnb.fit(X, y, 3);
  EXPECT_DOUBLE_EQ(gnb.accuracy(X, y), 1.0);
  EXPECT_NEAR(gnb.means()[1][0].item<double>(), 3.0, 0.1);
  // Midway between the clusters the 3:1 prior decides.
  auto p = gnb.predict_proba(torch::tensor({{1.5, 1.5}}));
  EXPECT_GT(p[0][0].item<double>(), p[0][1].item<double>());
  EXPECT_EQ(p[0][2].item<double>(), 0.0);  // class 2 never seen
  EXPECT_NEAR(p.sum().item<double>(), 1.0, 1e-9);
}
