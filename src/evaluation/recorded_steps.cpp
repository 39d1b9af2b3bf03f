#include "copterhealth/evaluation/recorded_steps.hpp"

#include <cmath>

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/interrupt.hpp"
#include "copterhealth/evaluation/estimators.hpp"

namespace copterhealth::evaluation {

std::optional<std::string> RecordedStepRules::time(double t) {
  if (std::isnan(t)) return "time is missing";
  if (!(t > last_t_)) return "time does not increase (previous row: " + std::to_string(last_t_) + ")";
  last_t_ = t;
  return std::nullopt;
}

std::optional<std::string> RecordedStepRules::step_index(double k) {
  // |k| < 2^53: an integer a double holds exactly, and far inside long (no overflowing cast).
  if (std::isnan(k) || k != std::floor(k) || std::abs(k) >= 0x1p53) return "expected an integer step index";
  return std::nullopt;
}

std::optional<std::string> RecordedStepRules::input(double u) {
  if (std::isnan(u)) return "the applied input is missing (the model needs it every step)";
  return std::nullopt;
}

std::optional<std::string> RecordedStepRules::status(double status) {
  for (int s = 1; s <= multicopter::kHealthStatusCount; ++s)
    if (status == s) return std::nullopt;
  std::string list;
  for (int s = 1; s <= multicopter::kHealthStatusCount; ++s)
    list += (s == 1 ? "" : s == multicopter::kHealthStatusCount ? " or " : ", ") + std::to_string(s);
  return "expected " + list;
}

std::optional<std::string> RecordedStepRules::truth(double x) {
  if (std::isnan(x)) return "the true state is missing";
  return std::nullopt;
}

std::optional<std::string> RecordedStepRules::mission(double p) {
  if (std::isnan(p)) return "the mission point is missing";
  return std::nullopt;
}

RecordedStepEstimator::RecordedStepEstimator(multicopter::Scenario scenario, const std::string& estimator,
                                             bool with_truth)
    : scenario_(std::move(scenario)),
      observer_(estimator_for(estimator, scenario_)),
      evaluator_(scenario_, with_truth),
      predictor_(scenario_, scenario_.seed) {}

HealthOfStep RecordedStepEstimator::add(const multicopter::StepRecord& step) {
  throw_if_interrupted();
  if (steps_ == 0) {
    multicopter::State start = step.y;
    for (int i = 0; i < multicopter::kStateDim; ++i)
      if (std::isnan(start[i])) start[i] = scenario_.initial_state[i];
    observer_->reset(start, scenario_.measurement_std.variances().asDiagonal().toDenseMatrix());
  }
  timer_.start();
  observer_->step({step.u, step.y, step.truth});
  observer_->snapshot(estimate_);
  ++steps_;
  EvaluatedStep evaluated = evaluated_step(step, estimate_, evaluator_.has_truth());
  timer_.stop();
  predictor_.add(evaluated, step, *observer_, evaluator_, step.mission);  // outside the step's timer
  timer_.start();
  const HealthOfStep health = evaluator_.add(evaluated);
  timer_.stop();
  timer_.record();
  return health;
}

}  // namespace copterhealth::evaluation
