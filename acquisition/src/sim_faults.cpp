#include <brdfkit/acquisition/sim_faults.h>

#include <algorithm>
#include <charconv>

namespace brdfkit {
namespace {

constexpr std::pair<SimFault, const char*> kNames[] = {
    {SimFault::StallIn, "stall-in"},          {SimFault::StallOut, "stall-out"},
    {SimFault::Silent, "silent"},             {SimFault::SlowPendingAck, "slow-pending-ack"},
    {SimFault::Unplug, "unplug"},             {SimFault::MissingHeader, "missing-header"},
    {SimFault::ShortRead, "short-read"},      {SimFault::WrongTag, "wrong-tag"},
    {SimFault::GarbledReply, "garbled-reply"}, {SimFault::LimitHit, "limit-hit"},
    {SimFault::LostSteps, "lost-steps"},      {SimFault::FrameSaturation, "frame-saturation"},
    {SimFault::DarkDrift, "dark-drift"},      {SimFault::PartialFrame, "partial-frame"},
};

}  // namespace

const char* to_string(SimFault fault) {
    for (const auto& [f, name] : kNames)
        if (f == fault) return name;
    return "unknown";
}

Result<SimFault> parse_sim_fault(std::string_view name) {
    for (const auto& [f, n] : kNames)
        if (name == n) return f;
    std::string valid;
    for (const auto& [f, n] : kNames) valid += std::string(valid.empty() ? "" : ", ") + n;
    return unexpected(ErrorCode::InvalidArgument, "unknown fault '" + std::string(name) + "'; known: " + valid);
}

FaultInjector::FaultInjector(std::vector<FaultRule> rules, uint64_t seed) : rules_(std::move(rules)), rng_(seed) {}

bool FaultInjector::fire(SimFault fault) {
    const int64_t n = opportunities_[fault]++;
    bool hit = false;
    for (const FaultRule& r : rules_) {
        if (r.fault != fault) continue;
        if (std::find(r.schedule.begin(), r.schedule.end(), n) != r.schedule.end()) hit = true;
        // Draw even when the schedule already fired, so the random stream does not depend on it.
        if (r.rate > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < r.rate) hit = true;
    }
    if (hit) ++fired_[fault];
    return hit;
}

int64_t FaultInjector::fired(SimFault fault) const {
    const auto it = fired_.find(fault);
    return it == fired_.end() ? 0 : it->second;
}

Result<std::vector<FaultRule>> parse_fault_rules(std::string_view spec) {
    std::vector<FaultRule> rules;
    size_t start = 0;
    while (start < spec.size()) {
        size_t end = spec.find(',', start);
        if (end == std::string_view::npos) end = spec.size();
        const std::string_view item = spec.substr(start, end - start);
        start = end + 1;
        if (item.empty()) continue;
        const size_t cut = item.find_first_of(":@");
        auto fault = parse_sim_fault(item.substr(0, cut));
        if (!fault) return fault.error();
        FaultRule rule{*fault, 0, {}};
        std::string_view rest = cut == std::string_view::npos ? std::string_view() : item.substr(cut);
        while (!rest.empty()) {
            const char kind = rest[0];
            rest.remove_prefix(1);
            const size_t next = rest.find_first_of(":@");
            const std::string_view number = rest.substr(0, next);
            rest = next == std::string_view::npos ? std::string_view() : rest.substr(next);
            bool ok = false;
            if (kind == ':') {
                double rate = -1;
                auto [p, ec] = std::from_chars(number.data(), number.data() + number.size(), rate);
                ok = ec == std::errc() && p == number.data() + number.size() && rate >= 0 && rate <= 1;
                rule.rate = rate;
            } else {
                int64_t at = -1;
                auto [p, ec] = std::from_chars(number.data(), number.data() + number.size(), at);
                ok = ec == std::errc() && p == number.data() + number.size() && at >= 0;
                rule.schedule.push_back(at);
            }
            if (!ok)
                return unexpected(ErrorCode::InvalidArgument,
                                  "fault rule '" + std::string(item) + "': expected NAME:RATE (0..1) and/or NAME@COUNT");
        }
        rules.push_back(std::move(rule));
    }
    return rules;
}

}  // namespace brdfkit
