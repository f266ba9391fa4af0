brdfkit_library(acquisition)
target_link_libraries(acquisition PUBLIC brdfkit::data_formats PRIVATE PkgConfig::LIBUSB PkgConfig::ARAVIS)

# The GenICam XML of the simulated GigE Vision camera (camera_aravis.h), embedded in the library.
set(_brdfkit_gv_xml "${CMAKE_CURRENT_SOURCE_DIR}/genicam/brdfkit-gv-sim.xml")
set(_brdfkit_gv_xml_cpp "${CMAKE_CURRENT_BINARY_DIR}/genicam_gv_sim_xml.cpp")
add_custom_command(OUTPUT "${_brdfkit_gv_xml_cpp}"
  COMMAND "${CMAKE_COMMAND}" -DIN=${_brdfkit_gv_xml} -DOUT=${_brdfkit_gv_xml_cpp} -DSYMBOL=kBrdfkitGvSimXml
          -P "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
  DEPENDS "${_brdfkit_gv_xml}" "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
  COMMENT "Embedding genicam/brdfkit-gv-sim.xml")
target_sources(acquisition PRIVATE "${_brdfkit_gv_xml_cpp}")
