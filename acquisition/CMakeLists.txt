brdfkit_library(acquisition)
target_link_libraries(acquisition PUBLIC brdfkit::data_formats PRIVATE PkgConfig::LIBUSB PkgConfig::ARAVIS)

# The simulated camera's GenICam XML, embedded at build time (docs/camera.md, "GenICam XML"):
# genicam/brdfkit-u3v-sim.xml becomes a byte array the simulator serves through its manifest.
set(_brdfkit_sim_xml "${CMAKE_CURRENT_SOURCE_DIR}/genicam/brdfkit-u3v-sim.xml")
set(_brdfkit_sim_xml_cpp "${CMAKE_CURRENT_BINARY_DIR}/generated/camera_sim_genicam_xml.cpp")
add_custom_command(
  OUTPUT "${_brdfkit_sim_xml_cpp}"
  COMMAND "${CMAKE_COMMAND}" -DINPUT=${_brdfkit_sim_xml} -DOUTPUT=${_brdfkit_sim_xml_cpp}
          -DNAME=camera_sim_genicam_xml -DHEADER=camera_sim_internal.h -P "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
  DEPENDS "${_brdfkit_sim_xml}" "${CMAKE_CURRENT_SOURCE_DIR}/src/camera_sim_internal.h" "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
  COMMENT "Embedding the simulated camera's GenICam XML"
  VERBATIM)
target_sources(acquisition PRIVATE "${_brdfkit_sim_xml_cpp}")
