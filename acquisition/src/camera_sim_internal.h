// camera_sim_internal.h — what the simulated camera's files share (camera_sim.cpp: construction,
// USB endpoints and test hooks; camera_sim_gencp.cpp: the GenCP control channel and registers;
// camera_sim_sensor.cpp: the EMVA 1288 sensor and the lit spot; camera_sim_stream.cpp: frames on
// the stream endpoint): where the bootstrap register blocks live in its address space.
#pragma once
#include <cstdint>

namespace brdfkit::internal::camera_sim {

inline constexpr uint64_t kSbrmAddress = 0x1000;
inline constexpr uint64_t kSirmAddress = 0x2000;

}  // namespace brdfkit::internal::camera_sim
