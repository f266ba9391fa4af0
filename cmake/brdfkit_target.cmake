# Warnings for brdfkit's own targets only: third-party headers come in as SYSTEM includes
# through their imported targets, so -Werror never fires on code we do not own.
# No -ffast-math anywhere: radiometric code relies on IEEE NaN/Inf semantics and exact rounding.
function(brdfkit_warnings target)
  # -Wshadow=local is GCC-only; clang (the fuzz build, fuzz/) has no local-only variant.
  # -Wno-restrict for GCC 12 only: at -O3 (Release) GCC 12 inlines operator+(const char*,
  # std::string&&) — "'" + path.string(), "," + fmt(v), ... — into string::insert(0, ...) and
  # warns that a memcpy "accessing 9223372036854775810 or more bytes at offsets [2,
  # 9223372036854775807] ... may overlap up to 9223372036854775813 bytes at offset -3": sizes no
  # string can have (GCC bug 105329, a false positive in libstdc++'s own code). It fires at 14+
  # ordinary concatenations across data_formats, acquisition, report and the tests, so it is
  # turned off for that compiler rather than each idiom rewritten; other GCCs and clang (the
  # fuzz build) keep the warning.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                         -Wnon-virtual-dtor -Wno-missing-field-initializers
                         $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>)
  # GCC's -Wmaybe-uninitialized is not reliable with -fsanitize=address: the instrumentation
  # changes what the optimiser can prove, and at -O1 GCC 12 flags std::regex's own NFA states
  # (libstdc++ regex_automaton.h, _State's move constructor) as maybe-uninitialized. The
  # Release build (stage 1 of CI) keeps the warning; only the sanitizer build drops it, where
  # ASan and UBSan check the real thing at run time.
  if(BRDFKIT_SANITIZE)
    target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  endif()
  if(BRDFKIT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# brdfkit_library(NAME) — one library per module folder: NAME/include is public, NAME/src/*.cpp
# are its sources.
function(brdfkit_library name)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
  if(NOT sources)
    message(FATAL_ERROR "brdfkit_library(${name}): no sources in ${CMAKE_CURRENT_SOURCE_DIR}/src")
  endif()
  add_library(${name} STATIC ${sources})
  add_library(brdfkit::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
                                     PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  brdfkit_warnings(${name})
endfunction()

# brdfkit_test_suite(NAME DIR LIBS...) — one GoogleTest executable per module from DIR/*_test.cpp.
# Tests whose suite or name contains "Slow" get the CTest label `slow`, the rest `unit`.
function(brdfkit_test_suite name dir)
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS "${dir}/*_test.cpp")
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
      BRDFKIT_SHARED_DATA_DIR="${BRDFKIT_SHARED_DATA_DIR}"
      BRDFKIT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(${name} PRIVATE "${CMAKE_SOURCE_DIR}/tests")
  brdfkit_warnings(${name})
  # A test that calls GTEST_SKIP is reported by CTest as skipped, never as passed.
  gtest_discover_tests(${name} TEST_FILTER "-*Slow*" PROPERTIES LABELS unit
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" DISCOVERY_TIMEOUT 60)
  gtest_discover_tests(${name} TEST_FILTER "*Slow*" PROPERTIES LABELS slow
                       SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" DISCOVERY_TIMEOUT 60)
endfunction()
