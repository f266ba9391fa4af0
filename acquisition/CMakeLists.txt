brdfkit_library(acquisition)
target_link_libraries(acquisition PUBLIC brdfkit::data_formats PRIVATE PkgConfig::LIBUSB PkgConfig::ARAVIS)

# The simulated cameras' GenICam XML, embedded at build time (docs/camera.md, "GenICam XML"), so
# nothing is looked up at run time: genicam/brdfkit-u3v-sim.xml, which the U3V simulator serves
# through its manifest, and genicam/brdfkit-gv-sim.xml, which Aravis' fake GigE Vision camera of
# the simulated bench loads (camera_aravis.h).
function(brdfkit_embed_genicam xml name header)
  set(cpp "${CMAKE_CURRENT_BINARY_DIR}/generated/${name}.cpp")
  add_custom_command(
    OUTPUT "${cpp}"
    COMMAND "${CMAKE_COMMAND}" -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/genicam/${xml} -DOUTPUT=${cpp} -DNAME=${name}
            -DHEADER=${header} -P "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/genicam/${xml}" "${CMAKE_CURRENT_SOURCE_DIR}/src/${header}"
            "${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake"
    COMMENT "Embedding genicam/${xml}"
    VERBATIM)
  target_sources(acquisition PRIVATE "${cpp}")
endfunction()
brdfkit_embed_genicam(brdfkit-u3v-sim.xml camera_sim_genicam_xml camera_sim_internal.h)
brdfkit_embed_genicam(brdfkit-gv-sim.xml gv_sim_genicam_xml aravis_util.h)
