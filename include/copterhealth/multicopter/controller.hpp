// The PD position controller of eq. (2)-(3). It is fed by the observer's estimate x_hat,
// never by the truth (paper Fig. 2, Table 1).
#pragma once

#include "copterhealth/multicopter/parameters.hpp"
#include "copterhealth/multicopter/state.hpp"

namespace copterhealth::multicopter {

/// The control target x_d = (px_d, py_d, pz_d, psi_d) of eq. (2).
struct Setpoint {
  Vector3 position = Vector3::Zero();  // [m], NED
  double psi = 0.0;                    // yaw [rad]
};

/// u(k) from the estimate and the setpoint, eq. (2) with the attitude targets of eq. (3).
/// The yaw error psi_d - psi_hat is wrapped into (-pi, pi] so a turn takes the short way.
Input control(const VehicleParameters& vehicle, const ControllerGains& gains, const State& estimate,
              const Setpoint& setpoint);

}  // namespace copterhealth::multicopter
