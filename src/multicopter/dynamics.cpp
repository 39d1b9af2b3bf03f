#include "copterhealth/multicopter/dynamics.hpp"

#include <cmath>

namespace copterhealth::multicopter {

State dynamics(const VehicleParameters& vehicle, const State& x, const Input& u) {
  const double cphi = std::cos(x[kPhi]), sphi = std::sin(x[kPhi]);
  const double cth = std::cos(x[kTheta]), sth = std::sin(x[kTheta]);
  const double cpsi = std::cos(x[kPsi]), spsi = std::sin(x[kPsi]);
  const double thrust_per_mass = u[kUz] / vehicle.mass;
  const double wphi = x[kWphi], wth = x[kWtheta], wpsi = x[kWpsi];
  const double& Jx = vehicle.Jx;
  const double& Jy = vehicle.Jy;
  const double& Jz = vehicle.Jz;

  State xdot;
  position(xdot) = velocity(x);
  xdot[kVx] = -thrust_per_mass * (cphi * sth * cpsi + sphi * spsi);
  xdot[kVy] = -thrust_per_mass * (cphi * sth * spsi - sphi * cpsi);
  xdot[kVz] = -thrust_per_mass * cphi * cth + vehicle.g;
  const double yaw_pitch_rate = wpsi * cphi + wth * sphi;
  xdot[kPhi] = wphi + std::tan(x[kTheta]) * yaw_pitch_rate;
  xdot[kTheta] = wth * cphi - wpsi * sphi;
  xdot[kPsi] = yaw_pitch_rate / cth;
  xdot[kWphi] = (Jy - Jz) * wpsi * wth / Jx + u[kUphi] / Jx;
  xdot[kWtheta] = (Jz - Jx) * wphi * wpsi / Jy + u[kUtheta] / Jy;
  xdot[kWpsi] = (Jx - Jy) * wphi * wth / Jz + u[kUpsi] / Jz;
  return xdot;
}

StateJacobian dynamics_jacobian(const VehicleParameters& vehicle, const State& x, const Input& u) {
  const double cphi = std::cos(x[kPhi]), sphi = std::sin(x[kPhi]);
  const double cth = std::cos(x[kTheta]), sth = std::sin(x[kTheta]);
  const double cpsi = std::cos(x[kPsi]), spsi = std::sin(x[kPsi]);
  const double a = u[kUz] / vehicle.mass;
  const double wphi = x[kWphi], wth = x[kWtheta], wpsi = x[kWpsi];
  const double& Jx = vehicle.Jx;
  const double& Jy = vehicle.Jy;
  const double& Jz = vehicle.Jz;
  const double tth = sth / cth;
  const double yaw_pitch_rate = wpsi * cphi + wth * sphi;    // wpsi cphi + wth sphi
  const double d_rate_d_phi = -wpsi * sphi + wth * cphi;     // its derivative in phi

  StateJacobian J = StateJacobian::Zero();
  // p' = v
  J.block<3, 3>(kPx, kVx).setIdentity();
  // v' = thrust direction (eq. 1 rows 4-6)
  J(kVx, kPhi) = -a * (-sphi * sth * cpsi + cphi * spsi);
  J(kVx, kTheta) = -a * (cphi * cth * cpsi);
  J(kVx, kPsi) = -a * (-cphi * sth * spsi + sphi * cpsi);
  J(kVy, kPhi) = -a * (-sphi * sth * spsi - cphi * cpsi);
  J(kVy, kTheta) = -a * (cphi * cth * spsi);
  J(kVy, kPsi) = -a * (cphi * sth * cpsi + sphi * spsi);
  J(kVz, kPhi) = a * sphi * cth;
  J(kVz, kTheta) = a * cphi * sth;
  // Euler-angle kinematics (rows 7-9)
  J(kPhi, kPhi) = tth * d_rate_d_phi;
  J(kPhi, kTheta) = yaw_pitch_rate / (cth * cth);
  J(kPhi, kWphi) = 1.0;
  J(kPhi, kWtheta) = tth * sphi;
  J(kPhi, kWpsi) = tth * cphi;
  J(kTheta, kPhi) = -wth * sphi - wpsi * cphi;
  J(kTheta, kWtheta) = cphi;
  J(kTheta, kWpsi) = -sphi;
  J(kPsi, kPhi) = d_rate_d_phi / cth;
  J(kPsi, kTheta) = yaw_pitch_rate * sth / (cth * cth);
  J(kPsi, kWtheta) = sphi / cth;
  J(kPsi, kWpsi) = cphi / cth;
  // Euler's equations (rows 10-12)
  J(kWphi, kWtheta) = (Jy - Jz) * wpsi / Jx;
  J(kWphi, kWpsi) = (Jy - Jz) * wth / Jx;
  J(kWtheta, kWphi) = (Jz - Jx) * wpsi / Jy;
  J(kWtheta, kWpsi) = (Jz - Jx) * wphi / Jy;
  J(kWpsi, kWphi) = (Jx - Jy) * wth / Jz;
  J(kWpsi, kWtheta) = (Jx - Jy) * wphi / Jz;
  return J;
}

State euler_step(const VehicleParameters& vehicle, double T, const State& x, const Input& u) {
  return x + T * dynamics(vehicle, x, u);
}

StateJacobian euler_step_jacobian(const VehicleParameters& vehicle, double T, const State& x,
                                  const Input& u) {
  return StateJacobian::Identity() + T * dynamics_jacobian(vehicle, x, u);
}

}  // namespace copterhealth::multicopter
