// Seeded, portable random numbers.
//
// std::normal_distribution and friends are implementation-defined, so the same seed gives
// different numbers with different standard libraries. Rng draws everything itself from
// std::mt19937_64 (whose output sequence the standard fixes), so a seed reproduces the same
// stream on every platform. Independent streams for sub-systems come from DeriveSeed().
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>

#include <Eigen/Core>

namespace magpie::common {

// SplitMix64 finaliser: a well-mixed 64-bit hash of x.
inline uint64_t Mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Seed of an independent stream named `stream` under a master seed (FNV-1a of the name).
inline uint64_t DeriveSeed(uint64_t seed, std::string_view stream) {
  uint64_t h = 0xCBF29CE484222325ULL;
  for (const char c : stream) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ULL;
  }
  return Mix64(seed ^ Mix64(h));
}

class Rng {
public:
  explicit Rng(uint64_t seed = 1) : engine_(seed) {}

  uint64_t NextU64() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0.
  uint64_t UniformIndex(uint64_t n) { return n == 0 ? 0 : static_cast<uint64_t>(Uniform() * n); }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal by the Box-Muller transform (both values used).
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = Uniform();
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    constexpr double kTwoPi = 6.28318530717958647692;
    spare_ = r * std::sin(kTwoPi * u2);
    has_spare_ = true;
    return r * std::cos(kTwoPi * u2);
  }
  double Gaussian(double stddev) { return stddev * Gaussian(); }
  Eigen::Vector3d Gaussian3(double stddev) {
    const double x = Gaussian(stddev);
    const double y = Gaussian(stddev);
    const double z = Gaussian(stddev);
    return {x, y, z};
  }
  Eigen::Vector3d Gaussian3(const Eigen::Vector3d& stddev) {
    const double x = Gaussian(stddev.x());
    const double y = Gaussian(stddev.y());
    const double z = Gaussian(stddev.z());
    return {x, y, z};
  }

private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace magpie::common
