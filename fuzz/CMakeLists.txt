# libFuzzer targets for every brdfkit parser (docs/fuzzing.md). Only with -DBRDFKIT_FUZZ=ON and
# clang: the top-level CMakeLists.txt then compiles core, data_formats and acquisition with
# -fsanitize=fuzzer-no-link,address,undefined and adds nothing but this folder.
# fuzz/run configures, builds, seeds (corpus_gen) and runs them.

# brdfkit_fuzzer(NAME SOURCE LIBRARY [DEFINITIONS...]) — the executable fuzz_NAME.
function(brdfkit_fuzzer name source library)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${library})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  if(ARGN)
    target_compile_definitions(fuzz_${name} PRIVATE ${ARGN})
  endif()
  brdfkit_warnings(fuzz_${name})
  set_property(GLOBAL APPEND PROPERTY BRDFKIT_FUZZERS fuzz_${name})
endfunction()

brdfkit_fuzzer(brdf_table fuzz_brdf_table.cpp brdfkit::data_formats)
brdfkit_fuzzer(sample_set fuzz_sample_set.cpp brdfkit::data_formats)
brdfkit_fuzzer(cornell fuzz_measured.cpp brdfkit::data_formats BRDFKIT_FUZZ_READER=1)
brdfkit_fuzzer(alta fuzz_measured.cpp brdfkit::data_formats BRDFKIT_FUZZ_READER=2)
brdfkit_fuzzer(astm fuzz_measured.cpp brdfkit::data_formats BRDFKIT_FUZZ_READER=3)
brdfkit_fuzzer(merl fuzz_merl.cpp brdfkit::data_formats)
brdfkit_fuzzer(rgbe fuzz_rgbe.cpp brdfkit::data_formats)
brdfkit_fuzzer(exr fuzz_exr.cpp brdfkit::data_formats)
brdfkit_fuzzer(scene fuzz_scene.cpp brdfkit::data_formats)
brdfkit_fuzzer(plan fuzz_plan.cpp brdfkit::acquisition)
brdfkit_fuzzer(gonio fuzz_gonio.cpp brdfkit::acquisition)
brdfkit_fuzzer(camera fuzz_camera.cpp brdfkit::acquisition)

# The seed corpora (an ordinary program, built with the same sanitizers).
add_executable(corpus_gen corpus_gen.cpp)
target_link_libraries(corpus_gen PRIVATE brdfkit::acquisition)
brdfkit_warnings(corpus_gen)

get_property(_fuzzers GLOBAL PROPERTY BRDFKIT_FUZZERS)
add_custom_target(fuzzers DEPENDS ${_fuzzers} corpus_gen)
