brdfkit_library(data_formats)
target_link_libraries(data_formats PUBLIC brdfkit::core nlohmann_json::nlohmann_json
                      PRIVATE OpenEXR::OpenEXR ZLIB::ZLIB)
