# data_formats owns every image file brdfkit reads or writes: OpenEXR (exr_io.cpp, on the OpenEXR
# library), Radiance RGBE (rgbe_io.cpp) and PNG/JPEG (ldr_image.cpp only, OpenCV imgcodecs).
brdfkit_library(data_formats)
target_link_libraries(data_formats PUBLIC brdfkit::core nlohmann_json::nlohmann_json
                      PRIVATE OpenEXR::OpenEXR ZLIB::ZLIB opencv_core opencv_imgcodecs)
