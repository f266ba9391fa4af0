// test_util.h — small helpers shared by the test suites: a per-test temporary folder, whole-file
// byte I/O, capturing or silencing the log, and the path of the shared reference data.
// Header-only so every test executable gets them without a library; all in brdfkit::test.
#pragma once
#include <brdfkit/core/log.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <string_view>
#include <system_error>

#ifdef _WIN32
#include <process.h>
#else
#include <unistd.h>
#endif

namespace brdfkit::test {

namespace detail {

inline long process_id() {
#ifdef _WIN32
    return long(::_getpid());
#else
    return long(::getpid());
#endif
}

// "Suite.Name" of the running gtest test, reduced to [A-Za-z0-9_-] (parameterised tests carry
// '/' in their names) and cut to a length that keeps the folder name well inside NAME_MAX.
// Empty outside a test body (e.g. in a static initialiser).
inline std::string current_test_tag() {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    if (!info) return {};
    std::string tag = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : tag) {
        const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                          c == '_' || c == '-';
        if (!keep) c = '_';
    }
    constexpr size_t kMaxTag = 96;
    if (tag.size() > kMaxTag) tag.resize(kMaxTag);
    return tag;
}

}  // namespace detail

/**
 * A fresh, empty folder under std::filesystem::temp_directory_path(), removed with everything in
 * it when the object goes out of scope.
 *
 * The name is brdfkit-test-<pid>-<n>[-<Suite.Name>]: the process id separates concurrent test
 * processes (ctest -j), the process-wide counter n separates several TempDirs in one process or
 * test, and the sanitised gtest test name tells whose leftovers a folder is if a test is killed.
 * A folder that already exists (a stale one from an earlier process with the same pid) is never
 * reused or deleted: the counter moves on until create_directory makes a new one.
 * Throws std::filesystem::filesystem_error if the folder cannot be created.
 */
class TempDir {
  public:
    TempDir() {
        static std::atomic<unsigned long> counter{0};
        const std::filesystem::path base = std::filesystem::temp_directory_path();
        const std::string tag = detail::current_test_tag();
        do {
            std::string name = "brdfkit-test-" + std::to_string(detail::process_id()) + "-" +
                               std::to_string(counter.fetch_add(1));
            if (!tag.empty()) name += "-" + tag;
            path_ = base / name;
        } while (!std::filesystem::create_directory(path_));
    }
    ~TempDir() {
        std::error_code ec;  // never throw from a destructor; a leftover folder is harmless
        std::filesystem::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;

    /// The folder itself.
    const std::filesystem::path& path() const { return path_; }
    /// A path inside the folder (the file need not exist).
    std::filesystem::path operator/(std::string_view name) const { return path_ / name; }
    /// Writes `bytes` verbatim to the file `name` inside the folder (created or truncated) and
    /// returns its path. A failed write is reported as a gtest failure.
    std::filesystem::path write(std::string_view name, std::string_view bytes) const;

  private:
    std::filesystem::path path_;
};

/// Writes `bytes` verbatim (binary, truncating) to `file`. A failure to open or write the file
/// is a gtest failure naming the file, so a broken fixture does not masquerade as a reader bug.
inline void write_bytes(const std::filesystem::path& file, std::string_view bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.close();
    if (!out) ADD_FAILURE() << "test::write_bytes: could not write " << bytes.size() << " bytes to " << file;
}

/// The whole content of `file`, byte for byte; empty if the file is missing or unreadable.
inline std::string read_bytes(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline std::filesystem::path TempDir::write(std::string_view name, std::string_view bytes) const {
    std::filesystem::path file = *this / name;
    write_bytes(file, bytes);
    return file;
}

/**
 * Collects the messages of level Warning and above while alive, through set_log_sink, so tests
 * can assert that a reader warned (and about what). Messages below the current log level are
 * dropped before any sink sees them, as always. The destructor restores the default (stderr)
 * sink. The sink may be called from any thread; warnings() may be called concurrently with it.
 * Only one LogCapture should be alive at a time: the sink is process-wide.
 */
class LogCapture {
  public:
    LogCapture() {
        set_log_sink([this](LogLevel level, std::string_view, std::string_view message) {
            std::lock_guard lock(mutex_);
            if (level >= LogLevel::Warning) warnings_.append(message).append("\n");
        });
    }
    // set_log_sink takes the logger's mutex, which is also held while a sink runs, so no call
    // into this object is still in flight once it returns.
    ~LogCapture() { set_log_sink(nullptr); }
    LogCapture(const LogCapture&) = delete;
    LogCapture& operator=(const LogCapture&) = delete;

    /// Every captured message so far, each followed by '\n'.
    std::string warnings() const {
        std::lock_guard lock(mutex_);
        return warnings_;
    }

  private:
    mutable std::mutex mutex_;
    std::string warnings_;
};

/// Raises the log level to Error while alive (so tests that provoke hundreds of expected
/// warnings stay readable) and restores the previous level at destruction.
class QuietLog {
  public:
    QuietLog() : saved_(log_level()) { set_log_level(LogLevel::Error); }
    ~QuietLog() { set_log_level(saved_); }
    QuietLog(const QuietLog&) = delete;
    QuietLog& operator=(const QuietLog&) = delete;

  private:
    LogLevel saved_;
};

/// A file of the shared reference data: BRDFKIT_SHARED_DATA_DIR / relative.
inline std::filesystem::path shared_data(std::string_view relative) {
    return std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / relative;
}

/// Records a measured number as a property of the running test, with 6 significant digits
/// (GoogleTest's own overloads take an int or a string; std::to_string would print 1e-16 as
/// 0.000000). bench/run reads these from `--gtest_output=json:` to write docs/accuracy.md.
inline void record_measurement(const std::string& key, double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", value);
    ::testing::Test::RecordProperty(key, text);
}

/// Records a count exactly (GoogleTest's int overload would overflow past 2^31).
inline void record_count(const std::string& key, unsigned long long count) {
    ::testing::Test::RecordProperty(key, std::to_string(count));
}

}  // namespace brdfkit::test
