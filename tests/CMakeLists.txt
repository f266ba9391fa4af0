brdfkit_test_suite(core_tests "${CMAKE_CURRENT_SOURCE_DIR}/core" brdfkit::core)
brdfkit_test_suite(data_formats_tests "${CMAKE_CURRENT_SOURCE_DIR}/data_formats" brdfkit::data_formats ZLIB::ZLIB)
brdfkit_test_suite(acquisition_tests "${CMAKE_CURRENT_SOURCE_DIR}/acquisition" brdfkit::acquisition)
# The CLI tests run the real binary: exit codes, messages and files, as a user sees them.
brdfkit_test_suite(cli_tests "${CMAKE_CURRENT_SOURCE_DIR}/cli" brdfkit::data_formats)
if(TARGET cli_tests)
  add_dependencies(cli_tests brdfkit)
  target_compile_definitions(cli_tests PRIVATE BRDFKIT_CLI="$<TARGET_FILE:brdfkit>")
endif()
