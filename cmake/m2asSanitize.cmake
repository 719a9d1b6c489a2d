# Sanitizer and fuzzing builds of m2as's own code (docs/design.md#reliability).
#   M2AS_SANITIZE: AddressSanitizer + UndefinedBehaviorSanitizer on every m2as target; any
#                  UBSan report aborts (-fno-sanitize-recover), so a test that meets one fails.
#   M2AS_FUZZ:     (clang only) coverage instrumentation for libFuzzer on the same code, and the
#                  harnesses of tests/fuzz/. Implies M2AS_SANITIZE.
# LibTorch and the other Debian libraries are not instrumented; their few reports are
# suppressed narrowly in tests/sanitizers/*.supp.
option(M2AS_SANITIZE "Build m2as with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(M2AS_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)
if(M2AS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "M2AS_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++); this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(M2AS_SANITIZE ON)
endif()
if(M2AS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Line tables only: readable stack traces without the full debug info of LibTorch's headers.
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_compile_options(-gline-tables-only)
  else()
    add_compile_options(-g1)
  endif()
endif()
if(M2AS_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
