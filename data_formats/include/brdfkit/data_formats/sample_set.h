// sample_set.h — measured BRDF samples: the `*.samples.csv` sample set / journal (docs/formats.md),
// its reader and writer, the append-only journal a capture run writes, and band reduction
// (spectral → linear Rec.709 RGB or CIE XYZ).
//
// File layout (text, UTF-8, '\n' line ends):
//
//   # brdfkit-samples v1 {"units":"1/sr","bands":[{"name":"r","center_nm":0},...],...}
//   index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,f_r,u_r,f_g,u_g,f_b,u_b,exposure_us,saturated,t_s
//   0,45,0,30,180,45,15.000000000000002,180,0.125,0.002,...,1200,0,12.5
//
// * Line 1 is the magic `# brdfkit-samples v1 ` followed by one JSON object on the same line
//   (metadata: source, material, provenance; the writer always sets "units" = "1/sr" and "bands",
//   the list of bands with their centres, which must agree with the header row).
// * Line 2 is the header row, exactly these column names: the eight geometry columns, then
//   `f_B,u_B` for each band B, then `exposure_us,saturated,t_s`.
// * Then one row per measured geometry, append-only, each ending in '\n'.
//
// Columns and units:
// * Angles in degrees, sample frame, normal +z: θi, φi of ωi (toward the light), θo, φo of ωo
//   (toward the viewer), θ ∈ [0, 90]; and the (σ, ϑ, φ) coordinates of coords.h for the same
//   pair, φ signed in (−180, 180] as to_specular() returns it (fill_specular_coords()).
// * `f_B`: the BRDF in 1/sr (no cosine factor), finite (NaN/Inf are rejected; negative values,
//   which noisy dark-subtracted measurements produce, are kept).
// * `u_B`: the standard uncertainty of f_B in 1/sr, finite and ≥ 0, or an EMPTY field when it is
//   unknown (imports of data without uncertainties). In memory an unknown value is NaN.
// * `exposure_us`: the camera exposure in µs (empty = unknown, NaN in memory); `saturated`:
//   0 or 1; `t_s`: seconds since the start of the run (empty = unknown, NaN in memory).
// * Band names B: `r`,`g`,`b` (linear Rec.709), `x`,`y`,`z` (CIE 1931 XYZ), or a wavelength such
//   as `550nm` (any decimal number followed by "nm").
// Numbers are written in the shortest form that reads back to the same double (std::to_chars),
// so write → read is exact.
//
// Torn rows: a journal is written one row per write(2) + fsync, so a crash can leave only the
// LAST row incomplete. Readers drop a last row that has no '\n', the wrong field count or a value
// that does not parse, and report it; any bad row before the last is an error that names the file,
// the line and the column.
#pragma once
#include <brdfkit/core/result.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// The magic that starts line 1 of every sample set, followed by a space and the JSON metadata.
inline constexpr std::string_view kSampleSetMagic = "# brdfkit-samples v1";
// Readers refuse files with more bands than this (no allocation from an untrusted count).
inline constexpr int kMaxSampleBands = 4096;

struct Band {
    std::string name;      // "r","g","b","x","y","z", or a wavelength such as "550nm"
    double center_nm = 0;  // the wavelength for spectral bands, 0 for r/g/b/x/y/z

    bool spectral() const { return center_nm > 0; }
    bool operator==(const Band&) const = default;
    std::string to_string() const;
};

// A band named "<λ>nm" with its centre (the name uses the shortest round-trip form of λ).
Band spectral_band(double center_nm);
// Parses a band name. Errors: Malformed if it is not r/g/b/x/y/z or a positive finite "<λ>nm".
[[nodiscard]] Result<Band> parse_band_name(std::string_view name);

struct Sample {
    int64_t index = 0;  // position in the run (imports: the row's order in the source file)
    double theta_i_deg = 0, phi_i_deg = 0;  // ωi, toward the light
    double theta_o_deg = 0, phi_o_deg = 0;  // ωo, toward the viewer
    double sigma_deg = 0, vartheta_deg = 0, phi_deg = 0;  // (σ, ϑ, φ) of coords.h, φ signed
    std::vector<double> f;  // BRDF per band, 1/sr
    std::vector<double> u;  // standard uncertainty per band, 1/sr; NaN = unknown
    double exposure_us = std::numeric_limits<double>::quiet_NaN();  // NaN = unknown
    bool saturated = false;
    double t_s = std::numeric_limits<double>::quiet_NaN();  // NaN = unknown

    std::string to_string() const;
};

struct SampleSet {
    nlohmann::json metadata = nlohmann::json::object();  // must be a JSON object
    std::vector<Band> bands;
    std::vector<Sample> samples;

    // One line: band names, sample count, metadata keys.
    std::string to_string() const;
};

struct SampleReadReport {
    bool dropped_torn_row = false;  // the last row was incomplete and was dropped
    std::string torn_row_reason;    // why (no newline, field count, unparsable value)
    int64_t rows = 0;               // complete rows read
    uint64_t valid_bytes = 0;       // bytes up to the end of the last complete row
};

// Fills sigma/vartheta/phi from theta_i/phi_i/theta_o/phi_o with coords.h's to_specular().
void fill_specular_coords(Sample& sample);

// Reads a whole sample set. Errors: NotFound/Io/LimitExceeded (file_io.h), Malformed (missing or
// wrong magic, bad JSON, header row not as specified, a bad row before the last — named by file,
// line and column), Unsupported (a version other than v1). A torn last row is dropped and noted in
// `report`, not an error.
[[nodiscard]] Result<SampleSet> read_sample_set(const std::filesystem::path& file,
                                                SampleReadReport* report = nullptr);
// Parses sample-set text; `name` is used in error messages in place of a file name.
[[nodiscard]] Result<SampleSet> parse_sample_set(std::string_view text, std::string_view name,
                                                 SampleReadReport* report = nullptr);

// Checks what the format requires of a set before it is written: metadata is an object, every
// sample has one f and one u per band, angles finite and θ in [0, 90], f finite, u ≥ 0 or NaN,
// exposure/t_s finite or NaN. Errors: InvalidArgument naming the sample.
[[nodiscard]] Result<void> validate_sample_set(const SampleSet& set);
// The whole file as text (line 1, header row, rows); `set` must pass validate_sample_set.
[[nodiscard]] Result<std::string> format_sample_set(const SampleSet& set);
// Writes the whole file atomically (temporary file, fsync, rename). Errors: InvalidArgument, Io.
[[nodiscard]] Result<void> write_sample_set(const SampleSet& set, const std::filesystem::path& file);

// The append-only journal a capture run writes: one row per append(), written with a single
// write(2) on an O_APPEND descriptor and fsync'ed before append() returns, so a sample that was
// reported as journaled survives a crash or power cut. The file is locked (flock, exclusive) while
// the journal is open, so two runs cannot interleave rows. Move-only; not thread-safe (one thread
// appends).
class SampleJournal {
  public:
    // Creates a new journal with its first two lines. Errors: InvalidArgument (bad metadata or
    // bands), Io (including: the file already exists — a journal is never overwritten).
    [[nodiscard]] static Result<SampleJournal> create(const std::filesystem::path& file,
                                                      nlohmann::json metadata,
                                                      std::vector<Band> bands);
    // Opens an existing journal to resume it: validates line 1, the header row and every complete
    // row; truncates a torn last row (ftruncate to the end of the last complete row, then fsync),
    // noting it in `report`; and positions at the end. `existing`, if given, receives the samples
    // already there (so a runner can skip the geometries it has). Errors as read_sample_set, plus
    // Io when the file is locked by another journal or cannot be truncated.
    [[nodiscard]] static Result<SampleJournal> open_append(const std::filesystem::path& file,
                                                           SampleReadReport* report = nullptr,
                                                           SampleSet* existing = nullptr);

    SampleJournal(SampleJournal&& other) noexcept;
    SampleJournal& operator=(SampleJournal&& other) noexcept;
    SampleJournal(const SampleJournal&) = delete;
    SampleJournal& operator=(const SampleJournal&) = delete;
    ~SampleJournal();

    // Appends one row and syncs it. Errors: InvalidArgument (wrong band count, NaN angles or f —
    // nothing is written), Io (the write or the sync failed: the journal tries to cut the file back
    // to its previous length; if that fails too it refuses all further appends).
    [[nodiscard]] Result<void> append(const Sample& sample);

    const std::vector<Band>& bands() const { return bands_; }
    const nlohmann::json& metadata() const { return metadata_; }
    const std::filesystem::path& path() const { return path_; }
    // Rows in the file (existing ones plus those appended).
    int64_t samples_count() const { return count_; }
    // One past the largest index in the file (0 for an empty journal): the next sample's index.
    int64_t next_index() const { return next_index_; }

  private:
    SampleJournal() = default;

    std::filesystem::path path_;
    nlohmann::json metadata_;
    std::vector<Band> bands_;
    int fd_ = -1;
    int64_t count_ = 0;
    int64_t next_index_ = 0;
    uint64_t size_bytes_ = 0;  // file length after the last complete row
    bool broken_ = false;      // a failed append could not be undone
};

// Band reduction to colour, only on request. Spectral bands → XYZ with the CIE 1931 2° observer
// under D65 (color.h's spectral_to_xyz_weights: f ≡ 1 gives Y = 1), then → linear Rec.709 RGB
// (D65 white) for Rgb. XYZ ⇄ RGB and the identity are supported too. Each output is a linear
// combination Σ_k w_k f_k of the inputs; uncertainties propagate as independent:
// u² = Σ_k w_k² u_k² (an unknown input u, NaN, makes the output u unknown).
enum class BandReduction { Rgb, Xyz };
// Errors: InvalidArgument if the bands are neither all spectral, nor exactly r,g,b, nor x,y,z
// (or the colour tables reject the wavelengths, e.g. outside 300–830 nm).
[[nodiscard]] Result<SampleSet> reduce_bands(const SampleSet& set, BandReduction to);

}  // namespace brdfkit
