// Vehicle and controller parameters (paper Table 4), with units.
#pragma once

#include "copterhealth/core/types.hpp"

namespace copterhealth::multicopter {

struct VehicleParameters {
  double mass = 1.535;  // m [kg]
  double Jx = 0.0411;   // moment of inertia about body x [kg m^2]
  double Jy = 0.0478;   // moment of inertia about body y [kg m^2]
  double Jz = 0.0599;   // moment of inertia about body z [kg m^2]
  double g = 9.8;       // gravity [m/s^2]
};

/// PD gains of eq. (2)-(3).
struct ControllerGains {
  double kpz = 10.0;      // altitude P gain [N/m]
  double kdz = 8.0;       // altitude D gain [N s/m]
  double kpphi = 5.0;     // roll P gain [N m/rad]
  double kdphi = 0.8;     // roll D gain [N m s/rad]
  double kptheta = 5.0;   // pitch P gain [N m/rad]
  double kdtheta = 0.8;   // pitch D gain [N m s/rad]
  double kppsi = 5.0;     // yaw P gain [N m/rad]
  double kdpsi = 0.4;     // yaw D gain [N m s/rad]
  Vector<2> kpa{1.0, 1.0};  // diagonal of K_Pa, horizontal position gain [1/s^2]
  Vector<2> kda{2.0, 2.0};  // diagonal of K_Da, horizontal velocity gain [1/s]
};

}  // namespace copterhealth::multicopter
