brdfkit_library(acquisition)
target_link_libraries(acquisition PUBLIC brdfkit::data_formats PRIVATE PkgConfig::LIBUSB PkgConfig::ARAVIS)
