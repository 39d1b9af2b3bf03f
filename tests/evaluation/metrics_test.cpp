// The metrics on hand-made flights whose right answers are counted by hand.
#include "copterhealth/evaluation/metrics.hpp"

#include <gtest/gtest.h>

namespace copterhealth::evaluation {
namespace {

// Two intervals at T = 0.1 s: healthy over (0, 1] (10 steps), GPS anomaly (status 2) over (1, 2].
std::vector<Interval> two_intervals() { return {{0.0, 1.0, 1, "none"}, {1.0, 2.0, 2, "gps_noise"}}; }

StepOutcome step(int k, int status_true, int recognised, double H, bool event) {
  StepOutcome s;
  s.t = 0.1 * k;
  s.status_true = status_true;
  s.status_recognised = recognised;
  s.position_true = Vector3(0, 0, -5);
  s.position_estimate = Vector3(0.1 * (k % 2), 0, -5);  // error 0.1 m on odd steps
  s.H = H;
  s.H_threshold = event ? 1.0 : 0.0;
  s.healthy_event = event;
  return s;
}

TEST(Metrics, CountsAccuracyConfusionFalseAlarmsAndDelay) {
  MetricsAccumulator metrics(two_intervals(), 4, 0.1, /*hold=*/0.3);
  // Healthy: steps 1..10; recognised healthy except a false GPS alarm at 4 and none at 5.
  for (int k = 1; k <= 10; ++k) metrics.add(step(k, 1, k == 4 ? 2 : (k == 5 ? 0 : 1), 1.0, true));
  // GPS anomaly: steps 11..20; recognised: 1 1 2 2 1 2 2 2 2 2 -> the first run that holds
  // 3 steps starts at step 16 (t = 1.6), so the delay is 0.6 s.
  const int recognised[10] = {1, 1, 2, 2, 1, 2, 2, 2, 2, 2};
  for (int k = 11; k <= 20; ++k) metrics.add(step(k, 2, recognised[k - 11], 0.25, false));
  const FlightMetrics m = metrics.finish();
  EXPECT_EQ(m.steps, 20);
  ASSERT_TRUE(m.has_modes);
  EXPECT_DOUBLE_EQ(*m.identification_accuracy, (8.0 + 7.0) / 20.0);
  EXPECT_DOUBLE_EQ(*m.identification_accuracy_per_interval[0], 0.8);
  EXPECT_DOUBLE_EQ(*m.identification_accuracy_per_interval[1], 0.7);
  EXPECT_EQ(m.confusion[0], (std::vector<long>{1, 8, 1, 0, 0}));
  EXPECT_EQ(m.confusion[1], (std::vector<long>{0, 3, 7, 0, 0}));
  EXPECT_DOUBLE_EQ(*m.false_alarm_rate, 0.1);
  EXPECT_DOUBLE_EQ(*m.no_mode_share, 0.05);
  ASSERT_EQ(m.detection_delays.size(), 1u);
  EXPECT_EQ(m.detection_delays[0].label, "gps_noise");
  ASSERT_TRUE(m.detection_delays[0].delay.has_value());
  EXPECT_NEAR(*m.detection_delays[0].delay, 0.6, 1e-12);
  // Error 0.1 m on half the steps: RMSE = sqrt(0.01 / 2).
  EXPECT_NEAR(m.position_rmse, std::sqrt(0.005), 1e-15);
  // Brier: (1 - 1)^2 on healthy steps, (0.25 - 0)^2 on the others; the 0/1 rule is perfect here.
  EXPECT_DOUBLE_EQ(m.brier, 0.0625 / 2.0);
  EXPECT_DOUBLE_EQ(m.brier_threshold, 0.0);
  EXPECT_DOUBLE_EQ(m.mean_H_per_interval[1], 0.25);
  // Reliability: H = 1 falls in the last bin, H = 0.25 in bin 2.
  EXPECT_EQ(m.reliability[9].count, 10);
  EXPECT_DOUBLE_EQ(*m.reliability[9].observed, 1.0);
  EXPECT_EQ(m.reliability[2].count, 10);
  EXPECT_DOUBLE_EQ(*m.reliability[2].observed, 0.0);
  EXPECT_FALSE(m.reliability[5].mean_H.has_value());
}

TEST(Metrics, NeverHeldMeansNoDelay) {
  MetricsAccumulator metrics(two_intervals(), 4, 0.1, 0.3);
  for (int k = 1; k <= 10; ++k) metrics.add(step(k, 1, 1, 1.0, true));
  for (int k = 11; k <= 20; ++k) metrics.add(step(k, 2, k % 3 == 0 ? 1 : 2, 1.0, true));  // runs of 2
  EXPECT_FALSE(metrics.finish().detection_delays[0].delay.has_value());
}

TEST(Metrics, EstimatorWithoutModesHasNoModeMetrics) {
  MetricsAccumulator metrics(two_intervals(), 4, 0.1);
  for (int k = 1; k <= 20; ++k) {
    StepOutcome s = step(k, k <= 10 ? 1 : 2, 0, 0.5, true);
    s.status_recognised.reset();
    metrics.add(s);
  }
  const FlightMetrics m = metrics.finish();
  EXPECT_FALSE(m.has_modes);
  EXPECT_FALSE(m.identification_accuracy.has_value());
  EXPECT_TRUE(m.detection_delays.empty());
  EXPECT_DOUBLE_EQ(m.brier, 0.25);
}

}  // namespace
}  // namespace copterhealth::evaluation

namespace copterhealth::evaluation {
namespace {

TEST(ForecastScore, ScoresEachForecastAgainstWhetherTheTruthStayedInsideOverItsHorizon) {
  const std::vector<double> horizons = {0.02, 0.04};
  const std::vector<long> steps = {2, 4};
  ForecastScore score(horizons, steps);
  health::Forecast at1;
  at1.count = 2;
  at1.H = {0.9, 0.6};
  health::Forecast at3;
  at3.count = 2;
  at3.H = {0.2, 0.1};
  // Steps 1..8, the truth outside at step 4 only. The forecast of step 1 covers steps 2-3 (inside:
  // event 1) and 2-5 (event 0); that of step 3 covers 4-5 (event 0) and 4-7 (event 0). A forecast
  // made at step 6 is not scored: its 4-step horizon ends after the flight, its 2-step one at 8.
  health::Forecast at6 = at3;
  for (long k = 1; k <= 8; ++k) {
    const health::Forecast* made = k == 1 ? &at1 : k == 3 ? &at3 : k == 6 ? &at6 : nullptr;
    score.add(/*inside=*/k != 4, made, /*H=*/0.5, /*H_threshold=*/1.0);
  }
  const auto metrics = score.finish();
  ASSERT_EQ(metrics.size(), 2u);
  EXPECT_EQ(metrics[0].forecasts, 3);  // steps 1, 3 and 6 (its 2-step horizon ends at 8)
  EXPECT_NEAR(metrics[0].event_rate, 2.0 / 3.0, 1e-15);  // 1: inside 2-3; 3: out at 4; 6: inside 7-8
  EXPECT_NEAR(metrics[0].brier, ((0.9 - 1) * (0.9 - 1) + 0.2 * 0.2 + (0.2 - 1) * (0.2 - 1)) / 3, 1e-15);
  EXPECT_NEAR(metrics[0].brier_current_H, 0.25, 1e-15);
  EXPECT_NEAR(metrics[0].brier_threshold, 1.0 / 3.0, 1e-15);
  EXPECT_EQ(metrics[1].forecasts, 2);
  EXPECT_DOUBLE_EQ(metrics[1].event_rate, 0.0);
  EXPECT_NEAR(metrics[1].brier, (0.6 * 0.6 + 0.1 * 0.1) / 2, 1e-15);
  EXPECT_DOUBLE_EQ(metrics[1].brier_threshold, 1.0);
  EXPECT_EQ(metrics[1].reliability[6].count, 1);  // H_N = 0.6 in [0.6, 0.7)
  EXPECT_DOUBLE_EQ(*metrics[1].reliability[6].observed, 0.0);
}

}  // namespace
}  // namespace copterhealth::evaluation
