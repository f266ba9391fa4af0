// aravis_util.h — private to acquisition/src: RAII over Aravis' GObjects and GErrors, and the
// mapping of Aravis errors to brdfkit's codes (camera_aravis.h). With camera_aravis*.cpp the
// only place that sees arv.h.
#pragma once
#include <brdfkit/core/result.h>

#include <arv.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>

namespace brdfkit::internal {

namespace embedded {
// acquisition/genicam/brdfkit-gv-sim.xml and its SHA-1 (cmake/embed_file.cmake).
std::span<const uint8_t> gv_sim_genicam_xml();
std::span<const uint8_t> gv_sim_genicam_xml_sha1();
}  // namespace embedded

struct GObjectUnref {
    void operator()(gpointer p) const {
        if (p) g_object_unref(p);
    }
};
template <typename T>
using GObjectPtr = std::unique_ptr<T, GObjectUnref>;

// A GError** for one Aravis call, freed whatever happens; `code()` maps what Aravis said.
class GErrorHolder {
  public:
    GErrorHolder() = default;
    GErrorHolder(const GErrorHolder&) = delete;
    GErrorHolder& operator=(const GErrorHolder&) = delete;
    ~GErrorHolder() { g_clear_error(&error_); }

    GError** out() {
        g_clear_error(&error_);
        return &error_;
    }
    explicit operator bool() const { return error_ != nullptr; }
    std::string message() const { return error_ ? error_->message : ""; }
    ErrorCode code() const;

  private:
    GError* error_ = nullptr;
};

// "<what>: <Aravis' message>" with the code Aravis' error domain maps to.
Unexpected aravis_error(const GErrorHolder& error, const std::string& what);

}  // namespace brdfkit::internal
