#include <brdfkit/core/log.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace brdfkit {
namespace {

LogLevel level_from_environment() {
    const char* v = std::getenv("BRDFKIT_LOG_LEVEL");
    if (!v) return LogLevel::Info;
    if (!std::strcmp(v, "debug")) return LogLevel::Debug;
    if (!std::strcmp(v, "warning")) return LogLevel::Warning;
    if (!std::strcmp(v, "error")) return LogLevel::Error;
    if (!std::strcmp(v, "off")) return LogLevel::Off;
    return LogLevel::Info;
}

std::atomic<LogLevel>& current_level() {
    static std::atomic<LogLevel> level{level_from_environment()};
    return level;
}

std::mutex& sink_mutex() {
    static std::mutex m;
    return m;
}

LogSink& current_sink() {
    static LogSink sink;
    return sink;
}

const char* level_name(LogLevel level) {
    switch (level) {
        case LogLevel::Debug: return "debug";
        case LogLevel::Info: return "info";
        case LogLevel::Warning: return "warning";
        case LogLevel::Error: return "error";
        case LogLevel::Off: break;
    }
    return "";
}

}  // namespace

void set_log_sink(LogSink sink) {
    std::lock_guard lock(sink_mutex());
    current_sink() = std::move(sink);
}

void set_log_level(LogLevel level) { current_level() = level; }
LogLevel log_level() { return current_level(); }

void Logger::write(LogLevel level, std::string_view message) const {
    if (level < log_level() || level == LogLevel::Off) return;
    std::lock_guard lock(sink_mutex());
    if (current_sink()) {
        current_sink()(level, module_, message);
        return;
    }
    std::fprintf(stderr, "[%s] %.*s: %.*s\n", level_name(level), static_cast<int>(module_.size()),
                 module_.data(), static_cast<int>(message.size()), message.data());
}

}  // namespace brdfkit
