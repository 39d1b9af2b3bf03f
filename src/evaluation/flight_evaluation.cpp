#include "copterhealth/evaluation/flight_evaluation.hpp"

#include "copterhealth/core/random.hpp"

namespace copterhealth::evaluation {

using namespace multicopter;

std::vector<Interval> status_intervals(const Scenario& scenario) {
  std::vector<Interval> intervals;
  double t = 0.0;
  for (const Anomaly& anomaly : scenario.anomalies) {
    if (anomaly.start >= scenario.duration) break;
    if (anomaly.start > t) intervals.push_back({t, anomaly.start, static_cast<int>(HealthStatus::healthy), "none"});
    const double end = std::min(anomaly.end, scenario.duration);
    intervals.push_back({anomaly.start, end, static_cast<int>(status_of(anomaly.sensor)), anomaly_label(&anomaly)});
    t = end;
  }
  if (t < scenario.duration)
    intervals.push_back({t, scenario.duration, static_cast<int>(HealthStatus::healthy), "none"});
  return intervals;
}

EvaluatedStep evaluated_step(const StepRecord& step, const EstimateSnapshot& estimate, bool with_truth) {
  EvaluatedStep evaluated;
  evaluated.t = step.t;
  evaluated.mixture = &estimate.position_mixture;
  evaluated.position = position(estimate.mean);
  evaluated.statuses = estimate.statuses ? &*estimate.statuses : nullptr;
  evaluated.centre = step.mission->position;
  if (with_truth) evaluated.truth = StepTruth{static_cast<int>(step.mode_true), position(step.truth)};
  return evaluated;
}

HealthOfStep health_of(const EstimateSnapshot& estimate, const Vector3& centre, const health::HealthSet& set) {
  return {set.probability(estimate.position_mixture.view(), centre),
          static_cast<double>(set.contains(position(estimate.mean), centre)), {}};
}

ForecastHorizons forecast_horizons(const health::ForecastSettings& settings, double T) {
  return {settings.horizons, settings.horizon_steps(T)};
}

FlightEvaluator::FlightEvaluator(const health::HealthSet& set, double window, std::optional<TruthSchedule> truth,
                                 const ForecastHorizons& horizons)
    : set_(set), windows_(window) {
  if (!truth) return;
  metrics_.emplace(std::move(truth->intervals), kHealthStatusCount, truth->T);
  if (!horizons.horizons.empty()) forecast_score_.emplace(horizons.horizons, horizons.steps);
}

FlightEvaluator::FlightEvaluator(const Scenario& scenario, bool with_truth)
    : FlightEvaluator(scenario.health.set, scenario.health.window,
                      with_truth ? std::optional<TruthSchedule>(TruthSchedule{status_intervals(scenario), scenario.T})
                                 : std::nullopt,
                      forecast_horizons(scenario.health.forecast, scenario.T)) {}

HealthOfStep FlightEvaluator::add(const EvaluatedStep& step) {
  if (step.forecast) latest_forecast_ = *step.forecast;
  const HealthOfStep health{set_.probability(step.mixture->view(), step.centre),
                            static_cast<double>(set_.contains(step.position, step.centre)), latest_forecast_};
  const bool opens = windows_.opens_window(step.t);
  if (auto window = windows_.add(step.t, health.H)) {
    close_window(*window, window_inside_, window_score_);
    interval_health_.push_back(*window);
  }
  if (opens) window_inside_ = true;
  if (step.window_strict) windows_.set_strict(*step.window_strict);
  if (step.truth) window_inside_ = window_inside_ && set_.contains(step.truth->position, step.centre) == 1;
  ++steps_;
  H_sum_ += health.H;
  if (step.statuses) {
    ++recognised_[static_cast<std::size_t>(step.statuses->recognised)];
    for (int j = 0; j < kHealthStatusCount; ++j) probability_sum_[j] += step.statuses->probabilities[j];
  }
  if (metrics_ && step.truth) {
    StepOutcome outcome;
    outcome.t = step.t;
    outcome.status_true = step.truth->status;
    if (step.statuses) outcome.status_recognised = step.statuses->recognised;
    outcome.position_true = step.truth->position;
    outcome.position_estimate = step.position;
    // The true event of eq. (11) is the 0/1 rule applied to the truth.
    outcome.healthy_event = set_.contains(step.truth->position, step.centre) == 1;
    outcome.H = health.H;
    outcome.H_threshold = health.H_threshold;
    metrics_->add(outcome);
    if (forecast_score_) forecast_score_->add(outcome.healthy_event, step.forecast, health.H, health.H_threshold);
  }
  return health;
}

void FlightEvaluator::close_window(const health::IntervalHealth& window, bool inside, WindowScore& score) const {
  if (metrics_ && window.strict) score.add(*window.strict, window.health, inside);
}

FlightEvaluation FlightEvaluator::evaluation() const {
  FlightEvaluation evaluation;
  FlightSummary& summary = evaluation.summary;
  summary.steps = steps_;
  if (steps_ > 0) {
    const double n = static_cast<double>(steps_);
    summary.mean_H = H_sum_ / n;
    for (std::size_t i = 0; i < recognised_.size(); ++i) summary.recognised_share[i] = recognised_[i] / n;
    for (int j = 0; j < kHealthStatusCount; ++j) summary.mean_status_probability[j] = probability_sum_[j] / n;
  }
  evaluation.interval_health = interval_health_;
  WindowScore window_score = window_score_;
  if (auto window = windows_.in_progress()) {
    close_window(*window, window_inside_, window_score);
    evaluation.interval_health.push_back(*window);
  }
  if (metrics_) {
    evaluation.metrics = metrics_->finish();
    if (forecast_score_) evaluation.metrics->forecasts = forecast_score_->finish();
    if (window_score.result().windows > 0) evaluation.metrics->strict_interval = window_score.result();
  }
  return evaluation;
}

namespace {
/// The streams of the predictions' random numbers (the simulator's are 0 and 1).
constexpr std::uint64_t kPredictionStream = 2, kWindowStream = 3;
}  // namespace

FlightPredictor::FlightPredictor(const Scenario& scenario, std::uint64_t seed)
    : predictor_(scenario),
      interval_(scenario.health.forecast.interval),
      last_step_(scenario.step_count()),
      window_steps_(std::max(1L, std::lround(scenario.health.window / scenario.T))),
      prediction_seed_(Random::derive_seed(seed, kPredictionStream)),
      window_seed_(Random::derive_seed(seed, kWindowStream)) {}

void FlightPredictor::add(EvaluatedStep& evaluated, const StepRecord& step, const Observer& observer,
                          const FlightEvaluator& evaluator, const MissionPoint* hold) {
  const bool due = predictor_.due(step.k), opens_window = predictor_.enabled() && evaluator.opens_window(step.t);
  if (!(due || opens_window) || !observer.mode_estimates(modes_)) return;
  const auto timed = [this](auto&& prediction) {  // one prediction, one record of the timer
    timer_.start();
    auto result = prediction();
    timer_.stop();
    timer_.record();
    return result;
  };
  if (due) {
    forecast_ = timed([&] {
      return predictor_.predict(step.k, modes_, step.y, Random::derive_seed(prediction_seed_, step.k), hold);
    });
    evaluated.forecast = &forecast_;
  }
  if (opens_window) {
    // A window the flight ends in is forecast over the steps it has (at least this one).
    const long steps = std::max(1L, std::min(window_steps_, last_step_ - step.k + 1));
    evaluated.window_strict = timed([&] {
      return predictor_.predict_window(step.k, steps, modes_, step.y, Random::derive_seed(window_seed_, step.k), hold);
    });
  }
}

}  // namespace copterhealth::evaluation
