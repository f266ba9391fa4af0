// measured_import.h — readers of measured BRDF data from other tools, each producing the same
// SampleSet a capture run journals (sample_set.h): angles in degrees in the sample frame, σ/ϑ/φ
// filled by coords.h, f in 1/sr, unknown uncertainties NaN, spectral data left spectral (reduce to
// colour with reduce_bands() only when asked).
//
// Every reader loads the whole file through read_file_bytes (bounded size; the parse_* entry points
// take the text in memory and do the same checks), refuses NaN/Inf,
// wrong column counts, out-of-range angles, missing or contradictory headers and empty files with
// an error that names the file and the line, and never allocates from an untrusted count beyond
// kMaxSampleBands bands. The metadata records the source file name (not its path), the format,
// the material when the file names it, the header lines, and how units were established.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/sample_set.h>

#include <filesystem>
#include <string_view>

namespace brdfkit {

// ALTA rows stored as f·cos θo (INV_STERADIAN_COSINE_FACTOR) are divided by cos θo; rows with
// cos θo below this (θo > 89.94°) carry no usable f and are dropped, counted in the metadata
// ("import"."rows_dropped_grazing") and logged.
inline constexpr double kAltaMinCosThetaO = 1e-3;

// Cornell PCG data as pbrt-v2's `measured` material reads it ("irregular isotropic", *.brdf):
// `#` comment lines (credit and material), the band count, the wavelengths in nm, then one line
// per sample `theta_i phi_i theta_s phi_s v_1 .. v_N` with the angles in RADIANS. Bands are named
// "<λ>nm". The files do not state their units; that the values are 1/sr is inferred from pbrt's
// use of them, and the metadata says so ("units_note").
// Errors: NotFound/Io/LimitExceeded, Malformed (line-numbered).
[[nodiscard]] Result<SampleSet> read_cornell_brdf(const std::filesystem::path& file);
// The same from text in memory (fuzzing, tests); `name` stands for the file in messages and its
// last path component is recorded as "source_file".
[[nodiscard]] Result<SampleSet> parse_cornell_brdf(std::string_view text, std::string_view name);

// ALTA text data (*.alta, *.dat): `#DIM nin nout`, `#VS k`, `#PARAM_IN`, `#PARAM_OUT`, then rows
// of nin inputs, nout outputs and the confidence columns of #VS, whitespace-separated.
//  * PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI (nin 3): θl, θv·cos Δφ, θv·sin Δφ in radians. As in
//    ALTA's params::to_cartesian: ωi = (sin θl, 0, cos θl) (φi = 0), ωo at θv = hypot(x, y) and
//    azimuth atan2(y, x).
//  * PARAM_IN COS_TH (nin 1): cos θh of a 1-D slice. ALTA converts it with
//    half_to_cartesian(acos(x), 0, 0, 0), i.e. θd = 0: ωi = ωo = the half vector, so each row is
//    the retro-reflection geometry θi = θo = θh, φi = φo = 0 (σ = θh, ϑ = 2θh, φ = 0). We use the
//    same reading; the file itself says only "sliced the TH_TD_PD space".
//  * PARAM_OUT INV_STERADIAN (f, one band named "y": an unspecified single channel),
//    INV_STERADIAN_COSINE_FACTOR (f·cos θo, ALTA's params.h: "weighted by the cosine factor of the
//    output direction" — the view direction; divided out here, see kAltaMinCosThetaO),
//    RGB_COLOR (bands r,g,b, taken as f in 1/sr), XYZ_COLOR (bands x,y,z).
//  * #VS 0: no uncertainty (u unknown). #VS 1: one column per output after the outputs, a
//    symmetric interval half-width; #VS 2: two columns per output, the interval's lower and upper
//    bound. ALTA does not state the coverage of these intervals; u is set to the half-width
//    (half of upper − lower for #VS 2), i.e. the interval is read as ±1 standard uncertainty.
//    (ALTA's own text reader takes interval columns for the first output only; we want them for
//    every output, which is the same when nout = 1.)
// Other parametrisations, #FORMAT binary and ENERGY outputs: Unsupported, naming the value.
[[nodiscard]] Result<SampleSet> read_alta(const std::filesystem::path& file);
[[nodiscard]] Result<SampleSet> parse_alta(std::string_view text, std::string_view name);

// ASTM E1392 style text (*.astm): header lines `KEY value` (SOURCE, SAMPLE, DATE, NUM_POINTS, ...;
// all kept in the metadata), ending with `VARS theta_i,phi_i,theta_s,phi_s,<channels...>`, then one
// comma-separated row per sample. Channels: R,G,B → bands r,g,b; X,Y,Z → x,y,z; "550nm" (or a bare
// number) → a spectral band; a single channel named BRDF → band "y". Values are f in 1/sr.
// Angles: degrees by default (the brdfkit convention for this import). Note that libbsdf's
// AstmReader reads these files in radians; pass AngleUnit::Radians for such files. A negative
// θ is read as the same direction across the normal, (|θ|, φ + 180°), as in-plane scans write it.
// θ > 90° (transmission) is Unsupported. NUM_POINTS, if present, must equal the row count.
enum class AngleUnit { Degrees, Radians };
struct AstmOptions {
    AngleUnit angle_unit = AngleUnit::Degrees;
};
[[nodiscard]] Result<SampleSet> read_astm(const std::filesystem::path& file, const AstmOptions& options = {});
[[nodiscard]] Result<SampleSet> parse_astm(std::string_view text, std::string_view name,
                                           const AstmOptions& options = {});

// By name, then by content: *.samples.csv → read_sample_set; *.brdf → Cornell; *.alta, *.dat →
// ALTA; *.astm → ASTM. Files with another name are recognised by their first line ("# brdfkit-
// samples", "#DIM", "VARS" among the leading lines, "# num wls"). Errors: Unsupported for anything
// else, plus those of the chosen reader. A torn last row of a sample set is dropped and logged.
[[nodiscard]] Result<SampleSet> read_measured(const std::filesystem::path& file);

}  // namespace brdfkit
