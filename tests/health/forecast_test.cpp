// First passage counts and particle allocation of the predicted health (health/forecast.hpp),
// by hand.
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "copterhealth/health/forecast.hpp"

namespace copterhealth::health {
namespace {

TEST(AllocateParticles, GivesEachModeItsShareAndAllParticlesOut) {
  EXPECT_EQ(allocate_particles(std::vector<double>{0.5, 0.3, 0.2}, 10), (std::vector<int>{5, 3, 2}));
  // Weights need not sum to one; a weight below half a particle's share may get none.
  EXPECT_EQ(allocate_particles(std::vector<double>{2.0, 0.01, 2.0}, 4), (std::vector<int>{2, 0, 2}));
  const std::vector<double> weights = {0.97, 0.01, 0.01, 0.005, 0.005};
  const auto counts = allocate_particles(weights, 64);
  EXPECT_EQ(std::accumulate(counts.begin(), counts.end(), 0), 64);
  for (std::size_t j = 0; j < weights.size(); ++j) EXPECT_LE(std::abs(counts[j] - weights[j] * 64), 1.0) << j;
  EXPECT_THROW(allocate_particles(std::vector<double>{0.0, 0.0}, 4), std::invalid_argument);
  EXPECT_THROW(allocate_particles(std::vector<double>{-0.1, 1.1}, 4), std::invalid_argument);
}

TEST(FirstPassageCount, WeighsEachModesSurvivingShareByTheModesWeight) {
  const std::vector<long> horizons = {2, 5};
  FirstPassageCount count(horizons);
  count.begin(0.75);
  for (long exit : {FirstPassageCount::kNever, 3L, 10L, 1L}) count.add(exit);
  count.begin(0.2);  // a mode without trajectories does not count
  count.begin(0.25);
  count.add(FirstPassageCount::kNever);
  count.add(6);
  const Forecast forecast = count.finish();
  ASSERT_EQ(forecast.count, 2);
  // After 2 steps 3 of 4 are inside in the first mode, 2 of 2 in the second: 0.75 * 3/4 + 0.25 * 1.
  EXPECT_DOUBLE_EQ(forecast.H[0], 0.8125);
  // After 5 steps: 0.75 * 2/4 + 0.25 * 2/2 (an exit at step 6 is past the horizon).
  EXPECT_DOUBLE_EQ(forecast.H[1], 0.625);
}

TEST(ForecastSettings, NamesWhatIsWrong) {
  ForecastSettings settings;
  EXPECT_FALSE(settings.problem());
  EXPECT_EQ(settings.horizon_steps(0.01), (std::vector<long>{100, 500}));
  EXPECT_EQ(settings.interval_steps(0.01), 100);
  settings.horizons = {5.0, 1.0};
  EXPECT_NE(settings.problem()->find("increase"), std::string::npos);
  settings.horizons = {0.0};
  EXPECT_NE(settings.problem()->find("positive"), std::string::npos);
  settings.horizons = {0.001, 0.002};  // valid, but one step of 10 ms apart they are the same
  EXPECT_FALSE(settings.problem());
  EXPECT_NE(settings.problem(0.01)->find("apart"), std::string::npos);
  settings.horizons = {};
  EXPECT_FALSE(settings.problem());
  EXPECT_FALSE(settings.enabled());
  settings.particles = 0;
  EXPECT_NE(settings.problem()->find("particles"), std::string::npos);
}

}  // namespace
}  // namespace copterhealth::health
