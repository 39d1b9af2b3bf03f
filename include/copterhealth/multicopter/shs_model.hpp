// The SHS-based multicopter model of section 2.2.2 as a hybrid::HybridModel: the health
// statuses q1..q4 share the plant f of eq. (4) and the noise Q (eq. 7) and differ only in which
// measurement rows they trust (eq. 8-10). In the mode of a faulty sensor its rows are suspect;
// the filter's ObservationPolicy decides what that means.
//
// With the stuck branch (beyond the paper, docs/stuck-sensors.md) each anomaly status with a
// stuck variant (health_status.hpp) has two modes: its "noisy" mode (the paper's) and a "stuck"
// mode in which the sensor's rows repeat their previous reading. Modes 0..S-1 are q1..qS as in
// the paper; the stuck modes follow in table order (with the paper's statuses: modes 4, 5, 6 are
// the stuck GPS, barometer and compass, whose status is q2, q3, q4).
//
// With the drift branch (beyond the paper, docs/drift.md) each status with a drift variant gains
// a "drifting" mode after them, in table order (modes 7 and 8 with both branches: the drifting
// GPS and barometer), whose sensor rows carry a bias moving at a rate that walks
// (hybrid::Observation's drift rows).
//
// The transition uses the applied input u(k) as a known input (Table 1: the observer sees the
// controller's output), so f_j(x, u) = x + T G(x, u) in every mode.
#pragma once

#include <array>

#include "copterhealth/hybrid/model.hpp"
#include "copterhealth/multicopter/dynamics.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::multicopter {

template <bool StuckBranch, bool DriftBranch>
class BasicShsModel {
 public:
  static constexpr int kStateDim = multicopter::kStateDim;
  static constexpr int kMeasurementDim = multicopter::kStateDim;  // C = I12
  static constexpr int kModeCount =
      kHealthStatusCount + (StuckBranch ? kStuckVariantCount : 0) + (DriftBranch ? kDriftVariantCount : 0);
  /// Where A_j = df/dx may be nonzero (hybrid::HasJacobianPattern): the same in every mode.
  static constexpr hybrid::JacobianPattern<kStateDim> kJacobianPattern = kEulerStepJacobianPattern;
  using State = multicopter::State;
  using Input = multicopter::Input;
  using Measurement = multicopter::Measurement;
  using ObservationType = hybrid::Observation<kStateDim, kMeasurementDim>;
  using ModeMatrix = Matrix<kModeCount, kModeCount>;
  using ModeVector = Vector<kModeCount>;

  /// The model the scenario's estimators use: its vehicle, T, Q, nominal R and the anomaly
  /// variances V of its estimator settings, with the measurement rows in the settings'
  /// measurement units (H = I in SI units).
  explicit BasicShsModel(const Scenario& scenario);

  int state_dim() const { return kStateDim; }
  int measurement_dim() const { return kMeasurementDim; }
  int mode_count() const { return kModeCount; }

  /// f_j(x, u) = x + T G(x, u), eq. (4); the same in every mode (eq. 7).
  State transition(int, const State& x, const Input& u) const { return euler_step(vehicle_, T_, x, u); }
  StateJacobian transition_jacobian(int, const State& x, const Input& u) const {
    return euler_step_jacobian(vehicle_, T_, x, u);
  }
  /// Both at once, the attitude's sines and cosines computed once (hybrid::HasTransitionWithJacobian).
  State transition_with_jacobian(int, const State& x, const Input& u, StateJacobian& A) const {
    return euler_step_with_jacobian(vehicle_, T_, x, u, A);
  }
  const StateCovariance& process_noise(int) const { return process_noise_; }
  const ObservationType& observation(int mode) const { return observations_[static_cast<std::size_t>(mode)]; }

  /// A sensor reading (SI units) in the model's measurement units (estimator.measurement_units).
  Measurement to_measurement_units(const Measurement& y) const { return y.cwiseProduct(measurement_scale_); }

  /// The health status of each mode.
  static constexpr std::array<HealthStatus, kModeCount> kModeStatus = [] {
    std::array<HealthStatus, kModeCount> statuses{};
    int mode = 0;
    for (const StatusInfo& info : kStatusTable) statuses[mode++] = info.status;
    if constexpr (StuckBranch)
      for (const StatusInfo& info : kStatusTable)
        if (info.stuck_variant) statuses[mode++] = info.status;
    if constexpr (DriftBranch)
      for (const StatusInfo& info : kStatusTable)
        if (info.drift_variant) statuses[mode++] = info.status;
    return statuses;
  }();
  static constexpr HealthStatus status_of_mode(int mode) { return kModeStatus[static_cast<std::size_t>(mode)]; }

  /// The number of a status's modes that share its rates: all of them but a drifting one (1
  /// without the branches).
  static constexpr int sharing_modes(HealthStatus status) {
    int count = 0;
    for (int mode = 0; mode < kModeCount; ++mode) count += status_of_mode(mode) == status && !is_drift_mode(mode);
    return count;
  }

  /// Pi(0) and mu(0) over the modes, from the scenario's over the statuses: without the
  /// branches they are the same; with them, a move into an anomaly status goes to each of its
  /// modes with equal probability, a mode stays with the status's own probability, and the
  /// modes of one status do not exchange directly ([choice], docs/stuck-sensors.md).
  /// A drifting mode is entered only from the healthy one, with probability
  /// 1 - exp(-drift_onset_rate T) a step, and left only for it, at drift_end_rate (docs/drift.md).
  static ModeMatrix transition_matrix(const EstimatorSettings& settings, double T);
  static ModeVector initial_probabilities(const EstimatorSettings& settings, double T);
  /// Whether mode `mode` is a drifting one.
  static constexpr bool is_drift_mode(int mode) {
    return DriftBranch && mode >= kHealthStatusCount + (StuckBranch ? kStuckVariantCount : 0);
  }

 private:
  VehicleParameters vehicle_;
  double T_;
  StateCovariance process_noise_;
  Vector<kMeasurementDim> measurement_scale_;
  std::array<ObservationType, kModeCount> observations_;
};

using ShsModel = BasicShsModel<false, false>;
using StuckAwareShsModel = BasicShsModel<true, false>;
using DriftAwareShsModel = BasicShsModel<false, true>;
using StuckAndDriftAwareShsModel = BasicShsModel<true, true>;

static_assert(hybrid::HybridModel<ShsModel>);
static_assert(hybrid::HybridModel<StuckAndDriftAwareShsModel>);
static_assert(hybrid::HasTransitionWithJacobian<ShsModel>);
static_assert(hybrid::HasJacobianPattern<ShsModel>);

/// The time in which a drifting mode's rate may reach the sensor's drift_rate [s] ([choice],
/// docs/drift.md): the random walk of the rate has a standard deviation of drift_rate after it.
inline constexpr double kDriftRiseTime = 1.0;

/// The 0-based mode of the paper's model for a health status.
constexpr int mode_of(HealthStatus status) { return static_cast<int>(status) - 1; }

}  // namespace copterhealth::multicopter
