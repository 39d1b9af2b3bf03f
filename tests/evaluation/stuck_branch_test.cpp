// The stuck branch (docs/stuck-sensors.md): the paper's four modes cannot see a sensor that holds
// its last value (Table 5 "lost"); with a stuck mode per sensor the IMM recognises it.
#include <gtest/gtest.h>

#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/scenario_file.hpp"

namespace copterhealth::evaluation {
namespace {

/// Identification accuracy of the modified IMM in the barometer-lost and GPS-lost intervals.
std::pair<double, double> lost_interval_accuracy(bool stuck_branch) {
  // Identification only: without the predicted health, which costs more than the flight.
  const auto scenario = io::load_scenario(
      "paper", {{"estimator.stuck_branch", stuck_branch ? "true" : "false"}, {"health.horizons", "[]"}});
  const auto flight = fly_and_evaluate(scenario, 1, "modified_imm");
  const auto& intervals = status_intervals(scenario);
  double baro = -1, gps = -1;
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    if (intervals[i].label == "baro_lost") baro = *flight.metrics->identification_accuracy_per_interval[i];
    if (intervals[i].label == "gps_lost") gps = *flight.metrics->identification_accuracy_per_interval[i];
  }
  return {baro, gps};
}

TEST(StuckBranch, ThePapersModesCannotSeeALostSensor) {
  const auto [baro, gps] = lost_interval_accuracy(false);
  EXPECT_LT(baro, 0.05);
  EXPECT_LT(gps, 0.05);
}

TEST(StuckBranch, RecognisesLostSensors) {
  const auto [baro, gps] = lost_interval_accuracy(true);
  EXPECT_GT(baro, 0.95);
  EXPECT_GT(gps, 0.95);
}

}  // namespace
}  // namespace copterhealth::evaluation
