// The 10^6-step run: a 10 000 s flight (T = 0.01 s) with every anomaly kind (noise, drift,
// ramp, lost) on each sensor (GPS, barometer, compass), each five times, flown with each
// estimator in the loop (EKF, classic IMM, modified IMM). At every step: no NaN or infinity in
// the estimate or the health degree H, mode probabilities summing to 1 within 1e-9, every
// covariance (fused and per mode) symmetric and positive definite. A separate executable with
// the CTest label "long" (docs/robustness.md has its run time).
#include <chrono>
#include <cmath>
#include <iostream>
#include <sstream>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth {
namespace {

/// The paper scenario, 10 000 s long, its anomalies replaced by five rounds of all twelve
/// (sensor, kind) pairs, 100 s each with 50 s healthy in between.
std::string long_scenario_yaml() {
  std::ostringstream anomalies;
  anomalies << "[";
  double t = 50.0;
  const char* sensors[] = {"gps", "baro", "compass"};
  for (int round = 0; round < 5; ++round) {
    for (const std::string sensor : sensors) {
      const std::string offset = sensor == "gps" ? "[1, 2]" : sensor == "baro" ? "[1]" : "[0.3]";
      const std::string rate = sensor == "gps" ? "[0.01, 0.02]" : sensor == "baro" ? "[0.01]" : "[0.003]";
      const std::string variance = sensor == "compass" ? "0.3" : "2.2";
      const auto window = [&](const std::string& body) {
        anomalies << (t > 50.0 ? ", " : "") << "{sensor: " << sensor << ", start: " << t << ", end: " << t + 100
                  << ", " << body << "}";
        t += 150.0;
      };
      window("kind: noise, variance: " + variance);
      window("kind: drift, offset: " + offset + ", variance: 0.1");
      window("kind: drift, rate: " + rate + ", variance: 0.0");  // a ramp
      window("kind: lost");
    }
  }
  anomalies << "]";
  EXPECT_LE(t, 10000.0);
  return anomalies.str();
}

::testing::AssertionResult symmetric_positive_definite(const Eigen::MatrixXd& P) {
  if (!P.allFinite()) return ::testing::AssertionFailure() << "not finite";
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * P.cwiseAbs().maxCoeff())
    return ::testing::AssertionFailure() << "not symmetric";
  if (Eigen::LLT<Eigen::MatrixXd>(P).info() != Eigen::Success) return ::testing::AssertionFailure() << "not positive definite";
  return ::testing::AssertionSuccess();
}

/// Checks an IMM observer's filter; false when the observer is not one with this model.
template <class Model>
bool check_imm(const multicopter::Observer& observer, long k, long& failures) {
  const auto* imm = dynamic_cast<const multicopter::ImmObserver<Model>*>(&observer);
  if (imm == nullptr) return false;
  const auto& filter = imm->filter();
  const auto& mu = filter.mode_probabilities();
  bool ok = mu.allFinite() && (mu.array() >= 0.0).all() && std::abs(mu.sum() - 1.0) <= 1e-9;
  ok = ok && symmetric_positive_definite(filter.covariance());
  for (int j = 0; j < filter.mode_count() && ok; ++j)
    ok = filter.mode_mean(j).allFinite() && symmetric_positive_definite(filter.mode_covariance(j));
  if (!ok && ++failures <= 5) ADD_FAILURE() << observer.name() << ": invariant broken at step " << k;
  return true;
}

TEST(LongRun, MillionStepsWithEveryAnomalyKindKeepEveryEstimatorValid) {
  const std::vector<multicopter::ScenarioOverride> overrides = {{"duration", "10000"}, {"anomalies", long_scenario_yaml()}};
  const multicopter::Scenario scenario = io::parse_scenario(io::builtin_scenario_text("paper"), "paper", overrides);
  ASSERT_EQ(std::lround(scenario.duration / scenario.T), 1'000'000);
  ASSERT_EQ(scenario.anomalies.size(), 60u);
  for (const std::string name : {"ekf", "classic_imm", "modified_imm"}) {
    const auto started = std::chrono::steady_clock::now();
    auto observer = multicopter::make_observer(name, scenario);
    evaluation::FlightEvaluator evaluator(scenario, true);
    multicopter::EstimateSnapshot estimate;
    long steps = 0, failures = 0;
    double worst_sum_error = 0.0;
    multicopter::simulate(scenario, scenario.seed, *observer,
                          [&](const multicopter::StepRecord& step, const multicopter::Observer& in_loop) {
                            ++steps;
                            in_loop.snapshot(estimate);
                            const auto health = evaluator.add(step, estimate);
                            bool ok = estimate.mean.allFinite() && estimate.covariance.allFinite() &&
                                      std::isfinite(health.H) && health.H >= 0.0 && health.H <= 1.0;
                            if (estimate.statuses) {
                              ok = ok && estimate.statuses->probabilities.allFinite();
                              worst_sum_error = std::max(worst_sum_error, std::abs(estimate.statuses->probabilities.sum() - 1.0));
                            }
                            if (!check_imm<multicopter::StuckAwareShsModel>(in_loop, step.k, failures) &&
                                !check_imm<multicopter::ShsModel>(in_loop, step.k, failures)) {
                              const auto* ekf = dynamic_cast<const multicopter::EkfObserver*>(&in_loop);
                              ok = ok && ekf != nullptr && symmetric_positive_definite(ekf->filter().covariance());
                            }
                            if (!ok && ++failures <= 5) ADD_FAILURE() << name << ": bad output at step " << step.k;
                          });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    std::cout << "[          ] " << name << ": " << steps << " steps in " << seconds << " s, "
              << "largest |sum of status probabilities - 1| " << worst_sum_error << "\n";
    EXPECT_EQ(steps, 1'000'000);
    EXPECT_EQ(failures, 0) << name;
    EXPECT_LE(worst_sum_error, 1e-9) << name;
  }
}

}  // namespace
}  // namespace copterhealth
