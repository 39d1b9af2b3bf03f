// Monte Carlo campaigns (evaluation/campaign.hpp):
//  - sweeps parse and expand to their Cartesian product;
//  - the aggregate's mean, standard deviation and 95% Student-t interval against hand values;
//  - the results do not depend on the number of threads, a slice [first, end) of the flights
//    (what an MPI rank flies) equals that slice of the whole campaign, and run i of estimator e
//    is exactly the standalone flight of e with seed derive_seed(S, i).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "copterhealth/core/random.hpp"
#include "copterhealth/evaluation/campaign.hpp"
#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/scenario_file.hpp"

namespace copterhealth::evaluation {
namespace {

TEST(Campaign, SweepsParseAndExpandToTheirCartesianProduct) {
  const Sweep eps = parse_sweep("health.eps=0.2,0.3");
  EXPECT_EQ(eps.key, "health.eps");
  EXPECT_EQ(eps.values, (std::vector<std::string>{"0.2", "0.3"}));
  const Sweep lists = parse_sweep("mission.0.position=[1, 2, -5],[3, 4, -5]");
  EXPECT_EQ(lists.values, (std::vector<std::string>{"[1, 2, -5]", "[3, 4, -5]"}));

  CampaignSpec spec;
  spec.sweeps = {eps, parse_sweep("estimator.policy=drop,inflate,discard")};
  spec.estimators = {"ekf", "modified_imm"};
  spec.runs = 5;
  const auto points = sweep_points(spec);
  ASSERT_EQ(points.size(), 6u);
  std::set<std::string> labels;
  for (const auto& point : points) labels.insert(point.label());
  EXPECT_EQ(labels.size(), 6u);  // every combination once
  EXPECT_TRUE(labels.count("health.eps=0.3 estimator.policy=inflate")) << *labels.begin();
  EXPECT_EQ(campaign_size(spec), 6u * 5u * 2u);
  EXPECT_EQ(sweep_points(CampaignSpec{}).front().label(), "base");
}

TEST(Campaign, AggregateMatchesHandComputedMeanStdAndStudentInterval) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // 1, 2, 3, 4 (the NaN is "no value", e.g. no onset detected): mean 2.5, sample variance
  // 5/3, t(0.975, 3 dof) = 3.182446305284263, half width t s / sqrt(4).
  const Aggregate a = aggregate({1.0, nan, 2.0, 3.0, 4.0});
  EXPECT_EQ(a.count, 4);
  EXPECT_DOUBLE_EQ(a.mean, 2.5);
  EXPECT_NEAR(a.std, std::sqrt(5.0 / 3.0), 1e-15);
  const double half_width = 3.182446305284263 * std::sqrt(5.0 / 3.0) / 2.0;
  EXPECT_NEAR(a.ci_low, 2.5 - half_width, 1e-12);
  EXPECT_NEAR(a.ci_high, 2.5 + half_width, 1e-12);
  const Aggregate one = aggregate({7.0});
  EXPECT_EQ(one.count, 1);
  EXPECT_EQ(one.std, 0.0);
  EXPECT_EQ(one.ci_low, 7.0);
  EXPECT_TRUE(std::isnan(aggregate({nan}).mean));
}

TEST(Campaign, IntervalsOfBoundedMetricsStayInTheirRange) {
  // Brier scores of two runs, one of them 0: Student's interval reaches far below 0; the
  // intersection with [0, 1] keeps its upper end. Shares near 1 likewise stay below 1.
  const std::size_t brier = 6, accuracy = 1, rmse = 0;
  ASSERT_EQ(run_metric_names()[brier], "brier");
  ASSERT_EQ(run_metric_names()[accuracy], "identification_accuracy");
  ASSERT_EQ(run_metric_names()[rmse], "position_rmse");
  const Aggregate unbounded = aggregate({0.0, 0.01});
  const Aggregate bounded = aggregate({0.0, 0.01}, run_metric_range(brier));
  EXPECT_LT(unbounded.ci_low, 0.0);
  EXPECT_EQ(bounded.ci_low, 0.0);
  EXPECT_EQ(bounded.ci_high, unbounded.ci_high);
  EXPECT_EQ(bounded.mean, unbounded.mean);
  const Aggregate near_one = aggregate({1.0, 0.99, 0.995}, run_metric_range(accuracy));
  EXPECT_EQ(near_one.ci_high, 1.0);
  EXPECT_GT(near_one.ci_low, 0.95);
  EXPECT_EQ(run_metric_range(rmse).highest, HUGE_VAL);
  EXPECT_EQ(aggregate({0.1, 5.0}, run_metric_range(rmse)).ci_low, 0.0);
  // Every metric is >= 0 but the differences of two Brier scores, which lie in [-1, 1].
  for (std::size_t m = 0; m < run_metric_names().size(); ++m) {
    const bool difference = run_metric_names()[m].find("_gain") != std::string::npos;
    EXPECT_EQ(run_metric_range(m).lowest, difference ? -1.0 : 0.0) << run_metric_names()[m];
    EXPECT_EQ(run_metric_range(m).highest == 1.0, difference || run_metric_range(m).highest != HUGE_VAL);
  }
}

CampaignSpec short_campaign() {
  CampaignSpec spec;
  spec.make_scenario = [](const std::vector<multicopter::ScenarioOverride>& overrides) {
    return io::load_scenario("paper", overrides);
  };
  spec.overrides = {{"duration", "12"}};  // healthy, then the GPS noise of Table 5 from 6 s
  spec.sweeps = {parse_sweep("health.eps=0.2,0.3")};
  spec.estimators = {"ekf", "modified_imm"};
  spec.runs = 3;
  spec.seed = 11;
  return spec;
}

/// Every metric but the wall-clock one, NaN equal to NaN.
void expect_same_metrics(const RunMetrics& a, const RunMetrics& b) {
  const auto& names = run_metric_names();
  for (std::size_t m = 0; m < names.size(); ++m) {
    if (names[m] == "time_per_cycle_us") continue;
    const double x = run_metric(a, m), y = run_metric(b, m);
    if (std::isnan(x) && std::isnan(y)) continue;
    EXPECT_EQ(x, y) << names[m];
  }
}

TEST(Campaign, ResultsDoNotDependOnThreadsOrOnHowTheFlightsAreSplit) {
  const CampaignSpec spec = short_campaign();
  const std::size_t total = campaign_size(spec);
  ASSERT_EQ(total, 12u);
  std::size_t reported = 0;
  const auto one_thread = run_campaign(spec, 0, total, 1, [&](std::size_t done) {
    EXPECT_EQ(done, reported + 1);  // in order, one at a time
    reported = done;
  });
  EXPECT_EQ(reported, total);
  const auto two_threads = run_campaign(spec, 0, total, 2);
  const auto second_half = run_campaign(spec, 5, total, 2);  // a rank's share
  ASSERT_EQ(one_thread.size(), total);
  ASSERT_EQ(two_threads.size(), total);
  ASSERT_EQ(second_half.size(), total - 5);
  std::set<std::uint64_t> seeds;
  for (std::size_t i = 0; i < total; ++i) {
    SCOPED_TRACE("flight " + std::to_string(i));
    EXPECT_EQ(one_thread[i].seed, two_threads[i].seed);
    EXPECT_EQ(one_thread[i].estimator, two_threads[i].estimator);
    expect_same_metrics(one_thread[i].metrics, two_threads[i].metrics);
    if (i >= 5) expect_same_metrics(one_thread[i].metrics, second_half[i - 5].metrics);
    seeds.insert(one_thread[i].seed);
  }
  // Common random numbers: one seed per run index, shared by the estimators and the points.
  EXPECT_EQ(seeds.size(), static_cast<std::size_t>(spec.runs));
  EXPECT_NE(one_thread[0].metrics.position_rmse, one_thread[2].metrics.position_rmse);  // runs differ
}

TEST(Campaign, RunIIsTheStandaloneFlightWithTheDerivedSeed) {
  const CampaignSpec spec = short_campaign();
  const std::size_t index = 2 * 3 * 2 - 1;  // last flight: point eps=0.3, run 2, modified_imm
  const RunResult flight = run_campaign(spec, index, index + 1, 1).front();
  EXPECT_EQ(flight.point, 1u);
  EXPECT_EQ(flight.run, 2);
  EXPECT_EQ(flight.estimator, "modified_imm");
  EXPECT_EQ(flight.seed, Random::derive_seed(11, 2));
  const auto scenario = io::load_scenario("paper", {{"duration", "12"}, {"health.eps", "0.3"}});
  const EstimatorFlight alone = fly_and_evaluate(scenario, Random::derive_seed(11, 2), "modified_imm");
  ASSERT_TRUE(alone.metrics.has_value());
  expect_same_metrics(flight.metrics, run_metrics(alone));
  EXPECT_GT(flight.metrics.identification_accuracy, 0.9);  // a real IMM flight, not an empty record
}

}  // namespace
}  // namespace copterhealth::evaluation
