// log.h — libraries log, they never print to stdout. One Logger per module; the sink is
// process-wide (stderr by default) so the CLI can route, silence or capture messages.
#pragma once
#include <functional>
#include <sstream>
#include <string>
#include <string_view>

namespace brdfkit {

enum class LogLevel { Debug = 0, Info = 1, Warning = 2, Error = 3, Off = 4 };

using LogSink = std::function<void(LogLevel, std::string_view module, std::string_view message)>;

// Replaces the sink (nullptr restores stderr). Thread-safe.
void set_log_sink(LogSink sink);
// Messages below `level` are dropped. Default: Info, or BRDFKIT_LOG_LEVEL=debug|info|warning|error|off.
void set_log_level(LogLevel level);
LogLevel log_level();

class Logger {
  public:
    explicit constexpr Logger(std::string_view module) : module_(module) {}

    void debug(std::string_view message) const { write(LogLevel::Debug, message); }
    void info(std::string_view message) const { write(LogLevel::Info, message); }
    void warning(std::string_view message) const { write(LogLevel::Warning, message); }
    void error(std::string_view message) const { write(LogLevel::Error, message); }
    bool enabled(LogLevel level) const { return level >= log_level(); }
    void write(LogLevel level, std::string_view message) const;

  private:
    std::string_view module_;
};

// Formats any streamable values into one string: log.info(str("read ", n, " rows")).
template <typename... Args>
std::string str(const Args&... args) {
    std::ostringstream os;
    (os << ... << args);
    return os.str();
}

}  // namespace brdfkit
