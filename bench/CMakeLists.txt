# Benchmarks (Google Benchmark); run with scripts/bench.sh. Not part of CTest: speed is measured
# here, never by timed tests.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
  foreach(src IN LISTS bench_sources)
    get_filename_component(name "${src}" NAME_WE)
    add_executable(${name} "${src}")
    target_link_libraries(${name} PRIVATE brdfkit::acquisition brdfkit::fitting brdfkit::daylight brdfkit::render brdfkit::data_formats
                          benchmark::benchmark)
    target_compile_definitions(${name} PRIVATE BRDFKIT_SHARED_DATA_DIR="${BRDFKIT_SHARED_DATA_DIR}")
    brdfkit_warnings(${name})
  endforeach()
endif()
# fit_bench and fit_cv_bench draw their plots with OpenCV (bench/plot.h; already a dependency of
# render).
foreach(plotting IN ITEMS fit_bench fit_cv_bench)
  if(TARGET ${plotting})
    target_link_libraries(${plotting} PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
  endif()
endforeach()
if(TARGET daylight_bench)
  target_link_libraries(daylight_bench PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
endif()
