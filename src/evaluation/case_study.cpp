#include "copterhealth/evaluation/case_study.hpp"

#include <algorithm>
#include <chrono>

#include "copterhealth/core/error.hpp"
#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::evaluation {
namespace {

using namespace multicopter;

/// Times another observer's step (the estimator's cost per cycle) without changing it.
class TimedObserver final : public Observer {
 public:
  explicit TimedObserver(Observer& inner) : inner_(inner) {}
  std::string_view name() const override { return inner_.name(); }
  void reset(const State& x, const StateCovariance& P) override { inner_.reset(x, P); }
  const State& step(const ObserverInput& input) override {
    const auto start = std::chrono::steady_clock::now();
    step_timer.start();
    const State& estimate = inner_.step(input);
    step_timer.stop();
    elapsed_ += std::chrono::steady_clock::now() - start;
    ++steps_;
    return estimate;
  }
  void snapshot(EstimateSnapshot& out) const override { inner_.snapshot(out); }
  bool mode_estimates(ModeEstimates& out) const override { return inner_.mode_estimates(out); }
  double seconds_per_step() const {
    return steps_ ? std::chrono::duration<double>(elapsed_).count() / static_cast<double>(steps_) : 0.0;
  }
  StepTimer step_timer;  // the observer's step, to which the caller adds the step's H

 private:
  Observer& inner_;
  std::chrono::steady_clock::duration elapsed_{};
  long steps_ = 0;
};

}  // namespace

EstimatorFlight fly_and_evaluate(const Scenario& scenario, std::uint64_t seed, const std::string& estimator,
                                 const EvaluatedStepSink& sink) {
  const auto observer = observer_for(estimator, scenario, "estimator");
  TimedObserver timed(*observer);
  FlightEvaluator evaluator(scenario, /*with_truth=*/true);
  FlightPredictor predictor(scenario, seed);
  EstimateSnapshot estimate;
  simulate(scenario, seed, timed, [&](const StepRecord& step, const Observer& in_loop) {
    in_loop.snapshot(estimate);
    EvaluatedStep evaluated = evaluated_step(step, estimate, /*with_truth=*/true);
    predictor.add(evaluated, step, in_loop, evaluator);  // timed on its own: it runs beside the filter
    timed.step_timer.start();
    const HealthOfStep health = evaluator.add(evaluated);
    timed.step_timer.stop();
    timed.step_timer.record();
    if (sink) sink(step, estimate, health);
  });
  FlightEvaluation evaluation = evaluator.evaluation();
  EstimatorFlight flight;
  flight.estimator = estimator;
  flight.metrics = std::move(evaluation.metrics);
  flight.summary = evaluation.summary;
  flight.interval_health = std::move(evaluation.interval_health);
  flight.seconds_per_cycle = timed.seconds_per_step();
  flight.step_time = timed.step_timer.summary(scenario.T);
  flight.prediction_time = predictor.prediction_time();
  return flight;
}

}  // namespace copterhealth::evaluation
