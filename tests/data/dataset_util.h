// Helpers of the data/ tests: an error-message check and bit-exact tensor comparison.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstring>
#include <string>
#include <vector>

#include "test_util.h"

/// Expects `statement` to throw an m2as::Error whose message holds every one of the strings
/// after it and does not start with the program name (main's to print).
#define EXPECT_ERROR_CONTAINS(statement, ...)                                                  \
  do {                                                                                         \
    const std::string msg_ = m2as::testing::error_of([&] { statement; });                      \
    EXPECT_NE(msg_.rfind("m2as: ", 0), 0u) << "the program name is main's to print: " << msg_; \
    for (const std::string& part_ : std::vector<std::string>{__VA_ARGS__}) {                   \
      EXPECT_NE(msg_.find(part_), std::string::npos) << "'" << part_ << "' not in: " << msg_;  \
    }                                                                                          \
  } while (0)

namespace m2as::testing {

/// Same dtype, shape and bytes (so -0 differs from 0 and NaNs compare by their bits).
inline bool bit_equal(const torch::Tensor& x, const torch::Tensor& y) {
  return x.scalar_type() == y.scalar_type() && x.sizes() == y.sizes() &&
         std::memcmp(x.contiguous().data_ptr(), y.contiguous().data_ptr(), x.nbytes()) == 0;
}

}  // namespace m2as::testing
