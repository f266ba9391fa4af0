brdfkit_test_suite(core_tests "${CMAKE_CURRENT_SOURCE_DIR}/core" brdfkit::core)
# OpenEXR itself writes the mip- and rip-mapped files the EXR reader's tests read.
brdfkit_test_suite(data_formats_tests "${CMAKE_CURRENT_SOURCE_DIR}/data_formats" brdfkit::data_formats ZLIB::ZLIB
                   OpenEXR::OpenEXR)
brdfkit_test_suite(acquisition_tests "${CMAKE_CURRENT_SOURCE_DIR}/acquisition" brdfkit::acquisition)
brdfkit_test_suite(fitting_tests "${CMAKE_CURRENT_SOURCE_DIR}/fitting" brdfkit::fitting)
brdfkit_test_suite(daylight_tests "${CMAKE_CURRENT_SOURCE_DIR}/daylight" brdfkit::daylight)
brdfkit_test_suite(render_tests "${CMAKE_CURRENT_SOURCE_DIR}/render" brdfkit::render)
# The report tests decode Chromium's screenshot (OpenCV) and read its net log (JSON); the demo's
# CLI test (tests/cli/demo_cli_test.cpp) shares that browser check, so cli_tests links them too.
brdfkit_test_suite(report_tests "${CMAKE_CURRENT_SOURCE_DIR}/report" brdfkit::report opencv_imgcodecs
                   opencv_core nlohmann_json::nlohmann_json)
# The CLI tests run the real binary: exit codes, messages and files, as a user sees them.
brdfkit_test_suite(cli_tests "${CMAKE_CURRENT_SOURCE_DIR}/cli" brdfkit::acquisition)
if(TARGET cli_tests)
  add_dependencies(cli_tests brdfkit)
  target_compile_definitions(cli_tests PRIVATE BRDFKIT_CLI="$<TARGET_FILE:brdfkit>")
  # demo_cli_test.cpp opens the demo's report in Chromium (report/browser_check.h).
  target_link_libraries(cli_tests PRIVATE opencv_imgcodecs opencv_core)
endif()

# ---- umockdev integration tests: the real libusb path (docs/usb_testing.md) ------------------
# tests/acquisition/umockdev/*_test.cpp form their own executable, acquisition_umockdev_tests:
# they link libumockdev and must run under libumockdev-preload, so they are taken out of
# acquisition_tests' recursive glob here. Every test process builds its own testbed.
# Without umockdev (pkg-config umockdev-1.0 or umockdev-wrapper missing) a placeholder test
# reports SKIPPED, never passed. Under BRDFKIT_SANITIZE libasan must come first in LD_PRELOAD
# (umockdev-wrapper would put libumockdev-preload first), so the preload is set by hand.
# See docs/usb_testing.md.
set(BRDFKIT_UMOCKDEV_TEST_DIR "${CMAKE_CURRENT_SOURCE_DIR}/acquisition/umockdev")
if(TARGET acquisition_tests)
  get_target_property(_brdfkit_acq_sources acquisition_tests SOURCES)
  list(FILTER _brdfkit_acq_sources EXCLUDE REGEX "/acquisition/umockdev/")
  if(NOT _brdfkit_acq_sources)
    # Only umockdev tests exist so far: keep acquisition_tests a valid (empty) suite.
    set(_brdfkit_acq_placeholder "${CMAKE_CURRENT_BINARY_DIR}/acquisition_tests_placeholder.cpp")
    file(WRITE "${_brdfkit_acq_placeholder}" "// No acquisition unit tests yet.\n")
    set(_brdfkit_acq_sources "${_brdfkit_acq_placeholder}")
  endif()
  set_property(TARGET acquisition_tests PROPERTY SOURCES ${_brdfkit_acq_sources})
endif()
file(GLOB _brdfkit_umockdev_tests CONFIGURE_DEPENDS "${BRDFKIT_UMOCKDEV_TEST_DIR}/*_test.cpp")
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
find_program(BRDFKIT_UMOCKDEV_WRAPPER umockdev-wrapper)
if(_brdfkit_umockdev_tests AND UMOCKDEV_FOUND AND BRDFKIT_UMOCKDEV_WRAPPER)
  add_executable(acquisition_umockdev_tests ${_brdfkit_umockdev_tests}
                 "${BRDFKIT_UMOCKDEV_TEST_DIR}/umockdev_bench.cpp")
  # aravis_u3v_test.cpp drives the simulator with Aravis' own U3V driver (docs/camera.md).
  target_link_libraries(acquisition_umockdev_tests PRIVATE brdfkit::acquisition PkgConfig::UMOCKDEV
                        PkgConfig::LIBUSB PkgConfig::ARAVIS GTest::gtest GTest::gtest_main)
  target_compile_definitions(acquisition_umockdev_tests PRIVATE
      BRDFKIT_SHARED_DATA_DIR="${BRDFKIT_SHARED_DATA_DIR}" BRDFKIT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_include_directories(acquisition_umockdev_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  brdfkit_warnings(acquisition_umockdev_tests)
  if(BRDFKIT_SANITIZE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                    OUTPUT_VARIABLE _brdfkit_libasan OUTPUT_STRIP_TRAILING_WHITESPACE)
    set(_brdfkit_umockdev_runner env "LD_PRELOAD=${_brdfkit_libasan}:libumockdev-preload.so.0")
  else()
    set(_brdfkit_umockdev_runner "${BRDFKIT_UMOCKDEV_WRAPPER}")
  endif()
  # gtest_discover_tests runs the executable (to list and to run each test) through this.
  set_target_properties(acquisition_umockdev_tests PROPERTIES CROSSCOMPILING_EMULATOR "${_brdfkit_umockdev_runner}")
  gtest_discover_tests(acquisition_umockdev_tests
                       PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]"
                       DISCOVERY_TIMEOUT 60)
  # gtest_discover_tests flattens a two-element LABELS list, so the labels are set by a CTest
  # include file that runs after the discovered tests are defined.
  set(_brdfkit_umockdev_labels "${CMAKE_CURRENT_BINARY_DIR}/acquisition_umockdev_labels.cmake")
  file(WRITE "${_brdfkit_umockdev_labels}"
       "file(GLOB _files \"${CMAKE_CURRENT_BINARY_DIR}/acquisition_umockdev_tests*_tests.cmake\")\n"
       "foreach(_f IN LISTS _files)\n"
       "  file(STRINGS \"\${_f}\" _lines REGEX \"^add_test\\\\(\")\n"
       "  foreach(_l IN LISTS _lines)\n"
       "    if(_l MATCHES \"^add_test\\\\(\\\\[=\\\\[([^]]+)\\\\]=\\\\]\")\n"
       "      set_tests_properties(\"\${CMAKE_MATCH_1}\" PROPERTIES LABELS \"unit;umockdev\")\n"
       "    endif()\n"
       "  endforeach()\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_brdfkit_umockdev_labels}")
elseif(_brdfkit_umockdev_tests)
  if(NOT UMOCKDEV_FOUND)
    set(_brdfkit_umockdev_why "pkg-config cannot find umockdev-1.0 (install libumockdev-dev)")
  else()
    set(_brdfkit_umockdev_why "umockdev-wrapper not found (install umockdev)")
  endif()
  add_test(NAME acquisition_umockdev_tests_unavailable
           COMMAND sh -c "echo 'umockdev integration tests skipped: ${_brdfkit_umockdev_why}'; exit 77")
  set_tests_properties(acquisition_umockdev_tests_unavailable PROPERTIES SKIP_RETURN_CODE 77 LABELS "unit;umockdev")
endif()
# ---- end of umockdev integration tests --------------------------------------------------------

# The repo's structural rules (docs/design.md#the-dependency-rule): the include graph, each
# outside library in its home, no library file over 800 lines and no function outside tests over
# 120, no citation of a document the repo does not hold.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME layout_check COMMAND Python3::Interpreter "${CMAKE_SOURCE_DIR}/scripts/check_layout.py"
                                     --root "${CMAKE_SOURCE_DIR}" includes libraries sizes citations)
  set_tests_properties(layout_check PROPERTIES LABELS unit)
endif()

# ---- tests that serve Aravis' fake GigE Vision camera ----------------------------------------
# They bind GVCP's port 3956 on 127.0.0.1, one process at a time: CTest runs every test whose name
# contains "AravisGv" under one resource lock (tests/acquisition/aravis_gv_test.cpp), and the plain
# `devices` listing's test, which would otherwise see their camera on the network.
set(_brdfkit_aravis_gv_lock "${CMAKE_CURRENT_BINARY_DIR}/aravis_gv_lock.cmake")
file(WRITE "${_brdfkit_aravis_gv_lock}"
     "file(GLOB _files \"${CMAKE_CURRENT_BINARY_DIR}/*_tests.cmake\")\n"
     "foreach(_f IN LISTS _files)\n"
     "  file(STRINGS \"\${_f}\" _lines REGEX \"^add_test\\\\(\\\\[=\\\\[([^]]*AravisGv|Cli[.]DevicesLists)\")\n"
     "  foreach(_l IN LISTS _lines)\n"
     "    if(_l MATCHES \"^add_test\\\\(\\\\[=\\\\[([^]]+)\\\\]=\\\\]\")\n"
     "      set_tests_properties(\"\${CMAKE_MATCH_1}\" PROPERTIES RESOURCE_LOCK aravis_gvcp_port)\n"
     "    endif()\n"
     "  endforeach()\n"
     "endforeach()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_brdfkit_aravis_gv_lock}")

# ---- slow tests that the sanitizer stage still runs -------------------------------------------
# Tests named *Slow* (label `slow`) run once, in the Release build (CI stage 1). The sanitizer
# stage (.ci/run stage 3: ctest -L '^(unit|sanitize)$') skips them, except the ones listed here:
# they guard memory-sensitive code (parsers, journal/film/checkpoint I/O, device protocols) in
# ways the unit tests do not, so they get the labels `slow` and `sanitize`. Long statistical
# renders, fits and classifications stay out: under ASan they only cost time. docs/ci.md.
set(BRDFKIT_SANITIZE_SLOW_TESTS
    # 20 SIGKILLs (under ASan) at random moments of a journaled capture, every fifth followed by
    # tearing the journal's last row, then resumes: the torn-row recovery and append path of the
    # journal reader/writer, which the 20-kill unit test (no torn rows) does not reach.
    "CaptureCliSlow.SigkillAtFiftyRandomMomentsWithTornRowsThenResumeEqualsTheUninterruptedRun")
# The discovered tests are only defined when CTest runs (gtest_discover_tests), so the labels
# are set by a CTest include file that runs after them (as for the umockdev tests above).
set(_brdfkit_sanitize_labels "${CMAKE_CURRENT_BINARY_DIR}/sanitize_labels.cmake")
file(WRITE "${_brdfkit_sanitize_labels}"
     "set(_names \"${BRDFKIT_SANITIZE_SLOW_TESTS}\")\n"
     "file(GLOB _files \"${CMAKE_CURRENT_BINARY_DIR}/*_tests.cmake\")\n"
     "foreach(_f IN LISTS _files)\n"
     "  file(STRINGS \"\${_f}\" _lines REGEX \"^add_test\\\\(\")\n"
     "  foreach(_l IN LISTS _lines)\n"
     "    if(_l MATCHES \"^add_test\\\\(\\\\[=\\\\[([^]]+)\\\\]=\\\\]\")\n"
     "      list(FIND _names \"\${CMAKE_MATCH_1}\" _at)\n"  # no IN_LIST: CTest sets no policies
     "      if(_at GREATER -1)\n"
     "        set_tests_properties(\"\${CMAKE_MATCH_1}\" PROPERTIES LABELS \"slow;sanitize\")\n"
     "      endif()\n"
     "    endif()\n"
     "  endforeach()\n"
     "endforeach()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${_brdfkit_sanitize_labels}")
