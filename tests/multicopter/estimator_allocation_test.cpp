// The per-step work of the case study allocates nothing: each estimator's observer step, its
// snapshot and the health degree H(k) of the snapshot (the path FlightEvaluator::add takes),
// on the multicopter model, over the whole seed-1 paper flight (every anomaly of Table 5, so
// every code path of the health degree the flight reaches: shortcuts, series, quadrature).
// Allocations are counted by the malloc interposition of tests/hybrid/imm_allocation_test.cpp.
#include <gtest/gtest.h>

#include <vector>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"
#include "support/allocation_counter.hpp"

namespace copterhealth::multicopter {
namespace {

struct RecordedFlight {
  std::vector<Input> u;
  std::vector<Measurement> y;
  std::vector<State> truth;
};

RecordedFlight record(const Scenario& scenario) {
  RecordedFlight flight;
  const auto observer = make_observer("modified_imm", scenario);
  simulate(scenario, 1, *observer, [&](const StepRecord& step, const Observer&) {
    flight.u.push_back(step.u);
    flight.y.push_back(step.y);
    flight.truth.push_back(step.truth);
  });
  return flight;
}

/// Allocations while `observer` runs the recorded flight, with the snapshot and H(k) of every step.
long allocations_over_flight(const Scenario& scenario, const RecordedFlight& flight, Observer& observer) {
  observer.reset(scenario.initial_state, scenario.measurement_std.variances().asDiagonal());
  const Vector3 mission_point = scenario.mission.front().position;
  EstimateSnapshot snapshot;
  double health_sum = 0.0;
  const long count = testing::allocations_during([&] {
    for (std::size_t k = 0; k < flight.u.size(); ++k) {
      observer.step({flight.u[k], flight.y[k], flight.truth[k]});
      observer.snapshot(snapshot);
      health_sum += evaluation::health_of(snapshot, mission_point, scenario.health.set).H;
    }
  });
  // The flight really ran: H is a probability at every step and mostly near 1 in the case study.
  EXPECT_GT(health_sum, 0.5 * static_cast<double>(flight.u.size()));
  EXPECT_LE(health_sum, static_cast<double>(flight.u.size()));
  return count;
}

TEST(EstimatorAllocation, CaseStudyStepsDoNotAllocate) {
  if (!testing::kCanCountAllocations) GTEST_SKIP() << "allocation counting needs glibc and no sanitizer";
  for (const bool stuck_branch : {false, true}) {
    Scenario scenario = io::load_scenario("paper");
    scenario.estimator.stuck_branch = stuck_branch;  // 4 modes (the paper's) or 7
    const RecordedFlight flight = record(scenario);
    ASSERT_EQ(flight.u.size(), 16000u);
    for (const char* name : {"ekf", "classic_imm", "modified_imm"}) {
      const auto observer = make_observer(name, scenario);
      ASSERT_TRUE(observer);
      EXPECT_EQ(allocations_over_flight(scenario, flight, *observer), 0)
          << name << (stuck_branch ? " (stuck branch)" : " (4 modes)");
    }
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
