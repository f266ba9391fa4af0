brdfkit_test_suite(core_tests "${CMAKE_CURRENT_SOURCE_DIR}/core" brdfkit::core)
brdfkit_test_suite(data_formats_tests "${CMAKE_CURRENT_SOURCE_DIR}/data_formats" brdfkit::data_formats ZLIB::ZLIB)
brdfkit_test_suite(cli_tests "${CMAKE_CURRENT_SOURCE_DIR}/cli" brdfkit::data_formats)
