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
// syncs the folder (sync_folder). Errors: Io (with the OS reason).
[[nodiscard]] Result<void> write_file_atomic(const std::filesystem::path& file,
                                             std::string_view bytes);

// The one policy for folders: after a file or folder is created, renamed or removed in `dir`,
// fsync `dir` itself so the new name survives a power cut. A file system that cannot sync a
// folder (EINVAL, ENOTSUP: some FUSE and network mounts) is not an error — there is nothing
// more to do there; any other failure is. A folder published whole (a capture session) is
// built under a temporary name beside its target, renamed into place, then its parent synced.
// Errors: Io (the folder, with the OS reason).
[[nodiscard]] Result<void> sync_folder(const std::filesystem::path& dir);
// sync_folder of the folder that holds `path` ("." for a bare name).
[[nodiscard]] Result<void> sync_parent_folder(const std::filesystem::path& path);

// "name.ext" lower-cased extension without the dot ("" if none), for dispatch by file type.
std::string lower_extension(const std::filesystem::path& file);

}  // namespace brdfkit
