// An estimator of the paper's model run offline on recorded steps (a CSV in simulate's format,
// arrays, or one step at a time), as `copterhealth evaluate` does: the first step's readings
// start the filter, then every step gives the estimate, which goes through the flight
// evaluation (flight_evaluation.hpp). The CLI and the Python bindings share it.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "copterhealth/core/step_time.hpp"
#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::evaluation {

/// What a recorded step must satisfy, however it was recorded (a CSV row, arrays, one step at
/// a time): each check returns what is wrong, or nothing; the caller names the place.
class RecordedStepRules {
 public:
  /// Present, and later than the previous step's (remembered).
  std::optional<std::string> time(double t);
  /// An integer step index k, exactly held by a double.
  static std::optional<std::string> step_index(double k);
  /// Each entry of the applied input u is present (the model needs it every step).
  static std::optional<std::string> input(double u);
  /// A true status 1..S, each entry of the true state present, each of the mission point.
  static std::optional<std::string> status(double status);
  static std::optional<std::string> truth(double x);
  static std::optional<std::string> mission(double p);
  double last_time() const { return last_t_; }

 private:
  double last_t_ = -1e300;
};

class RecordedStepEstimator {
 public:
  /// `estimator`: an observer name other than "ideal" (which needs the truth); InputError naming
  /// "--estimator" otherwise. `with_truth`: the steps carry the true state and status.
  RecordedStepEstimator(multicopter::Scenario scenario, const std::string& estimator, bool with_truth);

  /// One recorded step (k, t, u, y and the mission point; the truth too when `with_truth`).
  /// The first step starts the filter at its readings (a missing one at the scenario's initial
  /// state) with P(0) = R ([choice], as the simulator starts its observer). Returns the step's
  /// health, with the predicted health (FlightPredictor; the recorded mission point held over the
  /// horizon, its future being unknown at the step).
  HealthOfStep add(const multicopter::StepRecord& step);

  /// The estimate after the last step.
  const multicopter::EstimateSnapshot& estimate() const { return estimate_; }
  const multicopter::Scenario& scenario() const { return scenario_; }
  const multicopter::Observer& observer() const { return *observer_; }
  /// The evaluation of the steps so far (ground-truth metrics only with truth).
  FlightEvaluation evaluation() const { return evaluator_.evaluation(); }
  long steps() const { return steps_; }
  /// The CPU time of each step's estimate and H so far, against the scenario's T.
  StepTimeSummary step_time() const { return timer_.summary(scenario_.T); }

 private:
  multicopter::Scenario scenario_;
  std::unique_ptr<multicopter::Observer> observer_;
  FlightEvaluator evaluator_;
  FlightPredictor predictor_;
  multicopter::EstimateSnapshot estimate_;
  long steps_ = 0;
  StepTimer timer_;
};

}  // namespace copterhealth::evaluation
