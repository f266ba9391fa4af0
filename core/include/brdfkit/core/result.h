// result.h — Result<T>: a value or an Error, with std::expected's names (g++ 12 has no
// <expected> in C++20). Expected failures — a missing or malformed file, an unsupported version,
// a USB timeout — travel as Results; broken invariants are BRDFKIT_CHECK failures (check.h).
#pragma once
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

namespace brdfkit {

enum class ErrorCode {
    NotFound,         // a file, device or named item does not exist
    Malformed,        // input exists but breaks its format (the message names the field)
    Unsupported,      // a valid input we do not handle (version, encoding, feature)
    InvalidArgument,  // a caller's value is outside its domain
    Io,               // the operating system refused a read, write or sync
    Timeout,          // a device did not answer in time
    Protocol,         // a device answered with bytes that break its protocol
    Transfer,         // a USB transfer failed (stall, overflow, ...)
    NotConnected,     // the device went away (unplugged)
    LimitExceeded,    // a size from an untrusted source is above our stated cap
    Cancelled,        // the user or a signal stopped the work (Ctrl-C); nothing is broken
    MechanicalFault,  // a stage did not do what it was told (limit switch, lost steps, a shutter or
                      // sample changer off its place, homing unfinished): re-home before going on
    Calibration,      // a measurement's references cannot be trusted (the black level moved, the
                      // white reference saturates or gives no signal): measure them again
};

const char* to_string(ErrorCode code);

struct Error {
    ErrorCode code = ErrorCode::Malformed;
    std::string message;  // one sentence naming the file or device and what is wrong

    std::string to_string() const;
};

// Tag type so `return unexpected(...)` reads like std::expected code.
struct Unexpected {
    Error error;
};
inline Unexpected unexpected(Error error) { return Unexpected{std::move(error)}; }
inline Unexpected unexpected(ErrorCode code, std::string message) {
    return Unexpected{Error{code, std::move(message)}};
}

namespace internal {
[[noreturn]] void result_access_failed(const Error* error, const char* what);
}  // namespace internal

template <typename T>
class [[nodiscard]] Result {
  public:
    Result(T value) : state_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit by design
    Result(Unexpected u) : state_(std::in_place_index<1>, std::move(u.error)) {}  // NOLINT
    Result(Error e) : state_(std::in_place_index<1>, std::move(e)) {}  // NOLINT

    bool has_value() const { return state_.index() == 0; }
    explicit operator bool() const { return has_value(); }

    T& value() & {
        if (!has_value()) internal::result_access_failed(&std::get<1>(state_), "value()");
        return std::get<0>(state_);
    }
    const T& value() const& {
        if (!has_value()) internal::result_access_failed(&std::get<1>(state_), "value()");
        return std::get<0>(state_);
    }
    T&& value() && {
        if (!has_value()) internal::result_access_failed(&std::get<1>(state_), "value()");
        return std::get<0>(std::move(state_));
    }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }
    T&& operator*() && { return std::move(*this).value(); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }

    const Error& error() const {
        if (has_value()) internal::result_access_failed(nullptr, "error()");
        return std::get<1>(state_);
    }
    template <typename U>
    T value_or(U&& fallback) const& {
        return has_value() ? std::get<0>(state_) : static_cast<T>(std::forward<U>(fallback));
    }

  private:
    std::variant<T, Error> state_;
};

template <>
class [[nodiscard]] Result<void> {
  public:
    Result() = default;
    Result(Unexpected u) : error_(std::move(u.error)), ok_(false) {}  // NOLINT
    Result(Error e) : error_(std::move(e)), ok_(false) {}  // NOLINT

    bool has_value() const { return ok_; }
    explicit operator bool() const { return ok_; }
    void value() const {
        if (!ok_) internal::result_access_failed(&error_, "value()");
    }
    const Error& error() const {
        if (ok_) internal::result_access_failed(nullptr, "error()");
        return error_;
    }

  private:
    Error error_;
    bool ok_ = true;
};

// Propagates an error from an expression returning Result<...>: BRDFKIT_TRY(write_header(f));
#define BRDFKIT_TRY(expr)                                          \
    do {                                                           \
        auto brdfkit_try_result_ = (expr);                         \
        if (!brdfkit_try_result_) return brdfkit_try_result_.error(); \
    } while (false)

}  // namespace brdfkit
