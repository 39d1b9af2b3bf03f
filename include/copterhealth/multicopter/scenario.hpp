// A flight to simulate and evaluate: the vehicle, the controller, the noises, the mission,
// the anomaly schedule, and the settings of the health evaluation. Pure data; reading it from
// a file is io/scenario_file.hpp's business. Every default below that the paper does not give
// is ours ([choice], see docs/reproducing-the-paper.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "copterhealth/health/forecast.hpp"
#include "copterhealth/health/health_set.hpp"
#include "copterhealth/hybrid/options.hpp"
#include "copterhealth/multicopter/controller.hpp"
#include "copterhealth/multicopter/parameters.hpp"
#include "copterhealth/multicopter/sensors.hpp"

namespace copterhealth::multicopter {

/// One timed setpoint of the mission: from time t on, fly to `position` with yaw `psi`.
struct MissionPoint {
  double t = 0.0;                      // [s]
  Vector3 position{0.0, 0.0, -5.0};    // [m], NED
  double psi = 0.0;                    // [rad]
};

/// Standard deviations per block of the state [unit of the block].
struct BlockDeviations {
  double position = 0.0;  // [m]
  double velocity = 0.0;  // [m/s]
  double angle = 0.0;     // [rad]
  double rate = 0.0;      // [rad/s]

  /// The 12 variances, in state order.
  Vector<kStateDim> variances() const;
};

/// Settings of the health degree (eq. 11-15).
struct HealthSettings {
  health::HealthSet set;     // eps = 0.3 m (paper value), the ball of Definition 2, around the setpoint
  double window = 5.0;       // interval health window [s] (paper value)
  health::ForecastSettings forecast;  // predicted health H_N (beyond the paper)
};

/// The units in which the estimators see the measurement rows (the state stays in SI units).
/// A check of unit dependence (docs/estimator-comparison.md), not a feature of the paper:
/// `centimetre_degree` expresses positions in cm, velocities in cm/s, angles in degrees and
/// rates in degrees/s, scaling H, R, V and the readings alike.
enum class MeasurementUnits { si, centimetre_degree };

std::string_view to_string(MeasurementUnits units);
std::optional<MeasurementUnits> parse_measurement_units(std::string_view text);

/// Per measurement row, one unit of `units` in SI units' terms: y_units = scale * y_si.
Vector<kStateDim> measurement_scale(MeasurementUnits units);

/// Settings of the SHS model and its estimators ([choice] values, docs/reproducing-the-paper.md).
struct EstimatorSettings {
  Matrix<kHealthStatusCount, kHealthStatusCount> transition;  // Pi(0), rows sum to 1
  Vector<kHealthStatusCount> initial_probabilities;           // mu(0)
  double recognition_threshold = 0.9;                          // mu_T
  hybrid::ObservationPolicy policy = hybrid::ObservationPolicy::discard;
  /// Anomaly variance V of each sensor's suspect rows (inflate and discard policies) [unit^2],
  /// in the order of kSensors; the defaults are the status table's.
  std::array<double, kSensorCount> anomaly_variance;
  /// The modified IMM's two modifications (Table 3 steps 1.4 and 5), switchable one at a time:
  /// `mixed` and `none` give back the classic IMM.
  hybrid::CovarianceSetting modified_covariance = hybrid::CovarianceSetting::mixed_no_spread;
  hybrid::TransitionUpdate modified_transition_update = hybrid::TransitionUpdate::relabel;
  /// The stuck branch of the IMMs (beyond the paper, docs/stuck-sensors.md); false: the paper's
  /// four modes only.
  bool stuck_branch = true;
  /// Standard deviation of a stuck reading's repetition, relative to the nominal one [choice].
  double stuck_std_ratio = 1e-3;
  /// The drift branch of the IMMs (beyond the paper, docs/drift.md): a drifting mode for each
  /// status with a drift variant; false: none.
  bool drift_branch = false;
  /// The drift rate a drifting mode's bias may reach within kDriftRiseTime, per sensor in the
  /// order of kSensors [unit/s] (read for the sensors with a drift variant); the defaults are the
  /// status table's.
  std::array<double, kSensorCount> drift_rate;
  /// How often a drift starts and ends [1/s] (docs/drift.md): a drifting mode is entered from the
  /// healthy one only, at drift_onset_rate, and left for it at drift_end_rate; the paper's
  /// statuses' rates (`transition`) do not apply to it.
  double drift_onset_rate = 0.01;
  double drift_end_rate = 0.1;
  /// The evidence a drift must show [nats/s]: a drifting mode's log-likelihood is lowered by
  /// drift_evidence_rate T each step (hybrid::Observation::likelihood_penalty), so it is
  /// recognised only where it explains the data this much better than the healthy mode.
  double drift_evidence_rate = 4.0;
  /// Self-awareness of the IMMs (beyond the paper, docs/imm.md, "Self-awareness"): the memory of
  /// the consistency window [s], and the mean normalised innovation squared per degree of freedom
  /// of each step's most probable mode above which no mode explains the data (0: never).
  double consistency_window = 1.0;
  double unexplained_ratio = 2.0;
  /// Units of the measurement rows inside the estimators (a unit-dependence check) [choice].
  MeasurementUnits measurement_units = MeasurementUnits::si;

  EstimatorSettings();
};

/// One change to a scenario, by the key its file gives it (`--set KEY=VALUE`): KEY is a dotted
/// path with optional list indices ("estimator.policy", "anomalies[3].offset"), VALUE is YAML
/// ("drop", "[0.5, 0.5]"). io::parse_scenario applies it.
struct ScenarioOverride {
  std::string key;
  std::string value;
};

/// Parses "KEY=VALUE"; InputError naming `option` when there is no '=' or no key.
ScenarioOverride parse_override(const std::string& text, const std::string& option = "--set");

struct Scenario {
  std::string name;
  std::string description;
  double duration = 160.0;  // [s]
  double T = 0.01;          // sample time [s] (Table 4)
  std::uint64_t seed = 1;
  VehicleParameters vehicle;
  ControllerGains controller;
  BlockDeviations measurement_std{0.1, 0.05, 0.01, 0.01};  // nominal sqrt(diag R) [choice]
  BlockDeviations process_std{1e-3, 1e-2, 1e-3, 1e-2};     // sqrt(diag Q) per step [choice]
  State initial_state = State::Zero();                     // truth at t = 0
  std::vector<MissionPoint> mission;                       // sorted by t, first at t = 0
  std::vector<Anomaly> anomalies;                          // sorted, non-overlapping
  HealthSettings health;
  EstimatorSettings estimator;

  /// Number of steps: duration / T, rounded.
  long step_count() const;
  /// Time of step k [s], computed so that k = 300 at T = 0.01 prints as 3, not 3.0000000000000004.
  double time_of_step(long k) const;
  /// The setpoint in force at time t (the last mission point with t_i <= t).
  const MissionPoint& mission_at(double t) const;
};

}  // namespace copterhealth::multicopter
