// sample_set_check.h — the invariant shared by the sample-set and measured-import fuzz targets:
// whatever a reader accepts is a valid SampleSet (validate_sample_set passes), and it writes and
// reads back exactly (format_sample_set → parse_sample_set gives the same bands and samples,
// bit for bit: the writer uses shortest round-trip doubles).
#pragma once
#include <brdfkit/data_formats/sample_set.h>

#include "fuzz_util.h"

namespace brdfkit::fuzz {

inline void check_sample_set_roundtrip(const SampleSet& set) {
    auto valid = validate_sample_set(set);
    BRDFKIT_CHECK_MSG(valid, "a reader accepted an invalid sample set: " << valid.error().to_string());
    auto text = format_sample_set(set);
    BRDFKIT_CHECK_MSG(text, "an accepted sample set does not format: " << text.error().to_string());
    SampleReadReport report;
    auto again = parse_sample_set(*text, "reformatted", &report);
    BRDFKIT_CHECK_MSG(again, "a formatted sample set does not re-parse: " << again.error().to_string());
    BRDFKIT_CHECK(!report.dropped_torn_row);
    BRDFKIT_CHECK(again->bands == set.bands);
    BRDFKIT_CHECK(again->samples.size() == set.samples.size());
    for (size_t i = 0; i < set.samples.size(); ++i) {
        const Sample& a = set.samples[i];
        const Sample& b = again->samples[i];
        BRDFKIT_CHECK(a.index == b.index && a.saturated == b.saturated);
        const double av[] = {a.theta_i_deg, a.phi_i_deg, a.theta_o_deg, a.phi_o_deg, a.sigma_deg,
                             a.vartheta_deg, a.phi_deg, a.exposure_us, a.t_s};
        const double bv[] = {b.theta_i_deg, b.phi_i_deg, b.theta_o_deg, b.phi_o_deg, b.sigma_deg,
                             b.vartheta_deg, b.phi_deg, b.exposure_us, b.t_s};
        for (size_t k = 0; k < std::size(av); ++k)
            BRDFKIT_CHECK_MSG(same(av[k], bv[k]), "sample " << i << " field " << k << ": " << av[k] << " -> " << bv[k]);
        BRDFKIT_CHECK(a.f.size() == b.f.size() && a.u.size() == b.u.size());
        for (size_t k = 0; k < a.f.size(); ++k) BRDFKIT_CHECK(same(a.f[k], b.f[k]) && same(a.u[k], b.u[k]));
    }
}

}  // namespace brdfkit::fuzz
