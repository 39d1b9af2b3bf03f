#include "copterhealth/evaluation/flight_evaluation.hpp"

#include <span>

#include "copterhealth/health/threshold_rule.hpp"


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

HealthOfStep health_of(const EstimateSnapshot& estimate, const Vector3& mission_point, health::Region region,
                       double eps) {
  std::array<health::MixtureComponent, kMaxMixtureComponents> components;
  for (int j = 0; j < estimate.component_count; ++j)
    components[j] = {estimate.weights[j], estimate.position_means[j], estimate.position_covariances[j]};
  HealthOfStep health;
  health.H = health::mixture_probability(
      region, std::span(components.data(), static_cast<std::size_t>(estimate.component_count)), mission_point, eps,
      health::kFlightHealthTolerance);
  health.H_threshold = health::threshold_health(region, position(estimate.mean), mission_point, eps);
  return health;
}

FlightEvaluator::FlightEvaluator(const Scenario& scenario, bool with_truth)
    : eps_(scenario.health.eps), intervals_(status_intervals(scenario)) {
  health::parse(scenario.health.region, region_);
  if (with_truth) metrics_.emplace(intervals_, kHealthStatusCount, scenario.T);
}

HealthOfStep FlightEvaluator::add(const StepRecord& step, const EstimateSnapshot& estimate) {
  const Vector3 mission_point = step.mission->position;
  const HealthOfStep health = health_of(estimate, mission_point, region_, eps_);
  if (metrics_) {
    StepOutcome outcome;
    outcome.t = step.t;
    outcome.status_true = static_cast<int>(step.mode_true);
    if (estimate.has_status_probabilities) outcome.status_recognised = estimate.recognised_status;
    outcome.position_true = position(step.truth);
    outcome.position_estimate = position(estimate.mean);
    // The true event of eq. (11) is the 0/1 rule applied to the truth.
    outcome.healthy_event = health::threshold_health(region_, outcome.position_true, mission_point, eps_) == 1;
    outcome.H = health.H;
    outcome.H_threshold = health.H_threshold;
    metrics_->add(outcome);
  }
  return health;
}

std::optional<FlightMetrics> FlightEvaluator::metrics() const {
  if (!metrics_) return std::nullopt;
  return metrics_->finish();
}

}  // namespace copterhealth::evaluation
