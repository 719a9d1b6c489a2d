# One GoogleTest executable from every tests/test_*.cpp, registered test by test with CTest.
find_package(GTest REQUIRED)
include(GoogleTest)
# M2AS_TEST_GLOB narrows the files while developing (e.g. -DM2AS_TEST_GLOB=test_m2vae.cpp).
set(M2AS_TEST_GLOB "test_*.cpp" CACHE STRING "tests/ files built into m2as_tests")
list(TRANSFORM M2AS_TEST_GLOB PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE M2AS_TEST_PATTERNS)
file(GLOB M2AS_TEST_SOURCES CONFIGURE_DEPENDS ${M2AS_TEST_PATTERNS})
add_executable(m2as_tests ${M2AS_TEST_SOURCES})
target_link_libraries(m2as_tests PRIVATE m2as m2as_opencv GTest::gtest GTest::gtest_main)
target_precompile_headers(m2as_tests REUSE_FROM m2as_pch_exe)
target_compile_definitions(m2as_tests PRIVATE
  M2AS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  M2AS_BINARY_DIR="${PROJECT_BINARY_DIR}"
  M2AS_CLI="$<TARGET_FILE:m2as_cli>"
  M2AS_CMAKE_COMMAND="${CMAKE_COMMAND}")
add_dependencies(m2as_tests m2as_cli)
gtest_discover_tests(m2as_tests
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300)
# Label the slow package test (a discovered test exists only at ctest time, so set it there):
# `ctest -LE slow` leaves it out.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/m2as_test_labels.cmake
  "set_tests_properties(Package.ConsumerBuildsAgainstInstalledPrefix PROPERTIES LABELS slow)\n"
  "set_tests_properties(Pretrain.MogCrossesTheCoherenceFigures PROPERTIES LABELS slow)\n"
  "set_tests_properties(EnvPretrain.EachEncoderSeparatesExactlyTheClassesItsModalitiesIdentify PROPERTIES LABELS slow)\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/m2as_test_labels.cmake)
