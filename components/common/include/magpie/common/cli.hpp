// Strict command-line values for the tools: the whole argument must be the number (no trailing
// text, no empty string), finite, and within the stated range; otherwise the caller prints a
// usage error naming the option, the expected range and what it got. (std::atof/atoi would turn
// "abc" into 0 and "1e12" seconds into an overflowed time limit.)
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace magpie::common {

inline bool ParseDoubleArg(const std::string& text, double lo, double hi, double* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (*end != '\0' || errno == ERANGE || !std::isfinite(v) || v < lo || v > hi) return false;
  *out = v;
  return true;
}

inline bool ParseIntArg(const std::string& text, long long lo, long long hi, long long* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (*end != '\0' || errno == ERANGE || v < lo || v > hi) return false;
  *out = v;
  return true;
}

// For tools whose every bad value is a usage error: the value, or (printed as "TOOL: OPTION:
// expected a number in [LO, HI], got 'TEXT'") exit status 2.
inline double RequireDoubleArg(const char* tool, const std::string& option, const std::string& text,
                               double lo, double hi) {
  double v = 0.0;
  if (ParseDoubleArg(text, lo, hi, &v)) return v;
  std::fprintf(stderr, "%s: %s: expected a number in [%g, %g], got '%s'\n", tool, option.c_str(),
               lo, hi, text.c_str());
  std::exit(2);
}

inline long long RequireIntArg(const char* tool, const std::string& option, const std::string& text,
                               long long lo, long long hi) {
  long long v = 0;
  if (ParseIntArg(text, lo, hi, &v)) return v;
  std::fprintf(stderr, "%s: %s: expected an integer in [%lld, %lld], got '%s'\n", tool,
               option.c_str(), lo, hi, text.c_str());
  std::exit(2);
}

}  // namespace magpie::common
