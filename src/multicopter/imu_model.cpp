#include "copterhealth/multicopter/imu_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

#include "copterhealth/core/angle.hpp"

namespace copterhealth::multicopter {

using namespace imu;

namespace {

Matrix3 rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}
Matrix3 rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}
Matrix3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}
// Derivatives of the elementary rotations with respect to their angle.
Matrix3 drot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << 0, 0, 0, 0, -s, -c, 0, c, -s;
  return r;
}
Matrix3 drot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << -s, 0, c, 0, 0, 0, -c, 0, -s;
  return r;
}
Matrix3 drot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Matrix3 r;
  r << -s, -c, 0, c, -s, 0, 0, 0, 0;
  return r;
}

/// A row of the log model's measurement that a sensor's anomaly status suspects, with the
/// setting that holds its anomaly variance V.
struct SuspectRow {
  MeasurementIndex row;
  double ImuModelSettings::*anomaly_variance;
};

constexpr SuspectRow kGpsSuspectRows[] = {
    {kGpsN, &ImuModelSettings::gps_position_anomaly_variance},
    {kGpsE, &ImuModelSettings::gps_position_anomaly_variance},
    {kGpsD, &ImuModelSettings::gps_position_anomaly_variance},
    {kGpsVn, &ImuModelSettings::gps_velocity_anomaly_variance},
    {kGpsVe, &ImuModelSettings::gps_velocity_anomaly_variance},
    {kGpsVd, &ImuModelSettings::gps_velocity_anomaly_variance},
    {kGpsAccuracy, &ImuModelSettings::gps_accuracy_anomaly_variance},
    {kGpsReport, &ImuModelSettings::report_anomaly_variance},
};
constexpr SuspectRow kBarometerSuspectRows[] = {{kBaroD, &ImuModelSettings::baro_anomaly_variance},
                                                {kBaroReport, &ImuModelSettings::report_anomaly_variance}};
constexpr SuspectRow kCompassSuspectRows[] = {
    {kHeading, &ImuModelSettings::compass_anomaly_variance},
    {kMagStrength, &ImuModelSettings::mag_strength_anomaly_variance},
    {kMagReport, &ImuModelSettings::report_anomaly_variance},
};

std::span<const SuspectRow> suspect_rows(Sensor sensor) {
  switch (sensor) {
    case Sensor::gps: return kGpsSuspectRows;
    case Sensor::barometer: return kBarometerSuspectRows;
    case Sensor::compass: return kCompassSuspectRows;
  }
  return {};
}

}  // namespace

Matrix3 rotation_from_euler(double roll, double pitch, double yaw) {
  return rot_z(yaw) * rot_y(pitch) * rot_x(roll);
}

Vector3 euler_from_quaternion(double w, double x, double y, double z) {
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double sin_pitch = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  const double yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return {roll, std::asin(sin_pitch), yaw};
}

double heading_from_magnetometer(const Vector3& field, double roll, double pitch, double declination) {
  const Vector3 level = rot_y(pitch) * rot_x(roll) * field;
  if (level[0] == 0.0 && level[1] == 0.0) return std::numeric_limits<double>::quiet_NaN();
  return wrap_to_pi(std::atan2(-level[1], level[0]) + declination);
}

auto ImuModel::process_noise_for(double dt) const -> StateCovariance {
  const auto& s = settings_;
  Vector<kStateDim> q;
  const double qp = s.position_noise * s.position_noise * dt;
  const double qv = std::pow(s.accel_noise * dt, 2);
  const double qa = std::pow(s.gyro_noise * dt, 2);
  const double qb = s.accel_bias_noise * s.accel_bias_noise * dt;
  q << qp, qp, qp, qv, qv, qv, qa, qa, qa, qb, qb, qb;
  return q.asDiagonal();
}

void ImuModel::set_step_length(double dt) { process_noise_ = process_noise_for(dt); }

double ImuModel::anomaly_variance_setting(int row) const {
  for (Sensor sensor : kSensors)
    for (const SuspectRow& suspect : suspect_rows(sensor))
      if (suspect.row == row) return settings_.*suspect.anomaly_variance;
  return 0.0;
}

void ImuModel::set_anomaly_variance(int row, double variance) {
  for (auto& observation : observations_)
    if (observation.suspect[row]) observation.anomaly_variance[row] = variance;
}

void ImuModel::set_input_noise(double accel_noise, double gyro_noise) {
  settings_.accel_noise = accel_noise;
  settings_.gyro_noise = gyro_noise;
}

void ImuModel::set_gps_accuracy(double eph, double epv, double sacc) {
  const auto& s = settings_;
  auto variance = [](double nominal, double reported) {
    const double sd = std::isfinite(reported) ? std::max(nominal, reported) : nominal;
    return sd * sd;
  };
  const double h = variance(s.gps_horizontal_std, eph), v = variance(s.gps_vertical_std, epv),
               w = variance(s.gps_velocity_std, sacc);
  for (auto& observation : observations_) {
    observation.R(kGpsN, kGpsN) = observation.R(kGpsE, kGpsE) = h;
    observation.R(kGpsD, kGpsD) = v;
    observation.R(kGpsVn, kGpsVn) = observation.R(kGpsVe, kGpsVe) = observation.R(kGpsVd, kGpsVd) = w;
  }
}

void ImuModel::set_speed(double horizontal_speed) {
  const auto& s = settings_;
  const double error = s.baro_static_pressure_coefficient * horizontal_speed * horizontal_speed / (2.0 * s.g);
  for (auto& observation : observations_) observation.R(kBaroD, kBaroD) = s.baro_std * s.baro_std + error * error;
}

void ImuModel::set_range(double distance) {
  const auto& s = settings_;
  const double variance = s.range_noise * s.range_noise + std::pow(s.range_scale_error * distance, 2);
  for (auto& observation : observations_) observation.R(kRangeD, kRangeD) = variance;
}

ImuModel::ImuModel(const ImuModelSettings& settings) : settings_(settings) {
  process_noise_ = process_noise_for(settings.nominal_dt);

  ObservationType healthy;
  healthy.H.setZero();
  for (int i = 0; i < 6; ++i) healthy.H(kGpsN + i, kPn + i) = 1.0;
  healthy.H(kBaroD, kPd) = 1.0;
  healthy.H(kHeading, kYaw) = 1.0;
  healthy.H(kRangeD, kPd) = 1.0;
  const Measurement std_dev = nominal_std();
  healthy.R = std_dev.array().square().matrix().asDiagonal();
  healthy.suspect.setConstant(false);
  healthy.anomaly_variance.setZero();
  healthy.angular.setConstant(false);
  healthy.angular[kHeading] = true;
  observations_[kHealthy] = healthy;

  for (const StatusInfo& info : kStatusTable) {
    if (!info.sensor) continue;
    ObservationType anomaly = healthy;
    for (const SuspectRow& suspect : suspect_rows(*info.sensor)) {
      anomaly.suspect[suspect.row] = true;
      anomaly.anomaly_variance[suspect.row] = settings.*suspect.anomaly_variance;
    }
    observations_[static_cast<std::size_t>(static_cast<int>(info.status) - 1)] = anomaly;
  }
}

auto ImuModel::nominal_std() const -> Measurement {
  const auto& s = settings_;
  Measurement std_dev;
  std_dev << s.gps_horizontal_std, s.gps_horizontal_std, s.gps_vertical_std, s.gps_velocity_std, s.gps_velocity_std,
      s.gps_velocity_std, s.baro_std, s.heading_std, s.range_noise, s.mag_strength_std, s.gps_accuracy_log_std,
      s.report_std, s.report_std, s.report_std;
  return std_dev;
}

auto ImuModel::transition(int, const State& x, const Input& u) const -> State {
  const double dt = u.dt;
  const double roll = x[kRoll], pitch = x[kPitch];
  const Matrix3 R = rotation_from_euler(roll, pitch, x[kYaw]);
  const Vector3 acceleration = R * (u.specific_force - x.segment<3>(kBx)) + Vector3(0, 0, settings_.g);
  const double sr = std::sin(roll), cr = std::cos(roll), tp = std::tan(pitch), cp = std::cos(pitch);
  const Vector3& w = u.angular_rate;
  const Vector3 euler_rate(w[0] + sr * tp * w[1] + cr * tp * w[2], cr * w[1] - sr * w[2], (sr * w[1] + cr * w[2]) / cp);
  State next = x;
  next.segment<3>(kPn) += x.segment<3>(kVn) * dt;
  next.segment<3>(kVn) += acceleration * dt;
  next.segment<3>(kRoll) += euler_rate * dt;
  return next;
}

auto ImuModel::transition_jacobian(int, const State& x, const Input& u) const -> StateJacobian {
  const double dt = u.dt;
  const double roll = x[kRoll], pitch = x[kPitch], yaw = x[kYaw];
  const Vector3 f = u.specific_force - x.segment<3>(kBx);
  const Vector3& w = u.angular_rate;
  StateJacobian A = StateJacobian::Identity();
  A.block<3, 3>(kPn, kVn) = Matrix3::Identity() * dt;
  // d(R f)/d(roll, pitch, yaw), R = Rz Ry Rx.
  const Matrix3 Rz = rot_z(yaw), Ry = rot_y(pitch), Rx = rot_x(roll);
  A.block<3, 1>(kVn, kRoll) = Rz * Ry * drot_x(roll) * f * dt;
  A.block<3, 1>(kVn, kPitch) = Rz * drot_y(pitch) * Rx * f * dt;
  A.block<3, 1>(kVn, kYaw) = drot_z(yaw) * Ry * Rx * f * dt;
  A.block<3, 3>(kVn, kBx) = -(Rz * Ry * Rx) * dt;
  // Euler rates: d/d(roll) and d/d(pitch) (they do not depend on yaw).
  const double sr = std::sin(roll), cr = std::cos(roll), tp = std::tan(pitch), cp = std::cos(pitch);
  const double sec2 = 1.0 / (cp * cp);
  A(kRoll, kRoll) += (cr * tp * w[1] - sr * tp * w[2]) * dt;
  A(kRoll, kPitch) += (sr * sec2 * w[1] + cr * sec2 * w[2]) * dt;
  A(kPitch, kRoll) += (-sr * w[1] - cr * w[2]) * dt;
  A(kYaw, kRoll) += ((cr * w[1] - sr * w[2]) / cp) * dt;
  A(kYaw, kPitch) += ((sr * w[1] + cr * w[2]) * std::sin(pitch) * sec2) * dt;
  return A;
}

auto ImuModel::transition_matrix() const -> ModeMatrix {
  const double dt = settings_.nominal_dt;
  auto probability = [dt](double rate) { return 1.0 - std::exp(-rate * dt); };
  ModeMatrix pi = ModeMatrix::Zero();
  for (int a = 0; a < kModeCount; ++a) {
    for (int b = 0; b < kModeCount; ++b) {
      if (a == b) continue;
      const double rate = a == kHealthy ? settings_.anomaly_onset_rate
                          : b == kHealthy ? settings_.anomaly_recovery_rate
                                          : settings_.anomaly_switch_rate;
      pi(a, b) = probability(rate);
    }
    const double leave = pi.row(a).sum();
    if (leave > 0.999) pi.row(a) *= 0.999 / leave;  // very long steps: keep a positive diagonal
    pi(a, a) = 1.0 - pi.row(a).sum();
  }
  return pi;
}

auto ImuModel::initial_probabilities() const -> ModeVector {
  const double healthy = settings_.initial_healthy_probability;
  ModeVector mu = ModeVector::Constant((1.0 - healthy) / (kModeCount - 1));
  mu[kHealthy] = healthy;
  return mu;
}

}  // namespace copterhealth::multicopter
