// Deterministic random numbers. The engine is std::mt19937_64 (its output is fixed by the
// C++ standard); the normal deviates are drawn by our own Marsaglia polar method, because
// std::normal_distribution is implementation-defined and would make outputs differ between
// standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "copterhealth/core/types.hpp"

namespace copterhealth {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}

  /// Uniform on [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  /// Standard normal deviate.
  double normal();

  /// N(0, diag(variances)) draw.
  template <int N>
  Vector<N> normal(const Vector<N>& variances) {
    Vector<N> draw(variances.size());
    for (Eigen::Index i = 0; i < variances.size(); ++i) draw[i] = std::sqrt(variances[i]) * normal();
    return draw;
  }

  /// A seed for stream number `index` derived from `seed` (splitmix64), so that
  /// run i of a campaign gets the same numbers whatever the number of threads.
  static std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index);

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace copterhealth
