# m2as_trainers: configs, training loops, evaluation, export, reports; and the `m2as` command.
file(GLOB M2AS_TRAINER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
m2as_library(m2as_trainers trainers ${M2AS_TRAINER_SOURCES})
target_link_libraries(m2as_trainers PUBLIC m2as_agents m2as_perceived_env m2as_world m2as_torch_modules m2as_data m2as_core fmt::fmt yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE m2as_opencv OpenSSL::Crypto)

add_executable(m2as_cli main.cpp)
set_target_properties(m2as_cli PROPERTIES OUTPUT_NAME m2as)
target_link_libraries(m2as_cli PRIVATE m2as_trainers CLI11::CLI11)
target_precompile_headers(m2as_cli REUSE_FROM m2as_pch_exe)
