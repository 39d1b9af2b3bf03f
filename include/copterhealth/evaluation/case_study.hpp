// The paper's case study (section 4, Table 1): one scenario flown once per estimator, each in
// its own closed loop with the same random numbers, every step evaluated.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "copterhealth/core/step_time.hpp"
#include "copterhealth/evaluation/estimators.hpp"
#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/health/interval_health.hpp"

namespace copterhealth::evaluation {

/// What one estimator's flight gave.
struct EstimatorFlight {
  std::string estimator;
  std::optional<FlightMetrics> metrics;
  FlightSummary summary;
  std::vector<health::IntervalHealth> interval_health;  // eq. (15) windows
  double seconds_per_cycle = 0.0;  // wall-clock time of the observer's step, mean over the flight
  /// The CPU time of each step's estimate and H, against the scenario's T.
  StepTimeSummary step_time;
  /// The CPU time of each prediction, against the prediction interval (FlightPredictor).
  StepTimeSummary prediction_time;
};

/// Sees every evaluated step (to write flight.csv).
using EvaluatedStepSink = std::function<void(const multicopter::StepRecord&, const multicopter::EstimateSnapshot&,
                                             const HealthOfStep&)>;

/// Fly `scenario` with `estimator` (an observer name) in the loop and evaluate every step.
/// Throws InputError for an unknown estimator.
EstimatorFlight fly_and_evaluate(const multicopter::Scenario& scenario, std::uint64_t seed,
                                 const std::string& estimator, const EvaluatedStepSink& sink = {});

}  // namespace copterhealth::evaluation
