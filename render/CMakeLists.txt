brdfkit_library(render)
get_target_property(_render_type render TYPE)
if(_render_type STREQUAL "INTERFACE_LIBRARY")
  target_link_libraries(render INTERFACE brdfkit::data_formats)
else()
  target_link_libraries(render PUBLIC brdfkit::data_formats
                        PRIVATE embree tinyobjloader::tinyobjloader TBB::tbb opencv_core opencv_imgproc
                                opencv_features2d)
endif()
