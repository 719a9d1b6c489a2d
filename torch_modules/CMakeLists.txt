# m2as_torch_modules: pure nn modules (M²VAE, MultiHeadDQN). No I/O, no config.
m2as_library(m2as_torch_modules torch_modules
  src/subsets.cpp
  src/m2vae.cpp
  src/multi_head_dqn.cpp)
target_link_libraries(m2as_torch_modules PUBLIC torch)
