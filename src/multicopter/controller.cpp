#include "copterhealth/multicopter/controller.hpp"

#include <cmath>

#include "copterhealth/core/angle.hpp"

namespace copterhealth::multicopter {

Input control(const VehicleParameters& vehicle, const ControllerGains& gains, const State& estimate,
              const Setpoint& setpoint) {
  const double cpsi = std::cos(estimate[kPsi]), spsi = std::sin(estimate[kPsi]);
  // Eq. (3): [theta_d; phi_d] = g^-1 M^-1 (K_Pa (p_hat - p_d) + K_Da v_hat) with
  // M = [[c, s], [s, -c]]; M is its own inverse (M M = I), so M^-1 = M.
  const double ax = gains.kpa[0] * (estimate[kPx] - setpoint.position.x()) + gains.kda[0] * estimate[kVx];
  const double ay = gains.kpa[1] * (estimate[kPy] - setpoint.position.y()) + gains.kda[1] * estimate[kVy];
  const double theta_d = (cpsi * ax + spsi * ay) / vehicle.g;
  const double phi_d = (spsi * ax - cpsi * ay) / vehicle.g;

  Input u;
  u[kUz] = -gains.kpz * (setpoint.position.z() - estimate[kPz]) + gains.kdz * estimate[kVz] +
           vehicle.mass * vehicle.g;
  u[kUphi] = gains.kpphi * (phi_d - estimate[kPhi]) - gains.kdphi * estimate[kWphi];
  u[kUtheta] = gains.kptheta * (theta_d - estimate[kTheta]) - gains.kdtheta * estimate[kWtheta];
  u[kUpsi] = gains.kppsi * wrap_to_pi(setpoint.psi - estimate[kPsi]) - gains.kdpsi * estimate[kWpsi];
  return u;
}

}  // namespace copterhealth::multicopter
