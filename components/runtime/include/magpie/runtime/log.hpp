// Logging tagged with agent and component: "[  12.345678] [INFO ] [mav1.talker] message".
// The stamp is the component's clock (simulated seconds in the simulator).
#pragma once

#include <sstream>
#include <string>

namespace magpie::runtime {

class Clock;

enum class LogLevel { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3 };

// Parses "debug" | "info" | "warn" | "error"; returns false for anything else.
bool ParseLogLevel(const std::string& text, LogLevel* level);
// Process-wide minimum level (default info, or $MAGPIE_LOG_LEVEL).
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

class Logger {
 public:
  Logger() = default;
  Logger(std::string tag, const Clock* clock) : tag_(std::move(tag)), clock_(clock) {}

  // One line, written atomically to stderr when the returned object goes out of scope:
  //   log.Info() << "x = " << x;
  class Line {
   public:
    Line(const Logger* logger, LogLevel level);
    Line(Line&&) = default;
    ~Line();
    template <class T>
    Line& operator<<(const T& v) {
      if (enabled_) stream_ << v;
      return *this;
    }

   private:
    const Logger* logger_;
    LogLevel level_;
    bool enabled_;
    std::ostringstream stream_;
  };

  Line Debug() const { return Line(this, LogLevel::kDebug); }
  Line Info() const { return Line(this, LogLevel::kInfo); }
  Line Warn() const { return Line(this, LogLevel::kWarn); }
  Line Error() const { return Line(this, LogLevel::kError); }

  const std::string& tag() const { return tag_; }

 private:
  friend class Line;
  void Write(LogLevel level, const std::string& text) const;
  std::string tag_ = "magpie";
  const Clock* clock_ = nullptr;
};

}  // namespace magpie::runtime
