// What the estimator benchmarks and the instruction-count program share: the seed-1 paper
// flight, flown once with an estimator in the loop and its inputs, measurements and mission
// points recorded, so that the cycles replay realistic states (every anomaly of Table 5), and the
// health degree H(k) of an IMM's mixture as the flight evaluation computes it.
#pragma once

#include <array>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::bench {

struct PaperFlight {
  multicopter::Scenario scenario;
  std::vector<multicopter::Input> u;
  std::vector<multicopter::Measurement> y;
  std::vector<Vector3> mission_point;
};

/// `scenario` flown with seed 1 and the estimator `estimator` (a name of make_observer) in the loop.
inline PaperFlight record_flight(multicopter::Scenario scenario, const std::string& estimator) {
  PaperFlight flight{std::move(scenario), {}, {}, {}};
  const auto observer = multicopter::make_observer(estimator, flight.scenario);
  multicopter::simulate(flight.scenario, 1, *observer,
                        [&](const multicopter::StepRecord& step, const multicopter::Observer&) {
                          flight.u.push_back(step.u);
                          flight.y.push_back(step.y);
                          flight.mission_point.push_back(step.mission->position);
                        });
  return flight;
}

/// The covariance the estimators start from: the measurement variances (as the observers do).
inline multicopter::StateCovariance initial_covariance(const multicopter::Scenario& scenario) {
  return scenario.measurement_std.variances().asDiagonal();
}

/// The IMM on `Model` the observers fly for `scenario`, with `options`, at the start of the flight.
template <class Model>
hybrid::Imm<Model> make_imm(const multicopter::Scenario& scenario, const hybrid::ImmOptions& options) {
  return hybrid::Imm<Model>(Model(scenario), options, Model::transition_matrix(scenario.estimator, scenario.T),
                            Model::initial_probabilities(scenario.estimator, scenario.T), scenario.initial_state,
                            initial_covariance(scenario));
}

/// The IMM's mixture of position Gaussians (eq. 13-14): one component per mode.
template <class Model>
std::array<health::MixtureComponent, Model::kModeCount> position_mixture(const hybrid::Imm<Model>& imm) {
  std::array<health::MixtureComponent, Model::kModeCount> components;
  for (int j = 0; j < Model::kModeCount; ++j)
    components[j] = {imm.mode_probabilities()[j], multicopter::position(imm.mode_mean(j)),
                     multicopter::position_covariance(imm.mode_covariance(j))};
  return components;
}

/// H(k) of a mixture at step k of the flight, as the flight evaluation computes it
/// (flight_evaluation.cpp: the scenario's health set, the same tolerance).
inline double health_degree(std::span<const health::MixtureComponent> components, const PaperFlight& flight,
                            std::size_t k) {
  return flight.scenario.health.set.probability(components, flight.mission_point[k]);
}

}  // namespace copterhealth::bench
