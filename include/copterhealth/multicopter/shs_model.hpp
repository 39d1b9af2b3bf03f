// The SHS-based multicopter model of section 2.2.2 as a hybrid::HybridModel: four health
// statuses q1..q4 sharing the plant f of eq. (4) and the noise Q (eq. 7), differing only in
// which measurement rows they trust (eq. 8-10). In mode q_j the rows of the sensor at fault are
// suspect; the filter's ObservationPolicy decides what that means.
//
// The transition uses the applied input u(k) as a known input (Table 1: the observer sees the
// controller's output), so f_j(x, u) = x + T G(x, u) in every mode.
#pragma once

#include <array>

#include "copterhealth/hybrid/model.hpp"
#include "copterhealth/multicopter/dynamics.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::multicopter {

class ShsModel {
 public:
  static constexpr int kStateDim = multicopter::kStateDim;
  static constexpr int kMeasurementDim = multicopter::kStateDim;  // C = I12
  static constexpr int kModeCount = kHealthStatusCount;
  using State = multicopter::State;
  using Input = multicopter::Input;
  using Measurement = multicopter::Measurement;
  using ObservationType = hybrid::Observation<kStateDim, kMeasurementDim>;

  /// The model the scenario's estimators use: its vehicle, T, Q, nominal R and the anomaly
  /// variances V of its estimator settings.
  explicit ShsModel(const Scenario& scenario);

  int state_dim() const { return kStateDim; }
  int measurement_dim() const { return kMeasurementDim; }
  int mode_count() const { return kModeCount; }

  /// f_j(x, u) = x + T G(x, u), eq. (4); the same in every mode (eq. 7).
  State transition(int, const State& x, const Input& u) const { return euler_step(vehicle_, T_, x, u); }
  StateJacobian transition_jacobian(int, const State& x, const Input& u) const {
    return euler_step_jacobian(vehicle_, T_, x, u);
  }
  const StateCovariance& process_noise(int) const { return process_noise_; }
  /// Mode 0 is q1 (healthy), 1 q2 (GPS), 2 q3 (barometer), 3 q4 (compass).
  const ObservationType& observation(int mode) const { return observations_[static_cast<std::size_t>(mode)]; }

 private:
  VehicleParameters vehicle_;
  double T_;
  StateCovariance process_noise_;
  std::array<ObservationType, kModeCount> observations_;
};

static_assert(hybrid::HybridModel<ShsModel>);

/// The 0-based mode of the model for a health status, and back.
constexpr int mode_of(HealthStatus status) { return static_cast<int>(status) - 1; }
constexpr HealthStatus status_of_mode(int mode) { return static_cast<HealthStatus>(mode + 1); }

}  // namespace copterhealth::multicopter
