// The multicopter plant: continuous dynamics G(x, u) of eq. (1), the Euler step
// f(x, u) = x + T G(x, u) of eq. (4)-(5), and the analytic Jacobian df/dx.
#pragma once

#include <array>
#include <initializer_list>

#include "copterhealth/multicopter/parameters.hpp"
#include "copterhealth/multicopter/state.hpp"

namespace copterhealth::multicopter {

/// xdot = G(x, u), eq. (1).
State dynamics(const VehicleParameters& vehicle, const State& x, const Input& u);

/// d G / d x at (x, u).
StateJacobian dynamics_jacobian(const VehicleParameters& vehicle, const State& x, const Input& u);

/// f(x, u) = x + T G(x, u), eq. (4). T is the step [s].
State euler_step(const VehicleParameters& vehicle, double T, const State& x, const Input& u);

/// A = df/dx = I + T dG/dx at (x, u).
StateJacobian euler_step_jacobian(const VehicleParameters& vehicle, double T, const State& x,
                                  const Input& u);

/// f(x, u) and A = df/dx at (x, u) at once: the same values as euler_step and
/// euler_step_jacobian, with the trigonometry of the attitude computed once for both.
State euler_step_with_jacobian(const VehicleParameters& vehicle, double T, const State& x, const Input& u,
                               StateJacobian& A);

/// Where A = df/dx = I + T dG/dx may be nonzero, at any state and input: the diagonal and the
/// entries of dG/dx that the Jacobian's code writes (dynamics.cpp; tests/multicopter check that
/// every other entry is exactly zero, and that each of these is nonzero at a generic state).
inline constexpr std::array<std::array<bool, kStateDim>, kStateDim> kEulerStepJacobianPattern = [] {
  std::array<std::array<bool, kStateDim>, kStateDim> pattern{};
  for (int i = 0; i < kStateDim; ++i) pattern[i][i] = true;
  auto row = [&](int r, std::initializer_list<int> columns) {
    for (int c : columns) pattern[r][c] = true;
  };
  row(kPx, {kVx});
  row(kPy, {kVy});
  row(kPz, {kVz});
  row(kVx, {kPhi, kTheta, kPsi});
  row(kVy, {kPhi, kTheta, kPsi});
  row(kVz, {kPhi, kTheta});
  row(kPhi, {kTheta, kWphi, kWtheta, kWpsi});
  row(kTheta, {kPhi, kWtheta, kWpsi});
  row(kPsi, {kPhi, kTheta, kWtheta, kWpsi});
  row(kWphi, {kWtheta, kWpsi});
  row(kWtheta, {kWphi, kWpsi});
  row(kWpsi, {kWphi, kWtheta});
  return pattern;
}();

}  // namespace copterhealth::multicopter
