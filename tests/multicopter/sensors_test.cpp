// The measurements of the paper scenario have the statistics Table 5 prescribes.
#include "copterhealth/multicopter/sensors.hpp"

#include <gtest/gtest.h>

#include <map>

#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::multicopter {
namespace {

struct Moments {
  long n = 0;
  double sum = 0.0, sum_squares = 0.0;
  void add(double v) { ++n, sum += v, sum_squares += v * v; }
  double mean() const { return sum / n; }
  double variance() const { return (sum_squares - sum * sum / n) / (n - 1); }
};

/// Measurement error y - x of one row over [t0, t1), from a simulated paper flight.
class PaperMeasurements : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scenario_ = new Scenario(io::load_scenario("paper"));
    steps_ = new std::vector<StepRecord>();
    IdealObserver observer;
    simulate(*scenario_, 7, observer, [](const StepRecord& step, const Observer&) { steps_->push_back(step); });
  }
  static void TearDownTestSuite() {
    delete steps_;
    delete scenario_;
  }
  static Moments error(StateIndex row, double t0, double t1) {
    Moments m;
    for (const auto& step : *steps_)
      if (step.t > t0 && step.t <= t1) m.add(step.y[row] - step.truth[row]);
    return m;
  }
  /// |estimate - expected| within 5 standard errors of a Gaussian sample's variance.
  static void expect_variance(const Moments& m, double expected) {
    EXPECT_NEAR(m.variance(), expected, 5.0 * expected * std::sqrt(2.0 / m.n));
  }
  static inline Scenario* scenario_ = nullptr;
  static inline std::vector<StepRecord>* steps_ = nullptr;
};

TEST_F(PaperMeasurements, SixteenThousandSteps) {
  ASSERT_EQ(steps_->size(), 16000u);
  EXPECT_EQ(steps_->front().k, 1);
  EXPECT_DOUBLE_EQ(steps_->back().t, 160.0);
}

TEST_F(PaperMeasurements, LabelsFollowTableFive) {
  const std::vector<std::tuple<double, double, HealthStatus, std::string>> table5 = {
      {0, 6, HealthStatus::healthy, "none"},         {6, 20, HealthStatus::gps, "gps_noise"},
      {20, 30, HealthStatus::healthy, "none"},       {30, 40, HealthStatus::barometer, "baro_noise"},
      {40, 50, HealthStatus::compass, "compass_noise"}, {50, 60, HealthStatus::gps, "gps_drift"},
      {60, 70, HealthStatus::healthy, "none"},       {70, 90, HealthStatus::barometer, "baro_drift"},
      {90, 100, HealthStatus::healthy, "none"},      {100, 130, HealthStatus::barometer, "baro_lost"},
      {130, 160, HealthStatus::gps, "gps_lost"}};
  for (const auto& step : *steps_) {
    // Step k is the sample period ((k-1) T, k T]: 6-20 s are steps 601..2000.
    bool found = false;
    for (const auto& [t0, t1, status, label] : table5)
      if (step.k > std::lround(t0 * 100) && step.k <= std::lround(t1 * 100)) {
        found = true;
        ASSERT_EQ(step.mode_true, status) << "k = " << step.k;
        ASSERT_EQ(anomaly_label(step.anomaly), label) << "k = " << step.k;
      }
    ASSERT_TRUE(found);
  }
  EXPECT_EQ((*steps_)[599].mode_true, HealthStatus::healthy);  // k = 600, t = 6
  EXPECT_EQ((*steps_)[600].mode_true, HealthStatus::gps);      // k = 601, t = 6.01
  EXPECT_EQ((*steps_)[15999].mode_true, HealthStatus::gps);    // k = 16000, t = 160: GPS lost
}

TEST_F(PaperMeasurements, NominalNoiseInHealthyIntervals) {
  expect_variance(error(kPx, 20, 30), 0.01);
  expect_variance(error(kPz, 60, 70), 0.01);
  expect_variance(error(kVx, 0, 160), 0.0025);
  expect_variance(error(kPsi, 20, 30), 1e-4);
  EXPECT_NEAR(error(kPy, 20, 30).mean(), 0.0, 5.0 * 0.1 / std::sqrt(1000.0));
}

TEST_F(PaperMeasurements, GpsBigNoiseHasVarianceTwoPointTwo) {
  expect_variance(error(kPx, 6, 20), 2.2);
  expect_variance(error(kPy, 6, 20), 2.2);
  expect_variance(error(kPz, 6, 20), 0.01);  // the barometer is untouched
}

TEST_F(PaperMeasurements, BarometerAndCompassBigNoise) {
  expect_variance(error(kPz, 30, 40), 2.2);
  expect_variance(error(kPsi, 40, 50), 0.3);
}

TEST_F(PaperMeasurements, GpsDriftOffsetsAreOneAndTwoMetres) {
  const Moments x = error(kPx, 50, 60), y = error(kPy, 50, 60);
  const double standard_error = std::sqrt((0.01 + 0.1) / x.n);
  EXPECT_NEAR(x.mean(), 1.0, 5.0 * standard_error);
  EXPECT_NEAR(y.mean(), 2.0, 5.0 * standard_error);
  expect_variance(x, 0.11);  // nominal 0.01 plus xi's 0.1
  expect_variance(y, 0.11);
}

TEST_F(PaperMeasurements, BarometerDriftOffsetIsOneMetre) {
  const Moments z = error(kPz, 70, 90);
  EXPECT_NEAR(z.mean(), 1.0, 5.0 * std::sqrt(0.11 / z.n));
}

TEST_F(PaperMeasurements, LostReadingsHoldTheirLastValue) {
  const auto& steps = *steps_;
  // steps[k - 1] is step k.
  const double held_pz = steps[9999].y[kPz];  // k = 10000 (t = 100), the last fresh reading
  for (long k = 10001; k <= 13000; ++k) ASSERT_EQ(steps[k - 1].y[kPz], held_pz) << "k = " << k;
  EXPECT_NE(steps[13000].y[kPz], held_pz);  // k = 13001: the barometer is back
  const double held_px = steps[12999].y[kPx], held_py = steps[12999].y[kPy];
  for (long k = 13001; k <= 16000; ++k) {
    ASSERT_EQ(steps[k - 1].y[kPx], held_px) << "k = " << k;
    ASSERT_EQ(steps[k - 1].y[kPy], held_py) << "k = " << k;
  }
  // The truth keeps moving while the reading is frozen.
  EXPECT_NE(steps[15999].truth[kPx], steps[12999].truth[kPx]);
}

TEST(Sensors, RampDriftGrowsLinearlyFromZero) {
  Anomaly ramp;
  ramp.sensor = Sensor::barometer;
  ramp.kind = AnomalyKind::drift;
  ramp.start = 1.0;
  ramp.end = 2.0;
  ramp.rate = {0.5, 0.0};
  const std::vector<Anomaly> schedule = {ramp};
  SensorSuite sensors(Vector<kStateDim>::Zero(), schedule, 0.01);
  Random rng(1);
  const State x = State::Zero();
  EXPECT_EQ(sensors.measure(100, x, rng)[kPz], 0.0);                  // period (0.99, 1]: not yet
  EXPECT_NEAR(sensors.measure(101, x, rng)[kPz], 0.5 * 0.01, 1e-15);  // first period after onset
  EXPECT_NEAR(sensors.measure(150, x, rng)[kPz], 0.5 * 0.5, 1e-15);   // 0.5 s after onset
  EXPECT_NEAR(sensors.measure(200, x, rng)[kPz], 0.5 * 1.0, 1e-15);   // last period
  EXPECT_EQ(sensors.measure(201, x, rng)[kPz], 0.0);                  // over
}

}  // namespace
}  // namespace copterhealth::multicopter
