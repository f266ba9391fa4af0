// file_io.h — the file primitives every reader and writer shares: bounded whole-file reads and
// atomic, synced writes (a crash leaves the old file or the new one, never half of either).
#pragma once
#include <brdfkit/core/result.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace brdfkit {

// The largest file any reader loads whole; above it readers answer LimitExceeded.
inline constexpr uint64_t kMaxFileBytes = uint64_t(2) << 30;  // 2 GiB

// Reads all of `file`. Errors: NotFound, Io, LimitExceeded (file larger than `max_bytes`).
[[nodiscard]] Result<std::string> read_file_bytes(const std::filesystem::path& file,
                                                  uint64_t max_bytes = kMaxFileBytes);

// Writes `bytes` to a temporary file beside `file`, fsyncs it, renames it over `file` and
// fsyncs the folder. Errors: Io (with the OS reason).
[[nodiscard]] Result<void> write_file_atomic(const std::filesystem::path& file,
                                             std::string_view bytes);

// "name.ext" lower-cased extension without the dot ("" if none), for dispatch by file type.
std::string lower_extension(const std::filesystem::path& file);

}  // namespace brdfkit
