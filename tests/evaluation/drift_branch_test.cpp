// The drift branch (docs/drift.md): on `ramp` the paper's modes and the stuck ones follow a slow
// GPS drift into the state and then lock in; a drifting mode with its own bias sees it, keeps the
// estimate on the truth, and lets go when the GPS is right again.
#include <gtest/gtest.h>

#include <cstdint>

#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/scenario_file.hpp"

namespace copterhealth::evaluation {
namespace {

struct RampFlight {
  double gps_drift = -1.0;  // identification accuracy in the GPS drift interval (50-60 s)
  double after = -1.0;      // ... in the healthy interval after it (60-70 s)
  double baro_drift = -1.0;  // ... in the barometer drift interval (70-90 s)
  double rmse = -1.0;       // position RMSE of the whole flight [m]
};

RampFlight fly_ramp(bool drift_branch) {
  // Identification only: without the predicted health, which costs more than the flight.
  const auto scenario = io::load_scenario(
      "ramp", {{"estimator.drift_branch", drift_branch ? "true" : "false"}, {"health.horizons", "[]"}});
  const auto flight = fly_and_evaluate(scenario, 1, "modified_imm");
  const auto& intervals = status_intervals(scenario);
  RampFlight out;
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    if (intervals[i].label == "gps_drift") {
      out.gps_drift = *flight.metrics->identification_accuracy_per_interval[i];
      out.after = *flight.metrics->identification_accuracy_per_interval[i + 1];
    }
    if (intervals[i].label == "baro_drift") out.baro_drift = *flight.metrics->identification_accuracy_per_interval[i];
  }
  out.rmse = flight.metrics->position_rmse;
  return out;
}

TEST(DriftBranch, WithoutItASlowGpsDriftLocksTheEstimatorIn) {
  const RampFlight flight = fly_ramp(false);
  EXPECT_LT(flight.gps_drift, 0.05);
  EXPECT_LT(flight.after, 0.05);
  EXPECT_GT(flight.rmse, 2.0);
}

TEST(DriftBranch, SeesTheSlowGpsDriftAndLetsGoAfterIt) {
  const RampFlight flight = fly_ramp(true);
  EXPECT_GT(flight.gps_drift, 0.85);
  EXPECT_GT(flight.after, 0.95);
  EXPECT_LT(flight.rmse, 0.1);
  // The evidence rate lets the barometer's 0.05 m/s build up evidence: 0.84 (0.76 with the end
  // rate as the threshold, docs/drift.md).
  EXPECT_GT(flight.baro_drift, 0.8);
}

/// The identification accuracy of the modified IMM with the drift branch on `marginal` in the
/// healthy interval after the GPS noise (20-30 s).
double marginal_after_gps_noise(std::uint64_t seed) {
  const auto scenario = io::load_scenario("marginal", {{"estimator.drift_branch", "true"}, {"health.horizons", "[]"}});
  const auto flight = fly_and_evaluate(scenario, seed, "modified_imm");
  const auto& intervals = status_intervals(scenario);
  for (std::size_t i = 0; i < intervals.size(); ++i)
    if (intervals[i].start == 20.0 && intervals[i].label == "none")
      return *flight.metrics->identification_accuracy_per_interval[i];
  ADD_FAILURE() << "no healthy interval from 20 s";
  return -1.0;
}

TEST(DriftBranch, StaysOffHealthyDataAfterARecognisedAnomaly) {
  // Seed 1: the relabelling had tied the drifting modes to the GPS mode recognised in the GPS
  // noise (6-20 s), and the drifting barometer then held 20-30 s (identification 0 there).
  EXPECT_GT(marginal_after_gps_noise(1), 0.9);  // 0.942 with the links kept
  // A campaign's seed: a compass anomaly recognised for a moment at 24.5 s gave the healthy mode
  // its row (persistence 0.88), which the drifting barometer (0.999) outlasted until 30 s
  // (identification 0.41 there).
  EXPECT_GT(marginal_after_gps_noise(9648886400068060533ULL), 0.9);  // 0.934 with the ratio kept
}

}  // namespace
}  // namespace copterhealth::evaluation
