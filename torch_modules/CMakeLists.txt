# m2as_torch_modules: pure nn modules (M²VAE, MultiHeadDQN, ICM), the naive-Bayes classifier on embeddings and Adam's
# state in an archive. No file I/O, no config.
m2as_library(m2as_torch_modules torch_modules
  src/adam_state.cpp
  src/subsets.cpp
  src/mlp.cpp
  src/m2vae.cpp
  src/multi_head_dqn.cpp
  src/flat_parameters.cpp
  src/naive_bayes.cpp
  src/icm.cpp)
target_link_libraries(m2as_torch_modules PUBLIC m2as_core torch)
