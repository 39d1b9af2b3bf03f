// The predicted health H_N (health_prediction.hpp) against a brute-force Monte Carlo of the same
// closed loop from frozen estimates: the truth drawn from the estimate, then the simulator's own
// pieces (controller, plant, sensors) with the real filter in the loop, its gain updated at every
// step, where the predictor holds the gain fixed.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include <Eigen/Cholesky>

#include "copterhealth/core/random.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/controller.hpp"
#include "copterhealth/multicopter/dynamics.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/health_prediction.hpp"
#include "copterhealth/evaluation/estimators.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::multicopter {
namespace {

/// A hover of `settle` seconds with `estimator` in the loop; the observer is left in its state at
/// the end, at step k = settle / T.
struct Frozen {
  std::unique_ptr<Observer> observer;
  long k = 0;
  Measurement last_reading = Measurement::Zero();
};

Frozen settle(const Scenario& scenario, const std::string& estimator, double settle_time) {
  Scenario settling = scenario;
  settling.duration = settle_time;
  Frozen frozen{evaluation::observer_for(estimator, settling, "estimator"), 0, {}};
  simulate(settling, 7, *frozen.observer, [&](const StepRecord& step, const Observer&) {
    frozen.k = step.k;
    frozen.last_reading = step.y;
  });
  return frozen;
}

/// P(truth inside at every step k+1..k+N) for each horizon, by flying `runs` loops of the
/// scenario from step k: truth ~ N(x_j, P_j) of a mode drawn by its weight, the observer as frozen.
template <class FrozenObserver>
std::vector<double> brute_force(const Scenario& scenario, const Frozen& frozen, long runs,
                                const std::vector<long>& horizons) {
  ModeEstimates modes;
  EXPECT_TRUE(frozen.observer->mode_estimates(modes));
  std::vector<long> inside(horizons.size(), 0);
  Random random(2024);
  const Vector<kStateDim> process_std = scenario.process_std.variances().cwiseSqrt();
  for (long run = 0; run < runs; ++run) {
    double pick = random.uniform();
    int j = 0;
    while (j + 1 < modes.count && pick >= modes.modes[j].weight) pick -= modes.modes[j++].weight;
    const Eigen::LLT<StateCovariance> llt(modes.modes[j].covariance);
    State z;
    for (int i = 0; i < kStateDim; ++i) z[i] = random.normal();
    State truth = modes.modes[j].mean + llt.matrixL() * z;
    FrozenObserver copy = dynamic_cast<const FrozenObserver&>(*frozen.observer);
    SensorSuite sensors(scenario.measurement_std.variances(), scenario.anomalies, scenario.T);
    State estimate = modes.fused;
    long exit = -1;
    for (long i = 1; i <= horizons.back() && exit < 0; ++i) {
      const long k = frozen.k + i;
      const MissionPoint& target = scenario.mission_at(scenario.time_of_step(k - 1));
      const Input u = control(scenario.vehicle, scenario.controller, estimate, {target.position, target.psi});
      State w;
      for (int r = 0; r < kStateDim; ++r) w[r] = process_std[r] * random.normal();
      truth = euler_step(scenario.vehicle, scenario.T, truth, u) + w;
      const Measurement y = sensors.measure(k, truth, random);
      estimate = copy.step({u, y, truth});
      if (!scenario.health.set.contains(position(truth), scenario.mission_at(scenario.time_of_step(k)).position))
        exit = i;
    }
    for (std::size_t h = 0; h < horizons.size(); ++h) inside[h] += exit < 0 || exit > horizons[h];
  }
  std::vector<double> probability;
  for (long count : inside) probability.push_back(static_cast<double>(count) / static_cast<double>(runs));
  return probability;
}

/// The predictor's H_N and the brute force's for `estimator` frozen after `settle_time` of
/// `scenario`, each with `samples` trajectories; they must agree within the Monte Carlo error of
/// both (4 sigma) plus kMethodError: the predictor holds each mode's gain and the mode itself over
/// the horizon, and flies each mode's trajectories apart, where the IMM mixes its modes at every
/// step. With 4000 trajectories each the difference at 5 s is +0.016 (EKF, healthy) and -0.040 (IMM,
/// stuck GPS), at 1 s +0.002 and -0.012 (docs/health-prediction.md).
template <class FrozenObserver>
void expect_agreement(const Scenario& scenario, const std::string& estimator, double settle_time, long samples) {
  constexpr double kMethodError = 0.05;
  const Frozen frozen = settle(scenario, estimator, settle_time);
  Scenario predicting = scenario;
  predicting.health.forecast.particles = static_cast<int>(samples);
  const HealthPredictor predictor(predicting);
  ModeEstimates modes;
  ASSERT_TRUE(frozen.observer->mode_estimates(modes));
  const health::Forecast forecast = predictor.predict(frozen.k, modes, frozen.last_reading, 99);
  const std::vector<double> reference =
      brute_force<FrozenObserver>(scenario, frozen, samples, predictor.horizon_steps());
  ASSERT_EQ(forecast.count, 2);
  for (int h = 0; h < forecast.count; ++h) {
    const double p = reference[h];
    const double sigma = std::sqrt(std::max(p * (1 - p), 0.01) * 2.0 / static_cast<double>(samples));
    EXPECT_NEAR(forecast.H[h], p, 4 * sigma + kMethodError) << "horizon " << predicting.health.forecast.horizons[h];
  }
}

TEST(HealthPrediction, AgreesWithTheLoopOfAFrozenEkfInAHealthyHover) {
  // eps = 0.15 m: the hover leaves the set within 5 s about one time in four.
  const Scenario scenario = io::load_scenario("marginal", {{"anomalies", "[]"}, {"health.eps", "0.15"}});
  expect_agreement<EkfObserver>(scenario, "ekf", 5.0, 4000);
}

TEST(HealthPrediction, AgreesWithTheLoopOfAFrozenImmThatDeadReckonsWithAStuckGps) {
  // The GPS repeats its last reading (kind lost) from t = 0; after 3 s the IMM's stuck GPS mode
  // holds it and dead-reckons the horizontal position, so exits become likely within 5 s.
  const Scenario scenario = io::load_scenario(
      "marginal", {{"anomalies", "[{sensor: gps, kind: lost, start: 0, end: 100}]"}, {"health.eps", "0.15"}});
  expect_agreement<ImmObserver<StuckAwareShsModel>>(scenario, "modified_imm", 3.0, 2000);
}

TEST(HealthPrediction, AOneStepWindowIsTheHealthDegreeOfTheEstimate) {
  // P(inside at step k | data up to k) is H(k) of eq. (13)-(14), which the health degree computes
  // by quadrature to 1e-9: the window forecast samples it.
  const Scenario scenario = io::load_scenario(
      "marginal", {{"anomalies", "[{sensor: gps, kind: lost, start: 0, end: 100}]"}, {"health.eps", "0.1"}});
  const Frozen frozen = settle(scenario, "modified_imm", 3.0);
  Scenario predicting = scenario;
  const long samples = 20000;
  predicting.health.forecast.particles = static_cast<int>(samples);
  const HealthPredictor predictor(predicting);
  ModeEstimates modes;
  ASSERT_TRUE(frozen.observer->mode_estimates(modes));
  EstimateSnapshot snapshot;
  frozen.observer->snapshot(snapshot);
  const double H = scenario.health.set.probability(snapshot.position_mixture.view(), scenario.mission.front().position);
  ASSERT_GT(H, 0.2);
  ASSERT_LT(H, 0.8);
  const double window = predictor.predict_window(frozen.k, 1, modes, frozen.last_reading, 5);
  EXPECT_NEAR(window, H, 4 * std::sqrt(H * (1 - H) / samples));
  // A longer window can only be harder to stay inside over.
  EXPECT_LE(predictor.predict_window(frozen.k, 100, modes, frozen.last_reading, 5), window);
}

}  // namespace
}  // namespace copterhealth::multicopter
