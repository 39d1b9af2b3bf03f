// Angles: the one wrap used by the controller's yaw error and the filters' angular residuals.
#pragma once

#include <cmath>
#include <numbers>

namespace copterhealth {

/// An angle wrapped into (-full_turn / 2, full_turn / 2], in the unit in which a full turn
/// measures `full_turn` (2 pi for radians, 360 for degrees).
inline double wrap_angle(double angle, double full_turn) {
  // Already in range (nearly every residual of a filter): the remainder would return the angle
  // itself, as it is exact.
  if (angle > -0.5 * full_turn && angle <= 0.5 * full_turn) return angle;
  const double wrapped = std::remainder(angle, full_turn);  // in [-full_turn / 2, full_turn / 2]
  return wrapped <= -0.5 * full_turn ? wrapped + full_turn : wrapped;
}

/// An angle [rad] wrapped into (-pi, pi].
inline double wrap_to_pi(double angle) { return wrap_angle(angle, 2.0 * std::numbers::pi); }

}  // namespace copterhealth
