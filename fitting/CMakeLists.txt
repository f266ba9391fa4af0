brdfkit_library(fitting)
target_link_libraries(fitting PUBLIC brdfkit::data_formats PRIVATE Ceres::ceres TBB::tbb)
