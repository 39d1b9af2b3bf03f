// Step costs: the quantiles of a hand-made distribution and the real-time margin, and a timer
// that adds the start/stop pairs of one step.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "copterhealth/core/step_time.hpp"

namespace copterhealth {
namespace {

TEST(StepTime, QuantilesAreNearestRankAndTheMarginIsThePeriodOverP999) {
  // 2000 steps: 1, 2, ..., 2000 us in shuffled order. Nearest rank: p50 = 1000, p99 = 1980,
  // p99.9 = 1998, max 2000; a 4 ms period over 1998 us gives a margin of 2.002.
  std::vector<double> times(2000);
  std::iota(times.begin(), times.end(), 1.0);
  std::swap(times[0], times[1999]);
  std::swap(times[17], times[1500]);
  const StepTimeSummary s = summarise_step_times(times, 0.004);
  EXPECT_EQ(s.steps, 2000);
  EXPECT_EQ(s.p50, 1000.0);
  EXPECT_EQ(s.p99, 1980.0);
  EXPECT_EQ(s.p999, 1998.0);
  EXPECT_EQ(s.max, 2000.0);
  EXPECT_DOUBLE_EQ(s.realtime_margin, 4000.0 / 1998.0);
  const StepTimeSummary none = summarise_step_times({}, 0.004);
  EXPECT_EQ(none.steps, 0);
  EXPECT_EQ(none.realtime_margin, 0.0);
}

TEST(StepTime, ATimerAddsThePairsOfAStepAndRecordsOnePerStep) {
  StepTimer timer;
  volatile double sink = 0.0;
  for (int k = 0; k < 3; ++k) {
    timer.start();
    for (int i = 0; i < 20000; ++i) sink = sink + std::sqrt(static_cast<double>(i));
    timer.stop();
    timer.start();  // a second piece of the same step
    timer.stop();
    timer.record();
  }
  ASSERT_EQ(timer.times_us().size(), 3u);
  for (double t : timer.times_us()) EXPECT_GE(t, 0.0);
  EXPECT_GT(timer.times_us()[0] + timer.times_us()[1] + timer.times_us()[2], 0.0);  // 60000 square roots
  EXPECT_EQ(timer.summary(0.01).steps, 3);
}

}  // namespace
}  // namespace copterhealth
