// An estimator run offline on recorded steps, as `copterhealth evaluate` does: the first step's
// readings start the filter, then every step gives the estimate and its health degree H(k).
// The CLI (CSV input) and the Python bindings (arrays, or one step at a time) share it.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::evaluation {

class RecordedFlightEstimator {
 public:
  /// `estimator`: an observer name other than "ideal" (which needs the truth); InputError naming
  /// "--estimator" otherwise. `with_truth`: the steps carry the true state and status.
  RecordedFlightEstimator(multicopter::Scenario scenario, const std::string& estimator, bool with_truth);

  /// One recorded step (k, t, u, y and the mission point; the truth too when `with_truth`).
  /// The first step starts the filter at its readings (a missing one at the scenario's initial
  /// state) with P(0) = R (design.md "defaults"). Returns the step's health.
  HealthOfStep add(const multicopter::StepRecord& step);

  /// The estimate after the last step.
  const multicopter::EstimateSnapshot& estimate() const { return estimate_; }
  const multicopter::Scenario& scenario() const { return scenario_; }
  const multicopter::Observer& observer() const { return *observer_; }
  /// Ground-truth metrics of the steps so far; empty without truth.
  std::optional<FlightMetrics> metrics() const { return evaluator_.metrics(); }
  long steps() const { return steps_; }

 private:
  multicopter::Scenario scenario_;
  std::unique_ptr<multicopter::Observer> observer_;
  FlightEvaluator evaluator_;
  multicopter::EstimateSnapshot estimate_;
  long steps_ = 0;
};

}  // namespace copterhealth::evaluation
