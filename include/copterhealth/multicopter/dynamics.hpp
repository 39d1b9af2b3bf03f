// The multicopter plant: continuous dynamics G(x, u) of eq. (1), the Euler step
// f(x, u) = x + T G(x, u) of eq. (4)-(5), and the analytic Jacobian df/dx.
#pragma once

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

}  // namespace copterhealth::multicopter
