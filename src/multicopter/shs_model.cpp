#include "copterhealth/multicopter/shs_model.hpp"

#include <cmath>
#include <numbers>

namespace copterhealth::multicopter {
namespace {

/// The probability that an event of `rate` [1/s] happens within a step of T [s].
double step_probability(double rate, double T) { return 1.0 - std::exp(-rate * T); }

}  // namespace

template <bool StuckBranch, bool DriftBranch>
BasicShsModel<StuckBranch, DriftBranch>::BasicShsModel(const Scenario& scenario)
    : vehicle_(scenario.vehicle),
      T_(scenario.T),
      process_noise_(scenario.process_std.variances().asDiagonal()),
      measurement_scale_(multicopter::measurement_scale(scenario.estimator.measurement_units)) {
  // Everything below is in SI units and then expressed in the measurement units: y = D y_SI
  // with D = diag(measurement_scale_), so H = D, R = D R_SI D, V = D^2 V_SI.
  const Vector<kMeasurementDim> squared_scale = measurement_scale_.cwiseAbs2();
  const Vector<kMeasurementDim> nominal_variance = scenario.measurement_std.variances().cwiseProduct(squared_scale);
  ObservationType healthy;
  healthy.H = measurement_scale_.asDiagonal();
  healthy.R = nominal_variance.asDiagonal();
  healthy.suspect = RowMask<kMeasurementDim>::Constant(false);
  healthy.anomaly_variance = Vector<kMeasurementDim>::Zero();
  healthy.angular = RowMask<kMeasurementDim>::Constant(false);
  healthy.angular[kPhi] = healthy.angular[kTheta] = healthy.angular[kPsi] = true;
  healthy.full_turn = 2.0 * std::numbers::pi * measurement_scale_[kPsi];
  healthy.has_stuck_rows = false;
  healthy.stuck = RowMask<kMeasurementDim>::Constant(false);
  healthy.stuck_variance = Vector<kMeasurementDim>::Ones();
  // C = I12 (eq. 7) and a diagonal R: in SI units H = I, which lets the filter take the rows one
  // at a time (hybrid/ekf.hpp sequential_update); in other units H = D and the general update runs.
  healthy.identity_H = (measurement_scale_.array() == 1.0).all();
  healthy.diagonal_R = true;
  observations_[mode_of(HealthStatus::healthy)] = healthy;
  int stuck_mode = kHealthStatusCount;
  for (const StatusInfo& info : kStatusTable) {
    if (!info.sensor) continue;
    ObservationType noisy = healthy;
    const double anomaly_variance = scenario.estimator.anomaly_variance[sensor_index(*info.sensor)];
    for (StateIndex row : info.rows) {
      noisy.suspect[row] = true;  // eq. (9)-(10): C_j removes the sensor's rows
      noisy.anomaly_variance[row] = anomaly_variance * squared_scale[row];
    }
    observations_[mode_of(info.status)] = noisy;
    if constexpr (StuckBranch) {
      if (!info.stuck_variant) continue;
      ObservationType stuck = healthy;
      stuck.has_stuck_rows = true;
      for (StateIndex row : info.rows) {
        stuck.stuck[row] = true;
        const double std = scenario.estimator.stuck_std_ratio * std::sqrt(nominal_variance[row]);
        stuck.stuck_variance[row] = std * std;
      }
      observations_[stuck_mode++] = stuck;
    }
  }
  if constexpr (DriftBranch) {
    int drift_mode = kHealthStatusCount + (StuckBranch ? kStuckVariantCount : 0);
    for (const StatusInfo& info : kStatusTable) {
      if (!info.drift_variant) continue;
      ObservationType drifting = healthy;
      drifting.has_drift_rows = true;
      // The rate walks so that in kDriftRiseTime its standard deviation reaches drift_rate.
      const double rate = scenario.estimator.drift_rate[sensor_index(*info.sensor)];
      drifting.drift_step = scenario.T;
      drifting.likelihood_penalty = scenario.estimator.drift_evidence_rate * scenario.T;
      for (StateIndex row : info.rows) {
        drifting.drift[row] = true;
        drifting.drift_rate_variance[row] = rate * rate * (scenario.T / kDriftRiseTime) * squared_scale[row];
      }
      observations_[drift_mode++] = drifting;
    }
  }
}

template <bool StuckBranch, bool DriftBranch>
auto BasicShsModel<StuckBranch, DriftBranch>::transition_matrix(const EstimatorSettings& settings, double T)
    -> ModeMatrix {
  const double onset = step_probability(settings.drift_onset_rate, T);
  const double end = step_probability(settings.drift_end_rate, T);
  const int healthy = mode_of(HealthStatus::healthy);
  ModeMatrix pi = ModeMatrix::Zero();
  for (int a = 0; a < kModeCount; ++a)
    for (int b = 0; b < kModeCount; ++b) {
      const int from = static_cast<int>(status_of_mode(a)) - 1, to = static_cast<int>(status_of_mode(b)) - 1;
      if (is_drift_mode(a)) pi(a, b) = b == a ? 1.0 - end : b == healthy ? end : 0.0;
      else if (is_drift_mode(b)) pi(a, b) = a == healthy ? onset : 0.0;
      else if (a == b) pi(a, b) = settings.transition(from, to);
      else if (from != to) pi(a, b) = settings.transition(from, to) / sharing_modes(status_of_mode(b));
    }
  if constexpr (DriftBranch) pi(healthy, healthy) -= onset * kDriftVariantCount;
  return pi;
}

template <bool StuckBranch, bool DriftBranch>
auto BasicShsModel<StuckBranch, DriftBranch>::initial_probabilities(const EstimatorSettings& settings, double T)
    -> ModeVector {
  // As the transition: the drifting modes start at their onset probability, the others share
  // their status's.
  const double onset = step_probability(settings.drift_onset_rate, T);
  ModeVector mu;
  for (int a = 0; a < kModeCount; ++a) {
    const HealthStatus status = status_of_mode(a);
    const double share = settings.initial_probabilities[static_cast<int>(status) - 1] / sharing_modes(status);
    mu[a] = is_drift_mode(a) ? onset : share;
  }
  return mu;
}

template class BasicShsModel<false, false>;
template class BasicShsModel<true, false>;
template class BasicShsModel<false, true>;
template class BasicShsModel<true, true>;

}  // namespace copterhealth::multicopter
