// Typed component parameters with defaults, units and validation.
//
// The container hands each component the values its YAML gives (`GivenParameters`, each with the
// place it came from). On configure, the component declares every parameter it understands:
//
//   rate_hz_ = DeclareParameter<double>("rate_hz", 10.0, {"publish rate", "Hz", 0.1, 1000.0});
//
// A given value of the wrong type or out of range throws ParameterError naming the file, the key
// and what was expected; a given value no component declared is reported after configure.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace magpie::runtime {

class ParameterError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One value as written in a config file, before its type is known.
struct GivenValue {
  bool is_sequence = false;
  std::string scalar;                  // when !is_sequence
  std::vector<std::string> sequence;   // when is_sequence
  std::string origin;                  // "<file>: components.talker.parameters.rate_hz"
};
using GivenParameters = std::map<std::string, GivenValue>;

struct ParameterSpec {
  std::string description;             // one line
  std::string unit;                    // "Hz", "m", "rad", "" for unitless
  std::optional<double> min;           // inclusive, numbers (and each element of number lists)
  std::optional<double> max;           // inclusive
  std::vector<std::string> choices;    // allowed strings (empty: any)
};

using ParameterValue = std::variant<bool, int64_t, double, std::string, std::vector<double>,
                                    std::vector<std::string>>;

struct DeclaredParameter {
  std::string name;
  ParameterValue value;
  ParameterSpec spec;
  bool from_config = false;
};

class Parameters {
 public:
  Parameters() = default;
  explicit Parameters(GivenParameters given) : given_(std::move(given)) {}

  // T is one of bool, int64_t, double, std::string, std::vector<double>, std::vector<std::string>
  // (int is accepted and stored as int64_t). Throws ParameterError.
  template <class T>
  T Declare(const std::string& name, const T& default_value, const ParameterSpec& spec = {});

  // Given keys that nobody declared, with their origins.
  std::vector<std::string> UnusedOrigins() const;
  const std::vector<DeclaredParameter>& declared() const { return declared_; }
  // "name = value unit" lines, for the log.
  std::vector<std::string> Describe() const;

 private:
  ParameterValue DeclareValue(const std::string& name, ParameterValue default_value,
                              const ParameterSpec& spec);
  GivenParameters given_;
  std::vector<DeclaredParameter> declared_;
};

template <class T>
T Parameters::Declare(const std::string& name, const T& default_value, const ParameterSpec& spec) {
  if constexpr (std::is_same_v<T, int>) {
    return static_cast<int>(
        std::get<int64_t>(DeclareValue(name, static_cast<int64_t>(default_value), spec)));
  } else {
    return std::get<T>(DeclareValue(name, default_value, spec));
  }
}

}  // namespace magpie::runtime
