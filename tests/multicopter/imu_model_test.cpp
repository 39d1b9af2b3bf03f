// The IMU-driven kinematic model of the log evaluation: Jacobian against central differences,
// hand-derived transitions, the Euler/quaternion and magnetometer-heading helpers against
// independent constructions, and the mode structure.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "copterhealth/core/angle.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/multicopter/imu_model.hpp"
#include "support/finite_difference.hpp"

namespace copterhealth::multicopter {
namespace {

using namespace imu;

ImuModel::State random_state(std::mt19937& rng) {
  std::uniform_real_distribution<double> any(-3.0, 3.0), angle(-1.2, 1.2), bias(-0.5, 0.5);
  ImuModel::State x;
  for (int i = 0; i < 6; ++i) x[i] = any(rng);
  x[kRoll] = angle(rng);
  x[kPitch] = angle(rng);  // away from +-pi/2, where the Euler rates are singular
  x[kYaw] = 2.5 * angle(rng);
  for (int i = kBx; i <= kBz; ++i) x[i] = bias(rng);
  return x;
}

ImuInput random_input(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  ImuInput u;
  u.specific_force = Vector3(2 * n(rng), 2 * n(rng), -9.8 + 2 * n(rng));
  u.angular_rate = Vector3(n(rng), n(rng), n(rng));
  u.dt = 0.02 + 0.05 * std::abs(n(rng));
  return u;
}

TEST(ImuModel, TransitionJacobianMatchesCentralDifferences) {
  const ImuModel model;
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const auto x = random_state(rng);
    const auto u = random_input(rng);
    for (int mode = 0; mode < ImuModel::kModeCount; ++mode) {
      const auto numeric = testing::numerical_jacobian(
          [&](const ImuModel::State& s) { return model.transition(mode, s, u); }, x);
      EXPECT_TRUE(testing::jacobians_agree(model.transition_jacobian(mode, x, u), numeric)) << "trial " << trial;
    }
  }
}

TEST(ImuModel, LevelAtRestStaysAtRest) {
  // Hand-derived: level, no bias, the accelerometer reads -g on body z: v' = v, p' = p + v dt.
  const ImuModel model;
  ImuModel::State x = ImuModel::State::Zero();
  x[kVn] = 1.0;
  x[kYaw] = 0.7;
  ImuInput u;
  u.specific_force = Vector3(0, 0, -model.settings().g);
  u.dt = 0.1;
  const auto next = model.transition(kHealthy, x, u);
  EXPECT_NEAR(next[kPn], 0.1, 1e-15);
  EXPECT_NEAR(next[kVn], 1.0, 1e-15);
  EXPECT_NEAR(next[kVd], 0.0, 1e-12);
  EXPECT_NEAR(next[kYaw], 0.7, 1e-15);
}

TEST(ImuModel, PitchedBodyAcceleratesAlongItsThrust) {
  // Pitched nose-down by 0.1 rad with yaw 0 and thrust cancelling gravity vertically:
  // f_b = (0, 0, -g / cos 0.1); R f_b has north component -g tan(0.1) (forward = north).
  const ImuModel model;
  const double g = model.settings().g, pitch = -0.1;
  ImuModel::State x = ImuModel::State::Zero();
  x[kPitch] = pitch;
  ImuInput u;
  u.specific_force = Vector3(0, 0, -g / std::cos(pitch));
  u.dt = 1.0;
  const auto next = model.transition(kHealthy, x, u);
  EXPECT_NEAR(next[kVn], g * std::tan(-pitch), 1e-12);
  EXPECT_NEAR(next[kVd], 0.0, 1e-12);
  // A bias equal to the reading leaves only gravity.
  x[kBx] = u.specific_force[0];
  x[kBy] = u.specific_force[1];
  x[kBz] = u.specific_force[2];
  EXPECT_NEAR(model.transition(kHealthy, x, u)[kVd], g, 1e-12);
}

TEST(ImuModel, YawRateTurnsYawAtAnyRollWhenPitchIsZero) {
  // With pitch 0, psi' = sin(phi) q + cos(phi) r: a body rate along the gravity direction.
  const ImuModel model;
  ImuModel::State x = ImuModel::State::Zero();
  const double roll = 0.3;
  x[kRoll] = roll;
  ImuInput u;
  u.angular_rate = Vector3(0, std::sin(roll), std::cos(roll));  // unit rate about NED down
  u.dt = 0.01;
  const auto next = model.transition(kHealthy, x, u);
  EXPECT_NEAR(next[kYaw], 0.01, 1e-15);
  EXPECT_NEAR(next[kRoll], roll, 1e-15);
  EXPECT_NEAR(next[kPitch], 0.0, 1e-15);
}

TEST(ImuModel, QuaternionToEulerInvertsTheRotation) {
  // An independent construction: the quaternion of Rz(yaw) Ry(pitch) Rx(roll) as a product of
  // the three elementary quaternions, then back to the angles and to the same matrix.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-1.4, 1.4);
  for (int trial = 0; trial < 100; ++trial) {
    const double roll = 2 * angle(rng), pitch = angle(rng), yaw = 2 * angle(rng);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
    const Vector3 euler = euler_from_quaternion(q.w(), q.x(), q.y(), q.z());
    EXPECT_NEAR(euler[0], roll, 1e-9);
    EXPECT_NEAR(euler[1], pitch, 1e-9);
    EXPECT_NEAR(euler[2], yaw, 1e-9);
    EXPECT_TRUE(rotation_from_euler(roll, pitch, yaw).isApprox(q.toRotationMatrix(), 1e-12));
  }
}

TEST(ImuModel, MagnetometerHeadingRecoversTheYawAtAnyTilt) {
  // The earth field in NED with inclination 60 deg pointing to magnetic north, which lies
  // `declination` east of true north; the body reading is R^T m_ned.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  const double inclination = 60.0 * std::numbers::pi / 180.0;
  for (int trial = 0; trial < 100; ++trial) {
    const double roll = angle(rng), pitch = angle(rng), yaw = 3.0 * angle(rng), declination = 0.2 * angle(rng);
    const Vector3 m_ned = 0.5 * Vector3(std::cos(inclination) * std::cos(declination),
                                        std::cos(inclination) * std::sin(declination), std::sin(inclination));
    const Vector3 body = rotation_from_euler(roll, pitch, yaw).transpose() * m_ned;
    const double heading = heading_from_magnetometer(body, roll, pitch, declination);
    EXPECT_NEAR(wrap_to_pi(heading - yaw), 0.0, 1e-12) << "trial " << trial;
  }
  EXPECT_TRUE(std::isnan(heading_from_magnetometer(Vector3(0, 0, 0.4), 0.0, 0.0, 0.0)));
}

TEST(ImuModel, ModesDistrustTheirSensorsRows) {
  const ImuModel model;
  EXPECT_FALSE(model.observation(kHealthy).suspect.any());
  const auto& gps = model.observation(kGpsAnomaly).suspect;
  for (int i = 0; i < ImuModel::kMeasurementDim; ++i)
    EXPECT_EQ(gps[i], i <= kGpsVd || i == kGpsAccuracy || i == kGpsReport) << i;
  EXPECT_EQ(model.observation(kBaroAnomaly).suspect.count(), 2);
  EXPECT_TRUE(model.observation(kBaroAnomaly).suspect[kBaroD]);
  EXPECT_TRUE(model.observation(kBaroAnomaly).suspect[kBaroReport]);
  EXPECT_EQ(model.observation(kCompassAnomaly).suspect.count(), 3);
  EXPECT_TRUE(model.observation(kCompassAnomaly).suspect[kHeading]);
  EXPECT_TRUE(model.observation(kCompassAnomaly).suspect[kMagStrength]);
  EXPECT_TRUE(model.observation(kCompassAnomaly).suspect[kMagReport]);
  EXPECT_TRUE(model.observation(kHealthy).angular[kHeading]);
  EXPECT_EQ(model.observation(kHealthy).angular.count(), 1);
  // H picks p, v, p_D and psi.
  ImuModel::State x;
  for (int i = 0; i < ImuModel::kStateDim; ++i) x[i] = i + 1;
  const auto y = model.observation(kHealthy).H * x;
  EXPECT_EQ(y[kGpsN], 1);
  EXPECT_EQ(y[kGpsVd], 6);
  EXPECT_EQ(y[kBaroD], 3);
  EXPECT_EQ(y[kHeading], 9);
  EXPECT_EQ(y[kRangeD], 3);
  for (int mode = 0; mode < ImuModel::kModeCount; ++mode) EXPECT_FALSE(model.observation(mode).suspect[kRangeD]);
  // The field-strength and receiver-accuracy rows are evidence only: zero H rows, so no
  // update can move the state through them.
  EXPECT_TRUE(model.observation(kHealthy).H.row(kMagStrength).isZero());
  EXPECT_TRUE(model.observation(kHealthy).H.row(kGpsAccuracy).isZero());
  for (int row : {kGpsReport, kBaroReport, kMagReport}) EXPECT_TRUE(model.observation(kHealthy).H.row(row).isZero());
  const ImuModelSettings s;
  EXPECT_DOUBLE_EQ(model.observation(kHealthy).R(kMagStrength, kMagStrength), s.mag_strength_std * s.mag_strength_std);
  EXPECT_DOUBLE_EQ(model.observation(kGpsAnomaly).anomaly_variance[kGpsAccuracy], s.gps_accuracy_anomaly_variance);
  EXPECT_DOUBLE_EQ(model.observation(kCompassAnomaly).anomaly_variance[kMagStrength], s.mag_strength_anomaly_variance);
}

TEST(ImuModel, TransitionMatrixFollowsTheRatesForTheStep) {
  ImuModelSettings settings;
  settings.nominal_dt = 0.2;
  const ImuModel model(settings);
  const auto pi = model.transition_matrix();
  for (int a = 0; a < 4; ++a) EXPECT_NEAR(pi.row(a).sum(), 1.0, 1e-14);
  EXPECT_NEAR(pi(kHealthy, kGpsAnomaly), 1.0 - std::exp(-settings.anomaly_onset_rate * 0.2), 1e-15);
  EXPECT_NEAR(pi(kBaroAnomaly, kHealthy), 1.0 - std::exp(-settings.anomaly_recovery_rate * 0.2), 1e-15);
  EXPECT_NEAR(pi(kBaroAnomaly, kCompassAnomaly), 1.0 - std::exp(-settings.anomaly_switch_rate * 0.2), 1e-15);
  EXPECT_NEAR(model.initial_probabilities().sum(), 1.0, 1e-15);
  // Process noise scales with the step: Q_v = (accel_noise dt)^2.
  EXPECT_NEAR(model.process_noise(0)(kVn, kVn), std::pow(settings.accel_noise * 0.2, 2), 1e-15);
}

/// N(y; 0, variance).
double normal_density(double y, double variance) {
  return std::exp(-0.5 * y * y / variance) / std::sqrt(2.0 * std::numbers::pi * variance);
}

TEST(ImuModel, EvidenceRowsMoveOnlyTheModeProbabilitiesByTheirLikelihoodRatio) {
  // One IMM step whose only readings are the two evidence rows: the state must not move, and
  // the mode probabilities must be mu_j ∝ (Pi^T mu0)_j N(y; 0, sigma^2 + V_j) per row
  // (Table 2 step 3.2 with the discard policy's likelihood), derived here by hand.
  ImuModelSettings settings;
  settings.nominal_dt = 0.1;
  const ImuModel model(settings);
  ImuModel::State x0 = ImuModel::State::Zero();
  x0[kPd] = -5.0;
  const ImuModel::StateCovariance P0 = ImuModel::StateCovariance::Identity() * 0.25;
  hybrid::Imm<ImuModel> imm(model, hybrid::classic_imm_options(), model.transition_matrix(),
                            model.initial_probabilities(), x0, P0);
  ImuInput u;
  u.dt = 0.0;  // no motion, no process noise in the prediction
  u.specific_force = Vector3(0, 0, -settings.g);
  ImuModel::Measurement y = ImuModel::Measurement::Constant(std::numeric_limits<double>::quiet_NaN());
  y[kMagStrength] = -0.08;  // |B| 8% below B_ref
  y[kGpsAccuracy] = 1.6;    // eph = 0.7 e^1.6 = 3.5 m
  ASSERT_EQ(imm.step(u, y), hybrid::FilterStatus::ok);
  EXPECT_LT((imm.mean() - x0).cwiseAbs().maxCoeff(), 1e-12);

  const double vm = settings.mag_strength_std * settings.mag_strength_std;
  const double va = settings.gps_accuracy_log_std * settings.gps_accuracy_log_std;
  const auto predicted = (model.transition_matrix().transpose() * model.initial_probabilities()).eval();
  std::array<double, 4> posterior{};
  for (int j = 0; j < 4; ++j) {
    const double mag_variance = vm + (j == kCompassAnomaly ? settings.mag_strength_anomaly_variance : 0.0);
    const double acc_variance = va + (j == kGpsAnomaly ? settings.gps_accuracy_anomaly_variance : 0.0);
    posterior[j] = predicted[j] * normal_density(y[kMagStrength], mag_variance) * normal_density(y[kGpsAccuracy], acc_variance);
  }
  const double total = posterior[0] + posterior[1] + posterior[2] + posterior[3];
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(imm.mode_probabilities()[j], posterior[j] / total, 1e-12) << j;
  EXPECT_GT(imm.mode_probabilities()[kGpsAnomaly], imm.mode_probabilities()[kHealthy]);
}

TEST(ImuModel, GpsNoiseIsTheReceiversAccuracyWhenWorseThanNominal) {
  ImuModel model;
  const ImuModelSettings s;
  model.set_gps_accuracy(3.0, 0.2, std::numeric_limits<double>::quiet_NaN());
  for (int mode = 0; mode < ImuModel::kModeCount; ++mode) {
    const auto& R = model.observation(mode).R;
    EXPECT_DOUBLE_EQ(R(kGpsN, kGpsN), 9.0) << mode;  // eph 3 m > 0.7 m
    EXPECT_DOUBLE_EQ(R(kGpsE, kGpsE), 9.0) << mode;
    EXPECT_DOUBLE_EQ(R(kGpsD, kGpsD), s.gps_vertical_std * s.gps_vertical_std) << mode;  // epv below nominal
    EXPECT_DOUBLE_EQ(R(kGpsVn, kGpsVn), s.gps_velocity_std * s.gps_velocity_std) << mode;  // no sacc
    EXPECT_DOUBLE_EQ(R(kBaroD, kBaroD), s.baro_std * s.baro_std) << mode;  // other rows untouched
  }
  EXPECT_DOUBLE_EQ(model.observation(kGpsAnomaly).anomaly_variance[kGpsN], s.gps_position_anomaly_variance);
}

TEST(ImuModel, BarometerNoiseGrowsWithTheDynamicPressure) {
  // At 10 m/s the dynamic pressure is rho v^2 / 2, i.e. v^2 / (2 g) = 5.0986 m of air column;
  // k = 0.5 of it is a static-pressure error of std 2.549 m, added in quadrature to 1.2 m.
  ImuModel model;
  const ImuModelSettings s;
  ASSERT_EQ(s.baro_static_pressure_coefficient, 0.5);
  model.set_speed(10.0);
  const double error = 0.5 * 100.0 / (2.0 * 9.80665);
  for (int mode = 0; mode < ImuModel::kModeCount; ++mode) {
    EXPECT_NEAR(model.observation(mode).R(kBaroD, kBaroD), 1.44 + error * error, 1e-12) << mode;
    EXPECT_DOUBLE_EQ(model.observation(mode).R(kGpsD, kGpsD), s.gps_vertical_std * s.gps_vertical_std) << mode;
  }
  model.set_speed(0.0);
  EXPECT_DOUBLE_EQ(model.observation(0).R(kBaroD, kBaroD), s.baro_std * s.baro_std);
}

TEST(ImuModel, RangeNoiseGrowsWithTheDistance) {
  // PX4's model: std = EKF2_RNG_NOISE + EKF2_RNG_SFE * d in quadrature; at 10 m 0.1 and 0.5 m.
  ImuModel model;
  model.set_range(10.0);
  for (int mode = 0; mode < ImuModel::kModeCount; ++mode)
    EXPECT_NEAR(model.observation(mode).R(kRangeD, kRangeD), 0.01 + 0.25, 1e-15) << mode;
  EXPECT_DOUBLE_EQ(model.nominal_std()[kRangeD], 0.1);
}

TEST(ImuModel, ProcessNoiseFollowsTheStepLengthItIsSetFor) {
  // A held input sample with error e moves v by e dt: variance (sigma dt)^2, quadratic in dt;
  // the position and bias random walks are linear in dt. Checked against a Monte Carlo of the
  // transition itself for the velocity (the sample error drawn, the state propagated).
  ImuModelSettings settings;
  settings.nominal_dt = 0.1;
  ImuModel model(settings);
  for (const double dt : {0.05, 0.1, 0.4}) {
    model.set_step_length(dt);
    const auto& Q = model.process_noise(kHealthy);
    EXPECT_NEAR(Q(kVd, kVd), std::pow(settings.accel_noise * dt, 2), 1e-15) << dt;
    EXPECT_NEAR(Q(kYaw, kYaw), std::pow(settings.gyro_noise * dt, 2), 1e-15) << dt;
    EXPECT_NEAR(Q(kPn, kPn), settings.position_noise * settings.position_noise * dt, 1e-15) << dt;
    EXPECT_NEAR(Q(kBx, kBx), settings.accel_bias_noise * settings.accel_bias_noise * dt, 1e-15) << dt;
    EXPECT_TRUE((Q - model.process_noise_for(dt)).isZero()) << dt;

    std::mt19937 rng(5);
    std::normal_distribution<double> e(0.0, settings.accel_noise);
    ImuInput u;
    u.dt = dt;
    const ImuModel::State x = ImuModel::State::Zero();
    const double mean_vd = model.transition(kHealthy, x, u)[kVd];
    double sum2 = 0.0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
      ImuInput noisy = u;
      noisy.specific_force[2] += e(rng);
      const double d = model.transition(kHealthy, x, noisy)[kVd] - mean_vd;
      sum2 += d * d;
    }
    EXPECT_NEAR(sum2 / n / Q(kVd, kVd), 1.0, 0.04) << dt;  // 4 standard errors at n = 20000
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
