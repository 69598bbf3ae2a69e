// Internal helpers for Validate() implementations: the first failing check writes
// "<field> = <value>, expected <what>".
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Core>

namespace magpie::sim::internal {

class Checker {
public:
  void Range(const char* name, double v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi) Fail(name, v, Interval(lo, hi));
  }
  void Positive(const char* name, double v) {
    if (!std::isfinite(v) || v <= 0.0) Fail(name, v, "a number > 0");
  }
  void NonNegative(const char* name, double v) {
    if (!std::isfinite(v) || v < 0.0) Fail(name, v, "a number >= 0");
  }
  void Finite(const char* name, const Eigen::Vector3d& v) {
    if (!v.allFinite()) Fail(name, v.norm(), "three finite numbers");
  }
  void Condition(bool ok, const char* name, double v, const std::string& what) {
    if (!ok) Fail(name, v, what);
  }
  std::string str() const { return out_.str(); }

private:
  static std::string Interval(double lo, double hi) {
    std::ostringstream s;
    s << "a number in [" << lo << ", " << hi << "]";
    return s.str();
  }
  void Fail(const char* name, double v, const std::string& what) {
    if (out_.tellp() == 0) out_ << name << " = " << v << ", expected " << what;
  }
  std::ostringstream out_;
};

}  // namespace magpie::sim::internal
