#include "copterhealth/multicopter/estimator_observers.hpp"

#include <limits>

#include "copterhealth/core/error.hpp"

namespace copterhealth::multicopter {
namespace {

void check(hybrid::FilterStatus status, std::string_view observer) {
  if (status != hybrid::FilterStatus::ok)
    throw NumericalError(std::string(observer) + ": " + std::string(hybrid::to_string(status)));
}

/// The scenario's settings common to both IMMs on top of `options`.
hybrid::ImmOptions with_scenario_settings(hybrid::ImmOptions options, const Scenario& scenario) {
  options.recognition_threshold = scenario.estimator.recognition_threshold;
  options.consistency_memory = scenario.estimator.consistency_window / scenario.T;
  options.unexplained_ratio = scenario.estimator.unexplained_ratio;
  return options;
}

/// Per row, the variance [SI units^2] with which a mode of observation `observation` corrects the
/// state (ModeEstimate::row_variance): R_ii / H_ii^2 on a trusted row, (R_ii + V_i) / H_ii^2 on a
/// suspect row under `inflate`, infinite on a suspect row under `drop` and `discard` and on the
/// rows of a stuck or drifting sensor, which move the mode's own reading model, not the state.
template <class ObservationType>
Vector<kStateDim> correction_variance(const ObservationType& observation, hybrid::ObservationPolicy policy) {
  Vector<kStateDim> variance;
  for (int i = 0; i < kStateDim; ++i) {
    const double scale = observation.H(i, i);
    const bool unused = (observation.has_stuck_rows && observation.stuck[i]) ||
                        (observation.has_drift_rows && observation.drift[i]) ||
                        (observation.suspect[i] && policy != hybrid::ObservationPolicy::inflate);
    const double R = observation.R(i, i) + (observation.suspect[i] ? observation.anomaly_variance[i] : 0.0);
    variance[i] = unused ? std::numeric_limits<double>::infinity() : R / (scale * scale);
  }
  return variance;
}

}  // namespace

hybrid::ImmOptions classic_imm_options(const Scenario& scenario) {
  return with_scenario_settings(hybrid::classic_imm_options(scenario.estimator.policy), scenario);
}

hybrid::ImmOptions modified_imm_options(const Scenario& scenario) {
  hybrid::ImmOptions options = hybrid::modified_imm_options(scenario.estimator.policy);
  options.covariance = scenario.estimator.modified_covariance;
  options.transition_update = scenario.estimator.modified_transition_update;
  return with_scenario_settings(options, scenario);
}

// The EKF trusts every row (the healthy mode has no suspect row), so the policy is irrelevant.
EkfObserver::EkfObserver(const Scenario& scenario)
    : filter_(ShsModel(scenario), mode_of(HealthStatus::healthy), scenario.estimator.policy) {}

void EkfObserver::reset(const State& initial_estimate, const StateCovariance& initial_covariance) {
  filter_.reset(initial_estimate, initial_covariance);
}

const State& EkfObserver::step(const ObserverInput& input) {
  check(filter_.step(input.u, filter_.model().to_measurement_units(input.y)), name());
  return filter_.mean();
}

void EkfObserver::snapshot(EstimateSnapshot& out) const {
  single_gaussian_snapshot(filter_.mean(), filter_.covariance(), out);
}

bool EkfObserver::mode_estimates(ModeEstimates& out) const {
  const int mode = mode_of(HealthStatus::healthy);
  out.count = 1;
  out.fused = filter_.mean();
  out.modes[0] = {1.0, filter_.mean(), filter_.covariance(),
                  correction_variance(filter_.model().observation(mode), hybrid::ObservationPolicy::drop)};
  return true;
}

template <class Model>
ImmObserver<Model>::ImmObserver(const Scenario& scenario, const hybrid::ImmOptions& options, std::string name)
    : model_(scenario),
      options_(options),
      transition_(Model::transition_matrix(scenario.estimator, scenario.T)),
      initial_probabilities_(Model::initial_probabilities(scenario.estimator, scenario.T)),
      name_(std::move(name)),
      filter_(model_, options_, transition_, initial_probabilities_, scenario.initial_state,
              scenario.measurement_std.variances().asDiagonal().toDenseMatrix()) {}

template <class Model>
void ImmObserver<Model>::reset(const State& initial_estimate, const StateCovariance& initial_covariance) {
  filter_ = hybrid::Imm<Model>(model_, options_, transition_, initial_probabilities_, initial_estimate,
                               initial_covariance);
}

template <class Model>
const State& ImmObserver<Model>::step(const ObserverInput& input) {
  check(filter_.step(input.u, model_.to_measurement_units(input.y)), name());
  return filter_.mean();
}

template <class Model>
void ImmObserver<Model>::snapshot(EstimateSnapshot& out) const {
  static_assert(Model::kModeCount <= health::PositionMixture::kMaxComponents);
  out.mean = filter_.mean();
  out.covariance = filter_.covariance();
  out.position_mixture.clear();
  StatusEstimate& statuses = out.statuses.emplace();
  for (int j = 0; j < Model::kModeCount; ++j) {
    const double weight = filter_.mode_probabilities()[j];
    out.position_mixture.add(weight, position(filter_.mode_mean(j)),
                             filter_.uncertainty_scale() * position_covariance(filter_.mode_covariance(j)));
    statuses.probabilities[static_cast<int>(Model::status_of_mode(j)) - 1] += weight;
  }
  // Table 2 step 3.3 on the statuses: with the paper's four modes this is the IMM's own
  // recognition; with the stuck branch a status's two modes count together.
  int best = 0;
  const double largest = statuses.probabilities.maxCoeff(&best);
  statuses.recognised = largest >= options_.recognition_threshold && !filter_.unexplained() ? best + 1 : 0;
}

template <class Model>
bool ImmObserver<Model>::mode_estimates(ModeEstimates& out) const {
  static_assert(Model::kModeCount <= ModeEstimates::kMaxModes);
  out.count = Model::kModeCount;
  out.fused = filter_.mean();
  for (int j = 0; j < Model::kModeCount; ++j)
    out.modes[j] = {filter_.mode_probabilities()[j], filter_.mode_mean(j),
                    filter_.uncertainty_scale() * filter_.mode_covariance(j),
                    correction_variance(model_.observation(j), options_.policy)};
  return true;
}

template class ImmObserver<ShsModel>;
template class ImmObserver<StuckAwareShsModel>;
template class ImmObserver<DriftAwareShsModel>;
template class ImmObserver<StuckAndDriftAwareShsModel>;

std::unique_ptr<Observer> make_imm_observer(const Scenario& scenario, const hybrid::ImmOptions& options,
                                            std::string name) {
  const bool stuck = scenario.estimator.stuck_branch, drift = scenario.estimator.drift_branch;
  if (stuck && drift)
    return std::make_unique<ImmObserver<StuckAndDriftAwareShsModel>>(scenario, options, std::move(name));
  if (stuck) return std::make_unique<ImmObserver<StuckAwareShsModel>>(scenario, options, std::move(name));
  if (drift) return std::make_unique<ImmObserver<DriftAwareShsModel>>(scenario, options, std::move(name));
  return std::make_unique<ImmObserver<ShsModel>>(scenario, options, std::move(name));
}

}  // namespace copterhealth::multicopter
