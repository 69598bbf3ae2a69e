#include "magpie/runtime/log.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "magpie/runtime/clock.hpp"

namespace magpie::runtime {
namespace {

LogLevel InitialLevel() {
  LogLevel level = LogLevel::kInfo;
  if (const char* env = std::getenv("MAGPIE_LOG_LEVEL")) ParseLogLevel(env, &level);
  return level;
}

std::atomic<int>& LevelStorage() {
  static std::atomic<int> level{static_cast<int>(InitialLevel())};
  return level;
}

std::mutex& WriteMutex() {
  static std::mutex m;
  return m;
}

const char* LevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "DEBUG";
    case LogLevel::kInfo:
      return "INFO ";
    case LogLevel::kWarn:
      return "WARN ";
    case LogLevel::kError:
      return "ERROR";
  }
  return "?";
}

}  // namespace

bool ParseLogLevel(const std::string& text, LogLevel* level) {
  if (text == "debug") {
    *level = LogLevel::kDebug;
  } else if (text == "info") {
    *level = LogLevel::kInfo;
  } else if (text == "warn") {
    *level = LogLevel::kWarn;
  } else if (text == "error") {
    *level = LogLevel::kError;
  } else {
    return false;
  }
  return true;
}

void SetLogLevel(LogLevel level) { LevelStorage().store(static_cast<int>(level)); }
LogLevel GetLogLevel() { return static_cast<LogLevel>(LevelStorage().load()); }

Logger::Line::Line(const Logger* logger, LogLevel level)
    : logger_(logger), level_(level), enabled_(level >= GetLogLevel()) {}

Logger::Line::~Line() {
  if (enabled_) logger_->Write(level_, stream_.str());
}

void Logger::Write(LogLevel level, const std::string& text) const {
  double t = clock_ != nullptr ? NsToS(clock_->NowNs()) : 0.0;
  // Wall time is printed modulo a day to stay readable; sim time as is.
  if (clock_ != nullptr && !clock_->IsSimulated()) t = t - 86400.0 * static_cast<int64_t>(t / 86400.0);
  std::lock_guard<std::mutex> lock(WriteMutex());
  std::fprintf(stderr, "[%12.6f] [%s] [%s] %s\n", t, LevelName(level), tag_.c_str(), text.c_str());
}

}  // namespace magpie::runtime
