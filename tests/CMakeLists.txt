# One GoogleTest executable from every tests/**/test_*.cpp, registered with CTest one test per
# GoogleTest *suite*: LibTorch takes about a second to load, so one process per suite (not per
# test) keeps the suite's wall time down and lets a suite's fixtures be built once. The tests
# mirror the sources: tests/<folder>/[<room>/]test_<source>.cpp tests <folder>/[<room>/]src/<source>.cpp
# (folders core, data, torch_modules, envs, agents, trainers and their rooms; trainers/cli/ the
# command line); tests/test_package.cpp the installed CMake package. A suite lives in one file.
find_package(GTest REQUIRED)
# M2AS_TEST_GLOB narrows the files while developing (e.g. -DM2AS_TEST_GLOB=test_m2vae.cpp; it
# matches in every folder below tests/).
set(M2AS_TEST_GLOB "test_*.cpp" CACHE STRING "tests/ files built into m2as_tests")
list(TRANSFORM M2AS_TEST_GLOB PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE M2AS_TEST_PATTERNS)
file(GLOB_RECURSE M2AS_TEST_SOURCES CONFIGURE_DEPENDS ${M2AS_TEST_PATTERNS})
add_executable(m2as_tests ${M2AS_TEST_SOURCES})
target_link_libraries(m2as_tests PRIVATE m2as m2as_opencv ZLIB::ZLIB GTest::gtest GTest::gtest_main)
# The shared helpers: "test_util.h", "torch_util.h" and the folders' ("envs/perceived/perceived_env_util.h").
target_include_directories(m2as_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_precompile_headers(m2as_tests REUSE_FROM m2as_pch_exe)
target_compile_definitions(m2as_tests PRIVATE
  M2AS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  M2AS_BINARY_DIR="${PROJECT_BINARY_DIR}"
  M2AS_CLI="$<TARGET_FILE:m2as_cli>"
  M2AS_CMAKE_COMMAND="${CMAKE_COMMAND}")
add_dependencies(m2as_tests m2as_cli)

# Suites whose tests train to convergence or build a package: label `slow` (`ctest -LE slow`
# leaves them out) and start them first (COST), so that two jobs finish together.
set(M2AS_SLOW_SUITES Package PretrainConvergence EnvPretrain)

# The suites, read from the sources at configure time (a new suite needs a re-configure, which
# the CONFIGURE_DEPENDS glob above triggers for new files; `cmake build` for a new suite in an
# existing file).
set(M2AS_SUITES "")
foreach(source ${M2AS_TEST_SOURCES})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${source})
  file(STRINGS ${source} lines REGEX "^TEST(_F)?\\([A-Za-z0-9_]+,")
  foreach(line ${lines})
    string(REGEX REPLACE "^TEST(_F)?\\(([A-Za-z0-9_]+),.*" "\\2" suite "${line}")
    list(APPEND M2AS_SUITES ${suite})
  endforeach()
endforeach()
list(REMOVE_DUPLICATES M2AS_SUITES)
foreach(suite ${M2AS_SUITES})
  add_test(NAME ${suite} COMMAND m2as_tests --gtest_filter=${suite}.* --gtest_brief=1
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${suite} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  if(suite IN_LIST M2AS_SLOW_SUITES)
    set_tests_properties(${suite} PROPERTIES LABELS slow COST 1000)
  endif()
endforeach()

# The formatting check (clang-format, .clang-format): part of the test command. The files
# scripts/format.sh checks (git ls-files '*.cpp' '*.h') go to one clang-format process (0.6 s; the
# script's one process per file takes 18 s); only when that finds something (or git does not
# answer) does scripts/format.sh --check run, to name the files and fail.
find_program(M2AS_CLANG_FORMAT clang-format)
if(M2AS_CLANG_FORMAT)
  add_test(NAME Format
    COMMAND bash -c "files=$(git ls-files '*.cpp' '*.h') && [ -n \"$files\" ] && clang-format --dry-run --Werror $files > /dev/null 2>&1 || bash scripts/format.sh --check"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endif()

# The Python module's tests (tests/python, pytest from Debian's python3-pytest) against the module in build/python and
# this build's m2as command: one CTest test, started early (COST) because it trains and evaluates small runs.
if(TARGET m2as_python)
  add_test(NAME Python
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(Python PROPERTIES TIMEOUT 900 COST 900
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;M2AS_CLI=$<TARGET_FILE:m2as_cli>;M2AS_TEST_TMP=${CMAKE_CURRENT_BINARY_DIR}/python_tmp")
endif()
