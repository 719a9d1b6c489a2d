# A standalone consumer of the installed m2as package (built by tests/test_package.cpp against
# an install into a temporary prefix): find_package(m2as) and link m2as::m2as, nothing else.
cmake_minimum_required(VERSION 3.18)
project(m2as_consumer LANGUAGES CXX)

find_package(m2as REQUIRED)

add_executable(m2as_consumer main.cpp)
target_link_libraries(m2as_consumer PRIVATE m2as::m2as)
