#include "copterhealth/multicopter/estimator_observers.hpp"

#include "copterhealth/core/error.hpp"

namespace copterhealth::multicopter {
namespace {

void check(hybrid::FilterStatus status, std::string_view observer) {
  if (status != hybrid::FilterStatus::ok)
    throw NumericalError(std::string(observer) + ": " + std::string(hybrid::to_string(status)));
}

}  // namespace

hybrid::ImmOptions classic_imm_options(const Scenario& scenario) {
  hybrid::ImmOptions options = hybrid::classic_imm_options(scenario.estimator.policy);
  options.recognition_threshold = scenario.estimator.recognition_threshold;
  return options;
}

hybrid::ImmOptions modified_imm_options(const Scenario& scenario) {
  hybrid::ImmOptions options = hybrid::modified_imm_options(scenario.estimator.policy);
  options.covariance = scenario.estimator.modified_covariance;
  options.recognition_threshold = scenario.estimator.recognition_threshold;
  return options;
}

// The EKF trusts every row (the healthy mode has no suspect row), so the policy is irrelevant.
EkfObserver::EkfObserver(const Scenario& scenario)
    : filter_(ShsModel(scenario), mode_of(HealthStatus::healthy), scenario.estimator.policy) {}

void EkfObserver::reset(const State& initial_estimate, const StateCovariance& initial_covariance) {
  filter_.reset(initial_estimate, initial_covariance);
}

const State& EkfObserver::step(const ObserverInput& input) {
  check(filter_.step(input.u, input.y), name());
  return filter_.mean();
}

void EkfObserver::snapshot(EstimateSnapshot& out) const {
  single_gaussian_snapshot(filter_.mean(), filter_.covariance(), out);
}

ImmObserver::ImmObserver(const Scenario& scenario, const hybrid::ImmOptions& options, std::string name)
    : model_(scenario),
      options_(options),
      transition_(scenario.estimator.transition),
      initial_probabilities_(scenario.estimator.initial_probabilities),
      name_(std::move(name)),
      filter_(model_, options_, transition_, initial_probabilities_, scenario.initial_state,
              scenario.measurement_std.variances().asDiagonal().toDenseMatrix()) {}

void ImmObserver::reset(const State& initial_estimate, const StateCovariance& initial_covariance) {
  filter_ = hybrid::Imm<ShsModel>(model_, options_, transition_, initial_probabilities_, initial_estimate,
                                  initial_covariance);
}

const State& ImmObserver::step(const ObserverInput& input) {
  check(filter_.step(input.u, input.y), name());
  return filter_.mean();
}

void ImmObserver::snapshot(EstimateSnapshot& out) const {
  out.mean = filter_.mean();
  out.covariance = filter_.covariance();
  out.component_count = kHealthStatusCount;
  for (int j = 0; j < kHealthStatusCount; ++j) {
    out.weights[j] = filter_.mode_probabilities()[j];
    out.position_means[j] = position(filter_.mode_mean(j));
    out.position_covariances[j] = position_covariance(filter_.mode_covariance(j));
  }
  out.has_status_probabilities = true;
  out.status_probabilities = filter_.mode_probabilities();
  out.recognised_status = filter_.recognised_mode() < 0 ? 0 : filter_.recognised_mode() + 1;
}

}  // namespace copterhealth::multicopter
