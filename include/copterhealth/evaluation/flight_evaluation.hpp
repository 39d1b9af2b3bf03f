// The one evaluation step every flight goes through, simulated, recorded as CSV or a real log:
// an estimate -> its health degree H(k) (eq. 13-14) and the 0/1 rule of Fig. 13 -> the
// interval health (eq. 15), the summary of the flight and, when the truth is known, the
// ground-truth metrics. One health set, one tolerance of H (health::kFlightHealthTolerance).
// The sources differ only in how they produce an EvaluatedStep and what they write per step.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "copterhealth/core/step_time.hpp"
#include "copterhealth/evaluation/metrics.hpp"
#include "copterhealth/health/health_set.hpp"
#include "copterhealth/health/interval_health.hpp"
#include "copterhealth/multicopter/health_prediction.hpp"
#include "copterhealth/multicopter/health_status.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::evaluation {

/// The stretches of constant true status of a scenario: its anomalies and the healthy gaps
/// between them, tiling (0, duration].
std::vector<Interval> status_intervals(const multicopter::Scenario& scenario);

/// The health degree of a step.
struct HealthOfStep {
  double H = 1.0;            // eq. (13)-(14): the estimated mixture's probability of the health set
  double H_threshold = 1.0;  // Fig. 13: 1 if the fused estimate is inside the health set
  health::Forecast H_pred;   // the latest predicted health H_N, held between predictions (count 0: none yet)
};

/// The truth of a step, when the flight has it.
struct StepTruth {
  int status = 1;                      // 1..S
  Vector3 position = Vector3::Zero();  // true position [m]
};

/// One step as the evaluation sees it, whatever the flight and the model. The pointers are
/// read during add() only.
struct EvaluatedStep {
  double t = 0.0;                                        // [s]
  const health::PositionMixture* mixture = nullptr;      // the estimated position (eq. 13)
  Vector3 position = Vector3::Zero();                    // the fused estimate's position
  const multicopter::StatusEstimate* statuses = nullptr; // nullptr: an estimator without statuses
  Vector3 centre = Vector3::Zero();                      // pM(k), the centre of the health set
  std::optional<StepTruth> truth;
  const health::Forecast* forecast = nullptr;            // H_N predicted at this step; nullptr: none
  /// The strict interval health of the window this step opens (FlightEvaluator::opens_window),
  /// forecast at this step; empty: none.
  std::optional<double> window_strict;
};

/// A simulated or recorded step of the paper's model and its observer's estimate, as an
/// EvaluatedStep (the truth only when `with_truth`).
EvaluatedStep evaluated_step(const multicopter::StepRecord& step, const multicopter::EstimateSnapshot& estimate,
                             bool with_truth);

/// H(k) for an estimate, of the health set around `centre`.
HealthOfStep health_of(const multicopter::EstimateSnapshot& estimate, const Vector3& centre,
                       const health::HealthSet& set);

/// What the estimate said over the flight, truth or not.
struct FlightSummary {
  long steps = 0;
  double mean_H = 0.0;  // the mean of H(k) over the steps
  /// Share of steps with each status recognised: [0] none, [s] status s (estimators with
  /// statuses; zeros otherwise), and the mean probability of each status.
  std::array<double, multicopter::kVerdictCount> recognised_share{};
  std::array<double, multicopter::kHealthStatusCount> mean_status_probability{};
};

struct FlightEvaluation {
  FlightSummary summary;
  std::vector<health::IntervalHealth> interval_health;  // eq. (15) windows
  std::optional<FlightMetrics> metrics;                 // with truth only
};

/// The flight's true statuses over time, for the ground-truth metrics.
struct TruthSchedule {
  std::vector<Interval> intervals;
  double T = 0.0;  // the step [s]
};

/// The horizons of the predicted health, for scoring it against the truth.
struct ForecastHorizons {
  std::vector<double> horizons;  // [s]
  std::vector<long> steps;       // the same in steps
};

/// The horizons of a scenario's forecast settings, in steps of T.
ForecastHorizons forecast_horizons(const health::ForecastSettings& settings, double T);

class FlightEvaluator {
 public:
  /// `window`: the interval health's window [s]; `truth`: the schedule of true statuses when
  /// the steps carry the truth; `horizons`: those of the predictions the steps carry, scored with
  /// the truth.
  FlightEvaluator(const health::HealthSet& set, double window, std::optional<TruthSchedule> truth = std::nullopt,
                  const ForecastHorizons& horizons = {});
  /// The scenario's health set and window, and its schedule when `with_truth`.
  FlightEvaluator(const multicopter::Scenario& scenario, bool with_truth);

  /// Evaluate one step (in time order; with truth when the evaluator has a schedule).
  HealthOfStep add(const EvaluatedStep& step);
  HealthOfStep add(const multicopter::StepRecord& step, const multicopter::EstimateSnapshot& estimate) {
    return add(evaluated_step(step, estimate, has_truth()));
  }

  /// The evaluation of the steps so far; the last interval health window is the one in
  /// progress (partial).
  FlightEvaluation evaluation() const;
  const health::HealthSet& health_set() const { return set_; }
  /// Whether a step at time t opens an interval health window.
  bool opens_window(double t) const { return windows_.opens_window(t); }
  bool has_truth() const { return metrics_.has_value(); }

 private:
  void close_window(const health::IntervalHealth& window, bool inside, WindowScore& score) const;

  health::HealthSet set_;
  health::IntervalHealthAccumulator windows_;
  std::vector<health::IntervalHealth> interval_health_;
  std::optional<MetricsAccumulator> metrics_;
  std::optional<ForecastScore> forecast_score_;
  WindowScore window_score_;
  bool window_inside_ = true;  // the truth in the health set at every step of the window so far
  health::Forecast latest_forecast_;
  long steps_ = 0;
  double H_sum_ = 0.0;
  std::array<long, multicopter::kVerdictCount> recognised_{};
  std::array<double, multicopter::kHealthStatusCount> probability_sum_{};
};

/// The predictions of a flight of the paper's model (multicopter::HealthPredictor): at the steps
/// it is due, H_N; at the first step of each interval health window, the window's strict interval
/// health. Each prediction has its own seed, derived from the flight's and the step's, so the
/// flight's numbers do not depend on them.
class FlightPredictor {
 public:
  FlightPredictor(const multicopter::Scenario& scenario, std::uint64_t seed);

  /// Adds to `evaluated` (the step `step` of the flight, which `evaluator` is about to take) what
  /// is due at it, from `observer`'s mode estimates (nothing for an observer without any).
  /// `hold`: the setpoint to hold over the horizon (a recorded flight, whose future mission is
  /// not known at k); nullptr: the scenario's mission.
  void add(EvaluatedStep& evaluated, const multicopter::StepRecord& step, const multicopter::Observer& observer,
           const FlightEvaluator& evaluator, const multicopter::MissionPoint* hold = nullptr);

  /// The CPU time of each prediction (H_N or a window's) so far, against the prediction interval:
  /// run beside the filter, a prediction keeps up when it ends before the next is due.
  StepTimeSummary prediction_time() const { return timer_.summary(interval_); }

 private:
  multicopter::HealthPredictor predictor_;
  StepTimer timer_;
  double interval_;
  long last_step_;
  long window_steps_;
  std::uint64_t prediction_seed_, window_seed_;
  multicopter::ModeEstimates modes_;
  health::Forecast forecast_;
};

}  // namespace copterhealth::evaluation
