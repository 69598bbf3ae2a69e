#include "magpie/runtime/parameters.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace magpie::runtime {
namespace {

std::string RangeText(const ParameterSpec& spec) {
  std::ostringstream s;
  if (spec.min && spec.max) {
    s << " in [" << *spec.min << ", " << *spec.max << "]";
  } else if (spec.min) {
    s << " >= " << *spec.min;
  } else if (spec.max) {
    s << " <= " << *spec.max;
  }
  if (!spec.unit.empty()) s << " " << spec.unit;
  return s.str();
}

std::string ChoicesText(const ParameterSpec& spec) {
  std::string s;
  for (size_t i = 0; i < spec.choices.size(); ++i) s += (i ? "|" : "") + spec.choices[i];
  return s;
}

bool ParseDouble(const std::string& text, double* out) {
  if (text.empty()) return false;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  double v = std::strtod(begin, &end);
  if (end != begin + text.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool ParseInt(const std::string& text, int64_t* out) {
  if (text.empty()) return false;
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  long long v = std::strtoll(begin, &end, 10);
  if (end != begin + text.size() || errno == ERANGE) return false;
  *out = v;
  return true;
}

bool ParseBool(const std::string& text, bool* out) {
  if (text == "true" || text == "True" || text == "TRUE") {
    *out = true;
  } else if (text == "false" || text == "False" || text == "FALSE") {
    *out = false;
  } else {
    return false;
  }
  return true;
}

std::string Quote(const GivenValue& g) {
  if (!g.is_sequence) return "'" + g.scalar + "'";
  std::string s = "[";
  for (size_t i = 0; i < g.sequence.size(); ++i) s += (i ? ", " : "") + g.sequence[i];
  return s + "]";
}

std::string ValueText(const ParameterValue& v) {
  std::ostringstream s;
  std::visit(
      [&s](const auto& x) {
        using X = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<X, bool>) {
          s << (x ? "true" : "false");
        } else if constexpr (std::is_same_v<X, std::vector<double>> ||
                             std::is_same_v<X, std::vector<std::string>>) {
          s << "[";
          for (size_t i = 0; i < x.size(); ++i) s << (i ? ", " : "") << x[i];
          s << "]";
        } else {
          s << x;
        }
      },
      v);
  return s.str();
}

void CheckRange(double v, const ParameterSpec& spec, const std::string& where,
                const std::string& expected) {
  if ((spec.min && v < *spec.min) || (spec.max && v > *spec.max)) {
    std::ostringstream s;
    s << where << ": expected " << expected << RangeText(spec) << ", got " << v;
    throw ParameterError(s.str());
  }
}

}  // namespace

ParameterValue Parameters::DeclareValue(const std::string& name, ParameterValue default_value,
                                        const ParameterSpec& spec) {
  for (const auto& d : declared_) {
    if (d.name == name) throw ParameterError("parameter '" + name + "' declared twice");
  }
  ParameterValue value = default_value;
  auto it = given_.find(name);
  const bool from_config = it != given_.end();
  const std::string where = from_config ? it->second.origin : "default of '" + name + "'";
  if (from_config) {
    const GivenValue& g = it->second;
    auto fail = [&](const std::string& expected) {
      throw ParameterError(where + ": expected " + expected + ", got " + Quote(g));
    };
    std::visit(
        [&](auto& typed) {
          using X = std::decay_t<decltype(typed)>;
          if constexpr (std::is_same_v<X, bool>) {
            if (g.is_sequence || !ParseBool(g.scalar, &typed)) fail("a boolean (true|false)");
          } else if constexpr (std::is_same_v<X, int64_t>) {
            if (g.is_sequence || !ParseInt(g.scalar, &typed)) fail("an integer" + RangeText(spec));
          } else if constexpr (std::is_same_v<X, double>) {
            if (g.is_sequence || !ParseDouble(g.scalar, &typed)) fail("a number" + RangeText(spec));
          } else if constexpr (std::is_same_v<X, std::string>) {
            if (g.is_sequence) {
              fail(spec.choices.empty() ? "a string" : "one of " + ChoicesText(spec));
            }
            typed = g.scalar;
          } else if constexpr (std::is_same_v<X, std::vector<double>>) {
            if (!g.is_sequence) fail("a list of numbers" + RangeText(spec));
            typed.clear();
            for (const auto& e : g.sequence) {
              double v = 0;
              if (!ParseDouble(e, &v)) fail("a list of numbers" + RangeText(spec));
              typed.push_back(v);
            }
          } else if constexpr (std::is_same_v<X, std::vector<std::string>>) {
            if (!g.is_sequence) fail("a list of strings");
            typed = g.sequence;
          }
        },
        value);
  }
  // Validate the value (given or default) against the spec.
  std::visit(
      [&](const auto& typed) {
        using X = std::decay_t<decltype(typed)>;
        if constexpr (std::is_same_v<X, int64_t>) {
          CheckRange(static_cast<double>(typed), spec, where, "an integer");
        } else if constexpr (std::is_same_v<X, double>) {
          if (!std::isfinite(typed)) throw ParameterError(where + ": expected a finite number");
          CheckRange(typed, spec, where, "a number");
        } else if constexpr (std::is_same_v<X, std::vector<double>>) {
          for (double v : typed) CheckRange(v, spec, where, "numbers");
        } else if constexpr (std::is_same_v<X, std::string>) {
          if (!spec.choices.empty()) {
            bool ok = false;
            for (const auto& c : spec.choices) ok = ok || c == typed;
            if (!ok) {
              throw ParameterError(where + ": expected one of " + ChoicesText(spec) + ", got '" +
                                   typed + "'");
            }
          }
        }
      },
      value);
  declared_.push_back({name, value, spec, from_config});
  return value;
}

std::vector<std::string> Parameters::UnusedOrigins() const {
  std::vector<std::string> unused;
  for (const auto& [key, given] : given_) {
    bool used = false;
    for (const auto& d : declared_) used = used || d.name == key;
    if (!used) unused.push_back(given.origin);
  }
  return unused;
}

std::vector<std::string> Parameters::Describe() const {
  std::vector<std::string> lines;
  for (const auto& d : declared_) {
    lines.push_back(d.name + " = " + ValueText(d.value) + (d.spec.unit.empty() ? "" : " ") +
                    d.spec.unit + (d.from_config ? "" : " (default)"));
  }
  return lines;
}

}  // namespace magpie::runtime
