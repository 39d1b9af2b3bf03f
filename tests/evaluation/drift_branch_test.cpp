// The drift branch (docs/drift.md): on `ramp` the paper's modes and the stuck ones follow a slow
// GPS drift into the state and then lock in; a drifting mode with its own bias sees it, keeps the
// estimate on the truth, and lets go when the GPS is right again.
#include <gtest/gtest.h>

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
  const auto scenario = io::load_scenario("ramp", {{"estimator.drift_branch", drift_branch ? "true" : "false"}});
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

TEST(DriftBranch, StaysOffHealthyDataAfterARecognisedAnomaly) {
  // marginal, seed 1: after the GPS noise (6-20 s) the modified IMM's relabelling had tied the
  // drifting modes to the GPS mode; the drifting barometer then held 20-30 s of healthy flight
  // (identification 0 there).
  const auto scenario = io::load_scenario("marginal", {{"estimator.drift_branch", "true"}});
  const auto flight = fly_and_evaluate(scenario, 1, "modified_imm");
  const auto& intervals = status_intervals(scenario);
  bool seen = false;
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    if (intervals[i].start != 20.0) continue;
    ASSERT_EQ(intervals[i].label, "none");
    EXPECT_GT(*flight.metrics->identification_accuracy_per_interval[i], 0.9);  // 0.942 with the links kept
    seen = true;
  }
  EXPECT_TRUE(seen);
}

}  // namespace
}  // namespace copterhealth::evaluation
