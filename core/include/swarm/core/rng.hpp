// A small, portable, seeded random generator (SplitMix64 + Box-Muller) so that the same seed
// gives byte-identical results on every standard library (std:: distributions are not portable).
#pragma once

#include <cstdint>

namespace swarm::core {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) : state_(seed) {}
  std::uint64_t NextU64();
  /// Uniform in [0, 1).
  double Uniform();
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  /// Standard normal.
  double Normal();

 private:
  std::uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace swarm::core
