#include <brdfkit/core/check.h>
#include <brdfkit/core/result.h>

#include <cstdio>
#include <cstdlib>

namespace brdfkit {

const char* to_string(ErrorCode code) {
    switch (code) {
        case ErrorCode::NotFound: return "not found";
        case ErrorCode::Malformed: return "malformed";
        case ErrorCode::Unsupported: return "unsupported";
        case ErrorCode::InvalidArgument: return "invalid argument";
        case ErrorCode::Io: return "I/O error";
        case ErrorCode::Timeout: return "timeout";
        case ErrorCode::Protocol: return "protocol error";
        case ErrorCode::Transfer: return "transfer error";
        case ErrorCode::NotConnected: return "not connected";
        case ErrorCode::LimitExceeded: return "limit exceeded";
        case ErrorCode::Cancelled: return "cancelled";
        case ErrorCode::MechanicalFault: return "mechanical fault";
        case ErrorCode::Calibration: return "calibration error";
    }
    return "unknown error";
}

std::string Error::to_string() const { return message; }

namespace internal {

void check_failed(const char* file, int line, const char* condition, const std::string& message) {
    std::fprintf(stderr, "brdfkit: internal error at %s:%d: check '%s' failed%s%s\n", file, line,
                 condition, message.empty() ? "" : ": ", message.c_str());
    std::fflush(stderr);
    std::abort();
}

void result_access_failed(const Error* error, const char* what) {
    check_failed(__FILE__, __LINE__, what,
                 error ? "Result holds an error: " + error->message
                       : std::string("Result holds a value, not an error"));
}

}  // namespace internal
}  // namespace brdfkit
