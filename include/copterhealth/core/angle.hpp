// Angles: the one wrap used by the controller's yaw error and the filters' angular residuals.
#pragma once

#include <cmath>
#include <numbers>

namespace copterhealth {

/// An angle [rad] wrapped into (-pi, pi].
inline double wrap_to_pi(double angle) {
  const double wrapped = std::remainder(angle, 2.0 * std::numbers::pi);  // in [-pi, pi]
  return wrapped <= -std::numbers::pi ? wrapped + 2.0 * std::numbers::pi : wrapped;
}

}  // namespace copterhealth
