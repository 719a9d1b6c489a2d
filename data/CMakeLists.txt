# m2as_data: data sets, their generators and the stored form (docs/design.md#data-sets). The bottom layer.
m2as_library(m2as_data data
  src/dataset.cpp
  src/mog.cpp
  src/mnist_fashion.cpp
  src/torch_file.cpp)
find_package(ZLIB REQUIRED)
target_link_libraries(m2as_data PUBLIC m2as_core torch fmt::fmt PRIVATE ZLIB::ZLIB nlohmann_json::nlohmann_json)
