// The status table (health_status.hpp) and what is sized and named from it.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "copterhealth/io/log_flight_csv.hpp"
#include "copterhealth/io/simulation_csv.hpp"
#include "copterhealth/multicopter/health_status.hpp"
#include "copterhealth/multicopter/imu_model.hpp"
#include "copterhealth/multicopter/scenario.hpp"
#include "copterhealth/multicopter/shs_model.hpp"

namespace copterhealth::multicopter {
namespace {

TEST(StatusTable, StatusesAreNumberedFromOneHealthyFirstEachAnomalyWithItsSensor) {
  ASSERT_EQ(kHealthStatusCount, 4);  // the paper's q1..q4
  std::set<std::string_view> names;
  for (int s = 1; s <= kHealthStatusCount; ++s) {
    const StatusInfo& info = status_info(s);
    EXPECT_EQ(static_cast<int>(info.status), s);
    EXPECT_TRUE(names.insert(info.name).second) << info.name;
    EXPECT_EQ(info.colour.size(), 7u) << info.name;
    EXPECT_EQ(info.sensor.has_value(), s != 1) << info.name;
    EXPECT_EQ(info.rows.empty(), s == 1) << info.name;
  }
  EXPECT_EQ(status_info(HealthStatus::healthy).name, "healthy");
  for (int s = 0; s < kSensorCount; ++s) {
    EXPECT_EQ(sensor_index(kSensors[s]), s);
    EXPECT_EQ(status_info(status_of(kSensors[s])).sensor, kSensors[s]);
    EXPECT_EQ(to_string(kSensors[s]), status_info(status_of(kSensors[s])).name);
    EXPECT_LE(rows_of(kSensors[s]).size(), kMaxSensorRows);
  }
  // The paper's assignment (eq. 9-10): GPS px, py; barometer pz; compass psi.
  EXPECT_EQ(status_of(Sensor::gps), HealthStatus::gps);
  ASSERT_EQ(rows_of(Sensor::gps).size(), 2u);
  EXPECT_EQ(rows_of(Sensor::gps)[1], kPy);
  EXPECT_EQ(rows_of(Sensor::barometer)[0], kPz);
  EXPECT_EQ(rows_of(Sensor::compass)[0], kPsi);
}

TEST(StatusTable, DriftingModesFollowTheStuckOnesAndKeepTheirOwnRates) {
  using Model = StuckAndDriftAwareShsModel;
  static_assert(Model::kModeCount == kHealthStatusCount + kStuckVariantCount + kDriftVariantCount);
  EXPECT_EQ(Model::status_of_mode(7), HealthStatus::gps);
  EXPECT_EQ(Model::status_of_mode(8), HealthStatus::barometer);
  Scenario scenario;
  const Model model(scenario);
  for (int mode = 0; mode < Model::kModeCount; ++mode) {
    const auto& observation = model.observation(mode);
    EXPECT_EQ(observation.has_drift_rows, Model::is_drift_mode(mode)) << "mode " << mode;
    // Only a drifting mode pays for its bias: drift_evidence_rate nats a second.
    EXPECT_EQ(observation.likelihood_penalty,
              Model::is_drift_mode(mode) ? scenario.estimator.drift_evidence_rate * scenario.T : 0.0);
    if (!Model::is_drift_mode(mode)) continue;
    EXPECT_EQ(observation.suspect.count(), 0);
    const StatusInfo& info = status_info(Model::status_of_mode(mode));
    EXPECT_EQ(observation.drift.count(), static_cast<Eigen::Index>(info.rows.size()));
    EXPECT_EQ(observation.drift_step, scenario.T);
    const double expected = info.drift_rate * info.drift_rate * scenario.T / kDriftRiseTime;
    EXPECT_NEAR(observation.drift_rate_variance[info.rows[0]], expected, 1e-18);
  }
  // Rows sum to 1; a drifting mode is entered from the healthy mode only and left for it only; the
  // other modes keep the rates they have without the drift branch.
  const auto pi = Model::transition_matrix(scenario.estimator, scenario.T);
  const auto without = StuckAwareShsModel::transition_matrix(scenario.estimator, scenario.T);
  const double onset = 1.0 - std::exp(-scenario.estimator.drift_onset_rate * scenario.T);
  const double end = 1.0 - std::exp(-scenario.estimator.drift_end_rate * scenario.T);
  for (int a = 0; a < Model::kModeCount; ++a) {
    EXPECT_NEAR(pi.row(a).sum(), 1.0, 1e-15) << "row " << a;
    for (int b = 0; b < Model::kModeCount; ++b) {
      if (Model::is_drift_mode(a)) {
        EXPECT_EQ(pi(a, b), b == a ? 1.0 - end : b == 0 ? end : 0.0);
      } else if (Model::is_drift_mode(b)) {
        EXPECT_EQ(pi(a, b), a == 0 ? onset : 0.0);
      } else if (a != 0 || b != 0) {
        EXPECT_EQ(pi(a, b), without(a, b)) << a << " " << b;
      }
    }
  }
  EXPECT_NEAR(pi(0, 0), without(0, 0) - kDriftVariantCount * onset, 1e-15);
}

TEST(StatusTable, ModelModesFollowTheTable) {
  EXPECT_EQ(ShsModel::kModeCount, kHealthStatusCount);
  EXPECT_EQ(StuckAwareShsModel::kModeCount, kHealthStatusCount + kStuckVariantCount);
  EXPECT_EQ(ImuModel::kModeCount, kHealthStatusCount);
  for (int mode = 0; mode < kHealthStatusCount; ++mode) {
    EXPECT_EQ(static_cast<int>(ShsModel::status_of_mode(mode)), mode + 1);
    EXPECT_EQ(static_cast<int>(StuckAwareShsModel::status_of_mode(mode)), mode + 1);
  }
  // The stuck modes come after the paper's, in table order: 4, 5, 6 are GPS, baro, compass.
  EXPECT_EQ(StuckAwareShsModel::status_of_mode(4), HealthStatus::gps);
  EXPECT_EQ(StuckAwareShsModel::status_of_mode(6), HealthStatus::compass);
  const Scenario scenario;
  const StuckAwareShsModel model(scenario);
  for (int mode = 0; mode < StuckAwareShsModel::kModeCount; ++mode) {
    const auto& observation = model.observation(mode);
    const StatusInfo& info = status_info(StuckAwareShsModel::status_of_mode(mode));
    const auto& marked = mode < kHealthStatusCount ? observation.suspect : observation.stuck;
    EXPECT_EQ(marked.count(), static_cast<Eigen::Index>(info.rows.size())) << "mode " << mode;
    for (StateIndex row : info.rows) EXPECT_TRUE(marked[row]) << "mode " << mode << " row " << row;
  }
}

TEST(StatusTable, DefaultTransitionMatrixIsThePapersReadingAndGrowsWithTheTable) {
  const EstimatorSettings settings;
  for (int i = 0; i < kHealthStatusCount; ++i) EXPECT_DOUBLE_EQ(settings.transition.row(i).sum(), 1.0);
  // The literal matrix of docs/reproducing-the-paper.md, bit for bit.
  EXPECT_EQ(settings.transition(0, 0), 0.97);
  EXPECT_EQ(settings.transition(0, 3), 0.01);
  EXPECT_EQ(settings.transition(2, 0), 0.10);
  EXPECT_EQ(settings.transition(2, 2), 0.88);
  EXPECT_EQ(settings.transition(2, 1), 0.01);
  EXPECT_EQ(settings.initial_probabilities[0], 0.97);
  EXPECT_EQ(settings.anomaly_variance[sensor_index(Sensor::compass)], 0.3);
}

TEST(StatusTable, CsvColumnsCarryOneProbabilityPerStatus) {
  for (const auto& columns : {io::log_flight_columns(), io::estimate_columns()}) {
    int mu_columns = 0;
    for (const auto& name : columns) mu_columns += name.rfind("mu_", 0) == 0;
    EXPECT_EQ(mu_columns, kHealthStatusCount);
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
