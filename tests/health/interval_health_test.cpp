// Interval health degree (eq. 15 with its off-by-one corrected) on hand-computed cases.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "copterhealth/health/interval_health.hpp"

namespace copterhealth::health {
namespace {

TEST(IntervalHealth, IsTheMeanOverTheWindowsSamplesNotThePaperMisprint) {
  // Three samples in one window: the mean is (1 + 0.5 + 0) / 3 = 0.5; eq. (15) as printed,
  // sum / (k2 - k1) = 1.5 / 2 = 0.75, would not even be a probability for H = 1 throughout.
  const std::vector<HealthSample> samples = {{0.0, 1.0}, {1.0, 0.5}, {2.0, 0.0}};
  const std::vector<IntervalHealth> windows = interval_health(samples, 5.0);
  ASSERT_EQ(windows.size(), 1u);
  EXPECT_DOUBLE_EQ(windows[0].health, 0.5);
  EXPECT_EQ(windows[0].samples, 3u);
  const std::vector<IntervalHealth> healthy = interval_health(std::vector<HealthSample>{{0.0, 1.0}, {0.1, 1.0}});
  EXPECT_EQ(healthy[0].health, 1.0);
}

TEST(IntervalHealth, WindowsAreClosedOnTheLeftAndTileFromTheFirstSample) {
  // T = 1 s from t = 10: windows [10, 15), [15, 20), [20, 25); t = 15 starts the second.
  std::vector<HealthSample> samples;
  for (int k = 0; k <= 12; ++k) samples.push_back({10.0 + k, k < 5 ? 1.0 : (k < 10 ? 0.4 : 0.0)});
  const std::vector<IntervalHealth> windows = interval_health(samples, 5.0);
  ASSERT_EQ(windows.size(), 3u);
  EXPECT_EQ(windows[0].t_start, 10.0);
  EXPECT_EQ(windows[0].t_end, 15.0);
  EXPECT_EQ(windows[0].samples, 5u);  // t = 10..14
  EXPECT_DOUBLE_EQ(windows[0].health, 1.0);
  EXPECT_EQ(windows[1].samples, 5u);  // t = 15..19
  EXPECT_DOUBLE_EQ(windows[1].health, 0.4);
  // The last window is partial: t = 20, 21, 22 of [20, 25), reported with its full extent.
  EXPECT_EQ(windows[2].t_start, 20.0);
  EXPECT_EQ(windows[2].t_end, 25.0);
  EXPECT_EQ(windows[2].samples, 3u);
  EXPECT_DOUBLE_EQ(windows[2].health, 0.0);
}

TEST(IntervalHealth, EmptyWindowsAreSkippedAndBoundariesDoNotDrift) {
  // A gap of more than one window, and 10 000 steps of 0.01 s: boundaries come from the
  // origin (t_first + n L), so sample 500 (t = 5.00...) is the first of window 1.
  const std::vector<IntervalHealth> gap = interval_health(std::vector<HealthSample>{{0.0, 0.2}, {12.0, 0.6}}, 5.0);
  ASSERT_EQ(gap.size(), 2u);
  EXPECT_EQ(gap[1].t_start, 10.0);
  EXPECT_EQ(gap[1].health, 0.6);

  std::vector<HealthSample> samples;
  for (int k = 0; k < 10000; ++k) samples.push_back({k * 0.01, (k / 500) % 2 == 0 ? 1.0 : 0.0});
  const std::vector<IntervalHealth> windows = interval_health(samples, 5.0);
  ASSERT_EQ(windows.size(), 20u);
  for (std::size_t n = 0; n < windows.size(); ++n) {
    EXPECT_EQ(windows[n].samples, 500u) << n;
    EXPECT_DOUBLE_EQ(windows[n].health, n % 2 == 0 ? 1.0 : 0.0) << n;
  }
}

TEST(IntervalHealth, AccumulatorEmitsAWindowWhenTheNextOneStarts) {
  IntervalHealthAccumulator accumulator(2.0);
  EXPECT_FALSE(accumulator.add(0.0, 0.9).has_value());
  EXPECT_FALSE(accumulator.add(1.5, 0.7).has_value());
  const std::optional<IntervalHealth> first = accumulator.add(2.0, 0.1);  // closes [0, 2)
  ASSERT_TRUE(first.has_value());
  EXPECT_DOUBLE_EQ(first->health, 0.8);
  EXPECT_EQ(first->t_end, 2.0);
  const std::optional<IntervalHealth> last = accumulator.finish();
  ASSERT_TRUE(last.has_value());
  EXPECT_DOUBLE_EQ(last->health, 0.1);
  EXPECT_FALSE(accumulator.finish().has_value());
  // After finish() the accumulator starts afresh, with a new origin.
  EXPECT_FALSE(accumulator.add(100.0, 0.5).has_value());
  EXPECT_EQ(accumulator.finish()->t_start, 100.0);
}

TEST(IntervalHealth, RefusesBadInput) {
  EXPECT_THROW(IntervalHealthAccumulator(0.0), std::invalid_argument);
  EXPECT_THROW(IntervalHealthAccumulator(std::nan("")), std::invalid_argument);
  IntervalHealthAccumulator accumulator;
  EXPECT_EQ(accumulator.window_length(), 5.0);
  accumulator.add(1.0, 0.5);
  EXPECT_THROW(accumulator.add(0.5, 0.5), std::invalid_argument);  // time going back
  EXPECT_THROW(accumulator.add(2.0, 1.5), std::invalid_argument);
  EXPECT_THROW(accumulator.add(2.0, std::nan("")), std::invalid_argument);
  EXPECT_TRUE(interval_health(std::vector<HealthSample>{}).empty());
}

}  // namespace
}  // namespace copterhealth::health
