cmake_minimum_required(VERSION 3.25)
project(brdfkit VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(BRDFKIT_BENCH "Build the benchmarks in bench/ (Google Benchmark; not part of CTest)" ON)
option(BRDFKIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer (no recovery)" OFF)
# Warnings as errors is for CI and developers (scripts/setup.sh turns it on), not for a user's
# build: a new compiler's new (or false) warning must not break `cmake --build`.
option(BRDFKIT_WERROR "Treat warnings in brdfkit's own code as errors" OFF)
# libFuzzer targets (fuzz/, docs/fuzzing.md; clang only): builds core, data_formats and
# acquisition instrumented for libFuzzer + ASan + UBSan and the fuzzers, nothing else.
option(BRDFKIT_FUZZ "Build the libFuzzer targets in fuzz/ (clang; skips tests, bench, cli, render, fitting)" OFF)

# The shared reference data (HDRIs, measured BRDFs, CIE tables) lives beside the checkout.
set(BRDFKIT_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared reference data (../shared/data beside the checkout)")

if(BRDFKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

if(BRDFKIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "BRDFKIT_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # The libraries get coverage instrumentation without libFuzzer's main; the fuzz executables
  # add -fsanitize=fuzzer at link time (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

include(cmake/brdfkit_target.cmake)
include(cmake/dependencies.cmake)

enable_testing()
include(GoogleTest)

add_subdirectory(core)
add_subdirectory(data_formats)
add_subdirectory(acquisition)
if(BRDFKIT_FUZZ)
  add_subdirectory(fuzz)
else()
  add_subdirectory(fitting)
  add_subdirectory(daylight)
  add_subdirectory(render)
  add_subdirectory(report)
  add_subdirectory(cli)
  add_subdirectory(tests)
  if(BRDFKIT_BENCH)
    add_subdirectory(bench)
  endif()
endif()
