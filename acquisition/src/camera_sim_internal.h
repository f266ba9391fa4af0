// camera_sim_internal.h — what the simulated camera's files share (camera_sim.cpp: construction,
// USB endpoints and test hooks; camera_sim_gencp.cpp: the GenCP control channel and registers;
// camera_sim_sensor.cpp: the EMVA 1288 sensor and the lit spot; camera_sim_stream.cpp: frames on
// the stream endpoint): where the bootstrap register blocks, the manifest table and the GenICam
// XML live in its address space.
#pragma once
#include <cstdint>
#include <span>

namespace brdfkit::internal::camera_sim {

inline constexpr uint64_t kSbrmAddress = 0x1000;
inline constexpr uint64_t kSirmAddress = 0x2000;
// One manifest entry: the uncompressed GenICam XML at kGenicamXmlAddress (docs/camera.md,
// "GenICam XML"). The XML sits well above the feature registers (0x10000..).
inline constexpr uint64_t kManifestAddress = 0x1800;  // between the SBRM and the SIRM
inline constexpr uint64_t kManifestSize = 8 + 64;
inline constexpr uint64_t kGenicamXmlAddress = 0x100000;

}  // namespace brdfkit::internal::camera_sim

namespace brdfkit::internal::embedded {

// acquisition/genicam/brdfkit-u3v-sim.xml's bytes and SHA-1, embedded by the build
// (cmake/embed_file.cmake).
std::span<const uint8_t> camera_sim_genicam_xml();
std::span<const uint8_t> camera_sim_genicam_xml_sha1();

}  // namespace brdfkit::internal::camera_sim
