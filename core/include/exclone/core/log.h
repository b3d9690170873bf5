// Library logging: quiet by default, redirectable sink (after Open3D's
// Logger::SetPrintFunction). Libraries log through these functions; the CLI
// or the viewer decides where text goes and how much of it is shown.
#pragma once

#include <functional>
#include <sstream>
#include <string>
#include <string_view>

namespace exclone {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

/// Receives every message at or above the current level.
using LogSink = std::function<void(LogLevel, std::string_view)>;

/// Replaces the sink (default: discard everything). Thread-safe.
void SetLogSink(LogSink sink);
/// Messages below `level` are dropped before formatting reaches the sink.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
/// Sends one message to the sink if `level` passes the filter. Thread-safe.
void Log(LogLevel level, std::string_view message);

/// Formats its arguments with operator<< and logs them.
template <typename... Args>
void LogAt(LogLevel level, const Args&... args) {
  if (level < GetLogLevel()) return;
  std::ostringstream os;
  (os << ... << args);
  Log(level, os.str());
}
template <typename... Args>
void LogDebug(const Args&... args) { LogAt(LogLevel::kDebug, args...); }
template <typename... Args>
void LogInfo(const Args&... args) { LogAt(LogLevel::kInfo, args...); }
template <typename... Args>
void LogWarning(const Args&... args) { LogAt(LogLevel::kWarning, args...); }

}  // namespace exclone
