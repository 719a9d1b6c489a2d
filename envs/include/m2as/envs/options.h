// Fluent options fields for envs/ without LibTorch (STYLE.md "Options structs"): M2AS_ARG(T, name)
// declares a private field `name_` with a getter `name()` and a chainable setter `name(value)`,
// exactly like TORCH_ARG, so `LidarOptions().beams(32).fov(1.0)` reads as in LibTorch's frontend.
#pragma once

#include <utility>

#ifndef M2AS_ARG
#define M2AS_ARG(T, name)                                                        \
 public:                                                                         \
  inline auto name(const T& new_##name)->decltype(*this) { /* NOLINT */          \
    this->name##_ = new_##name;                                                  \
    return *this;                                                                \
  }                                                                              \
  inline auto name(T&& new_##name)->decltype(*this) { /* NOLINT */               \
    this->name##_ = std::move(new_##name);                                       \
    return *this;                                                                \
  }                                                                              \
  inline const T& name() const noexcept { /* NOLINT */                           \
    return this->name##_;                                                        \
  }                                                                              \
  inline T& name() noexcept { /* NOLINT */                                       \
    return this->name##_;                                                        \
  }                                                                              \
                                                                                 \
 private:                                                                        \
  T name##_ /* NOLINT */
#endif
