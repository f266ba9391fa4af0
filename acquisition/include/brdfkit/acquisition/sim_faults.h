// sim_faults.h — fault injection for the device simulators (menus: docs/gonio.md, camera.md), by rate
// (each opportunity fires with probability `rate`, from a seeded stream) and by schedule (at
// given opportunity counts). One injector per simulated device; deterministic for a seed.
#pragma once
#include <brdfkit/core/result.h>

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

enum class SimFault {
    StallIn,            // the next bulk-IN transfer stalls
    StallOut,           // the next bulk-OUT transfer stalls
    Silent,             // the device swallows a request and never answers it
    SlowPendingAck,     // camera: answers with PENDING_ACK (one or more) before the real ack
    Unplug,             // the device disappears (mid-transfer); stays away until replugged
    MissingHeader,      // a reply without its protocol header
    ShortRead,          // a reply cut short
    WrongTag,           // gonio: a reply with the wrong bTag; camera: the wrong request id
    GarbledReply,       // a reply whose payload bytes are corrupted
    LimitHit,           // gonio: a move stops at a limit switch
    LostSteps,          // gonio: a move ends off target (position error)
    FrameSaturation,    // camera: a frame comes back clipped at full scale
    DarkDrift,          // camera: the dark level drifts by some DN
    PartialFrame,       // camera: a frame's payload ends early (trailer reports it)
};

const char* to_string(SimFault fault);
// "stall-in", "stall-out", "silent", "slow-pending-ack", "unplug", "missing-header",
// "short-read", "wrong-tag", "garbled-reply", "limit-hit", "lost-steps", "frame-saturation",
// "dark-drift", "partial-frame". Errors: InvalidArgument listing the names.
[[nodiscard]] Result<SimFault> parse_sim_fault(std::string_view name);

struct FaultRule {
    SimFault fault = SimFault::StallIn;
    double rate = 0;                // probability per opportunity, [0, 1]
    std::vector<int64_t> schedule;  // fire at these opportunity counts (0-based) too
};

class FaultInjector {
  public:
    FaultInjector() = default;
    FaultInjector(std::vector<FaultRule> rules, uint64_t seed);

    // Called by a simulator at each opportunity for `fault`; true means: inject it now.
    // Counts opportunities per fault kind.
    bool fire(SimFault fault);
    // How many times `fault` fired so far.
    int64_t fired(SimFault fault) const;
    bool empty() const { return rules_.empty(); }

  private:
    std::vector<FaultRule> rules_;
    std::map<SimFault, int64_t> opportunities_, fired_;
    std::mt19937_64 rng_{0};
};

// Parses "stall-in:0.01,unplug@25@80,lost-steps:0.002" (rate after ':', schedule after '@').
// Errors: InvalidArgument naming the bad item.
[[nodiscard]] Result<std::vector<FaultRule>> parse_fault_rules(std::string_view spec);

}  // namespace brdfkit
