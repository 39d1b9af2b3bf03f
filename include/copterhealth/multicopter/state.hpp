// The multicopter state layout, defined once (paper eq. 1): no bare index elsewhere.
//   x = (px, py, pz, vx, vy, vz, phi, theta, psi, wphi, wtheta, wpsi)
// Earth frame NED (z down: altitude is -pz); angles are roll, pitch, yaw [rad];
// w* are the Euler-angle rates the paper writes v_phi, v_theta, v_psi [rad/s].
#pragma once

#include <array>
#include <string_view>

#include "copterhealth/core/types.hpp"

namespace copterhealth::multicopter {

inline constexpr int kStateDim = 12;
inline constexpr int kInputDim = 4;

/// Named indices into the state (and into the measurement, since C = I12).
enum StateIndex : int {
  kPx = 0, kPy, kPz,           // position [m], NED
  kVx, kVy, kVz,               // velocity [m/s], NED
  kPhi, kTheta, kPsi,          // roll, pitch, yaw [rad]
  kWphi, kWtheta, kWpsi,       // Euler-angle rates [rad/s]
};

/// Named indices into the input u = (uz, uphi, utheta, upsi).
enum InputIndex : int {
  kUz = 0,   // total thrust [N]
  kUphi,     // roll moment [N m]
  kUtheta,   // pitch moment [N m]
  kUpsi,     // yaw moment [N m]
};

using State = Vector<kStateDim>;
using Input = Vector<kInputDim>;
using StateCovariance = Covariance<kStateDim>;
using StateJacobian = Jacobian<kStateDim, kStateDim>;

/// The blocks of the state, as 3-vectors.
inline constexpr int kPositionBlock = kPx;
inline constexpr int kVelocityBlock = kVx;
inline constexpr int kAttitudeBlock = kPhi;
inline constexpr int kRateBlock = kWphi;

template <class Derived>
auto position(Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kPositionBlock); }
template <class Derived>
auto position(const Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kPositionBlock); }
template <class Derived>
auto velocity(Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kVelocityBlock); }
template <class Derived>
auto velocity(const Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kVelocityBlock); }
template <class Derived>
auto attitude(Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kAttitudeBlock); }
template <class Derived>
auto attitude(const Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kAttitudeBlock); }
template <class Derived>
auto rates(Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kRateBlock); }
template <class Derived>
auto rates(const Eigen::MatrixBase<Derived>& x) { return x.template segment<3>(kRateBlock); }

/// The position block of a state covariance.
template <class Derived>
auto position_covariance(const Eigen::MatrixBase<Derived>& P) {
  return P.template block<3, 3>(kPositionBlock, kPositionBlock);
}

/// Column names of the state, in layout order (CSV headers use them).
inline constexpr std::array<std::string_view, kStateDim> kStateNames = {
    "px", "py", "pz", "vx", "vy", "vz", "phi", "theta", "psi", "wphi", "wtheta", "wpsi"};
inline constexpr std::array<std::string_view, kInputDim> kInputNames = {"uz", "uphi", "utheta",
                                                                        "upsi"};

}  // namespace copterhealth::multicopter
