// The log model's prediction (tracking_prediction.hpp) against an independent Euler-Maruyama
// integration of the autopilot's position loop, dt = 1 ms, checked at the same 0.1 s instants.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Cholesky>

#include "copterhealth/core/random.hpp"
#include "copterhealth/multicopter/tracking_prediction.hpp"

namespace copterhealth::multicopter {
namespace {

struct Loop {
  PositionLoopGains gains;
  double hold_std = 0.25;
  /// The disturbance's spectral density on an axis with these gains (q = 2 K_v^2 K_p sigma^2).
  double q(double kp, double kv) const { return 2.0 * kv * kv * kp * hold_std * hold_std; }
};

/// One path of d' = v, v' = K_v (-K_p d - v) + w per axis, by Euler-Maruyama with step dt, from
/// `start` (p - centre, v); the first 0.1 s instant (1..) at which ||d|| > eps, or -1.
long euler_maruyama_exit(const Loop& loop, const Vector<6>& start, double eps, long checks, Random& random) {
  constexpr double dt = 1e-3;
  constexpr int per_check = 100;
  std::array<double, 3> d{}, v{};
  for (int a = 0; a < 3; ++a) d[a] = start[a], v[a] = start[3 + a];
  for (long c = 1; c <= checks; ++c) {
    for (int s = 0; s < per_check; ++s)
      for (int a = 0; a < 3; ++a) {
        const double kp = a < 2 ? loop.gains.xy_p : loop.gains.z_p, kv = a < 2 ? loop.gains.xy_vel_p : loop.gains.z_vel_p;
        const double acceleration = kv * (-kp * d[a] - v[a]);
        d[a] += v[a] * dt;
        v[a] += acceleration * dt + std::sqrt(loop.q(kp, kv) * dt) * random.normal();
      }
    if (std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) > eps) return c;
  }
  return -1;
}

TEST(TrackingPrediction, AgreesWithAnEulerMaruyamaIntegrationOfTheLoop) {
  const Loop loop;
  health::ForecastSettings settings;  // horizons 1 and 5 s
  const long samples = 4000;
  settings.particles = static_cast<int>(samples);
  const health::HealthSet set{health::Region::ball, 0.5, health::CentreSource::setpoint};
  TrackingPredictor predictor(settings, set, loop.gains, loop.hold_std);
  // A vehicle 0.3 m off its setpoint, moving away at 0.3 m/s, its position known to 0.1 m.
  const Vector3 centre(10.0, -4.0, -20.0);
  KinematicEstimate mode;
  mode.weight = 1.0;
  mode.mean << centre + Vector3(0.3, 0.0, 0.0), 0.3, 0.0, 0.0;
  mode.covariance = Covariance<6>::Identity() * 0.01;
  const std::vector<KinematicEstimate> modes = {mode};
  const health::Forecast forecast = predictor.predict(0.0, modes, centre, 3);

  Random random(11);
  const Eigen::LLT<Covariance<6>> llt(mode.covariance);
  long inside_1 = 0, inside_5 = 0;
  for (long run = 0; run < samples; ++run) {
    Vector<6> z;
    for (int i = 0; i < 6; ++i) z[i] = random.normal();
    Vector<6> start = mode.mean + llt.matrixL() * z;
    start.head<3>() -= centre;
    const long exit = euler_maruyama_exit(loop, start, set.eps, 50, random);
    inside_1 += exit < 0 || exit > 10;
    inside_5 += exit < 0;
  }
  const double reference[] = {static_cast<double>(inside_1) / samples, static_cast<double>(inside_5) / samples};
  for (int h = 0; h < 2; ++h) {
    const double p = reference[h];
    const double sigma = std::sqrt(std::max(p * (1 - p), 0.01) * 2.0 / samples);
    EXPECT_NEAR(forecast.H[h], p, 4 * sigma) << "horizon " << settings.horizons[h];
  }
  EXPECT_GT(reference[0], 0.2);  // the case is not trivial: exits are neither rare nor certain
  EXPECT_LT(reference[1], 0.9);
}

TEST(TrackingPrediction, TheDisturbanceGivesThePositionHoldStandardDeviation) {
  // q = 2 K_v^2 K_p hold_std^2 (the oscillator's stationary variance q / (4 zeta omega^3)): a long
  // Euler-Maruyama path of the horizontal loop holds the position with that standard deviation.
  const Loop loop;
  Random random(5);
  constexpr double dt = 1e-3;
  double d = 0.0, v = 0.0, sum2 = 0.0;
  long n = 0;
  const double kp = loop.gains.xy_p, kv = loop.gains.xy_vel_p;
  for (long s = 0; s < 4000000; ++s) {
    const double acceleration = kv * (-kp * d - v);
    d += v * dt;
    v += acceleration * dt + std::sqrt(loop.q(kp, kv) * dt) * random.normal();
    if (s > 10000) sum2 += d * d, ++n;
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), loop.hold_std, 0.1 * loop.hold_std);
}

TEST(TrackingPrediction, PredictsAtItsInterval) {
  health::ForecastSettings settings;
  settings.interval = 1.0;
  TrackingPredictor predictor(settings, {health::Region::ball, 2.0, health::CentreSource::setpoint}, {}, 0.25);
  EXPECT_TRUE(predictor.due(100.0));
  KinematicEstimate mode;
  mode.weight = 1.0;
  mode.covariance = Covariance<6>::Identity() * 0.01;
  const std::vector<KinematicEstimate> modes = {mode};
  const health::Forecast forecast = predictor.predict(100.0, modes, Vector3::Zero(), 1);
  EXPECT_EQ(forecast.count, 2);
  EXPECT_DOUBLE_EQ(forecast.H[1], 1.0);  // at rest on the setpoint, 8 hold_std inside
  EXPECT_FALSE(predictor.due(100.5));
  EXPECT_TRUE(predictor.due(101.0));
  settings.horizons.clear();
  EXPECT_FALSE(TrackingPredictor(settings, {}, {}, 0.25).due(0.0));
  EXPECT_THROW(TrackingPredictor(settings, {}, {}, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace copterhealth::multicopter
