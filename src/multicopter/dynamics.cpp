#include "copterhealth/multicopter/dynamics.hpp"

#include <cmath>

namespace copterhealth::multicopter {
namespace {

/// The sines and cosines of the Euler angles, which G and dG/dx share.
struct Attitude {
  double cphi, sphi, cth, sth, cpsi, spsi;
  explicit Attitude(const State& x)
      : cphi(std::cos(x[kPhi])),
        sphi(std::sin(x[kPhi])),
        cth(std::cos(x[kTheta])),
        sth(std::sin(x[kTheta])),
        cpsi(std::cos(x[kPsi])),
        spsi(std::sin(x[kPsi])) {}
};

State dynamics(const VehicleParameters& vehicle, const Attitude& r, const State& x, const Input& u) {
  const double thrust_per_mass = u[kUz] / vehicle.mass;
  const double wphi = x[kWphi], wth = x[kWtheta], wpsi = x[kWpsi];
  const double& Jx = vehicle.Jx;
  const double& Jy = vehicle.Jy;
  const double& Jz = vehicle.Jz;

  State xdot;
  position(xdot) = velocity(x);
  xdot[kVx] = -thrust_per_mass * (r.cphi * r.sth * r.cpsi + r.sphi * r.spsi);
  xdot[kVy] = -thrust_per_mass * (r.cphi * r.sth * r.spsi - r.sphi * r.cpsi);
  xdot[kVz] = -thrust_per_mass * r.cphi * r.cth + vehicle.g;
  const double yaw_pitch_rate = wpsi * r.cphi + wth * r.sphi;
  xdot[kPhi] = wphi + std::tan(x[kTheta]) * yaw_pitch_rate;
  xdot[kTheta] = wth * r.cphi - wpsi * r.sphi;
  xdot[kPsi] = yaw_pitch_rate / r.cth;
  xdot[kWphi] = (Jy - Jz) * wpsi * wth / Jx + u[kUphi] / Jx;
  xdot[kWtheta] = (Jz - Jx) * wphi * wpsi / Jy + u[kUtheta] / Jy;
  xdot[kWpsi] = (Jx - Jy) * wphi * wth / Jz + u[kUpsi] / Jz;
  return xdot;
}

/// J += scale * dG/dx at (x, u), touching only dG/dx's nonzero entries: with J = 0 and scale 1
/// this is dG/dx, with J = I and scale T the Euler step's I + T dG/dx.
void add_dynamics_jacobian(const VehicleParameters& vehicle, const Attitude& r, const State& x, const Input& u,
                           double scale, StateJacobian& J) {
  const double a = u[kUz] / vehicle.mass;
  const double wphi = x[kWphi], wth = x[kWtheta], wpsi = x[kWpsi];
  const double& Jx = vehicle.Jx;
  const double& Jy = vehicle.Jy;
  const double& Jz = vehicle.Jz;
  const double cphi = r.cphi, sphi = r.sphi, cth = r.cth, sth = r.sth, cpsi = r.cpsi, spsi = r.spsi;
  const double tth = sth / cth;
  const double yaw_pitch_rate = wpsi * cphi + wth * sphi;    // wpsi cphi + wth sphi
  const double d_rate_d_phi = -wpsi * sphi + wth * cphi;     // its derivative in phi
  auto add = [&](int row, int col, double value) { J(row, col) += scale * value; };

  // p' = v
  add(kPx, kVx, 1.0);
  add(kPy, kVy, 1.0);
  add(kPz, kVz, 1.0);
  // v' = thrust direction (eq. 1 rows 4-6)
  add(kVx, kPhi, -a * (-sphi * sth * cpsi + cphi * spsi));
  add(kVx, kTheta, -a * (cphi * cth * cpsi));
  add(kVx, kPsi, -a * (-cphi * sth * spsi + sphi * cpsi));
  add(kVy, kPhi, -a * (-sphi * sth * spsi - cphi * cpsi));
  add(kVy, kTheta, -a * (cphi * cth * spsi));
  add(kVy, kPsi, -a * (cphi * sth * cpsi + sphi * spsi));
  add(kVz, kPhi, a * sphi * cth);
  add(kVz, kTheta, a * cphi * sth);
  // Euler-angle kinematics (rows 7-9)
  add(kPhi, kPhi, tth * d_rate_d_phi);
  add(kPhi, kTheta, yaw_pitch_rate / (cth * cth));
  add(kPhi, kWphi, 1.0);
  add(kPhi, kWtheta, tth * sphi);
  add(kPhi, kWpsi, tth * cphi);
  add(kTheta, kPhi, -wth * sphi - wpsi * cphi);
  add(kTheta, kWtheta, cphi);
  add(kTheta, kWpsi, -sphi);
  add(kPsi, kPhi, d_rate_d_phi / cth);
  add(kPsi, kTheta, yaw_pitch_rate * sth / (cth * cth));
  add(kPsi, kWtheta, sphi / cth);
  add(kPsi, kWpsi, cphi / cth);
  // Euler's equations (rows 10-12)
  add(kWphi, kWtheta, (Jy - Jz) * wpsi / Jx);
  add(kWphi, kWpsi, (Jy - Jz) * wth / Jx);
  add(kWtheta, kWphi, (Jz - Jx) * wpsi / Jy);
  add(kWtheta, kWpsi, (Jz - Jx) * wphi / Jy);
  add(kWpsi, kWphi, (Jx - Jy) * wth / Jz);
  add(kWpsi, kWtheta, (Jx - Jy) * wphi / Jz);
}

}  // namespace

State dynamics(const VehicleParameters& vehicle, const State& x, const Input& u) {
  return dynamics(vehicle, Attitude(x), x, u);
}

StateJacobian dynamics_jacobian(const VehicleParameters& vehicle, const State& x, const Input& u) {
  StateJacobian J = StateJacobian::Zero();
  add_dynamics_jacobian(vehicle, Attitude(x), x, u, 1.0, J);
  return J;
}

State euler_step(const VehicleParameters& vehicle, double T, const State& x, const Input& u) {
  return x + T * dynamics(vehicle, x, u);
}

StateJacobian euler_step_jacobian(const VehicleParameters& vehicle, double T, const State& x,
                                  const Input& u) {
  StateJacobian A = StateJacobian::Identity();
  add_dynamics_jacobian(vehicle, Attitude(x), x, u, T, A);
  return A;
}

State euler_step_with_jacobian(const VehicleParameters& vehicle, double T, const State& x, const Input& u,
                               StateJacobian& A) {
  const Attitude attitude(x);
  A.setIdentity();
  add_dynamics_jacobian(vehicle, attitude, x, u, T, A);
  return x + T * dynamics(vehicle, attitude, x, u);
}

}  // namespace copterhealth::multicopter
