#include "copterhealth/evaluation/log_evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

#include "copterhealth/core/angle.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/core/interrupt.hpp"
#include "copterhealth/core/random.hpp"

namespace copterhealth::evaluation {

using multicopter::ImuModel;
using namespace multicopter::imu;

namespace {

/// The latest sample at or before t (binary search), or nullptr.
template <class Sample>
const Sample* at_or_before(const std::vector<Sample>& samples, double t) {
  auto it = std::upper_bound(samples.begin(), samples.end(), t, [](double v, const Sample& s) { return v < s.t; });
  return it == samples.begin() ? nullptr : &*(it - 1);
}

/// The first sample at or after t, or end.
template <class Sample>
auto first_at_or_after(const std::vector<Sample>& samples, double t) {
  return std::lower_bound(samples.begin(), samples.end(), t, [](const Sample& s, double v) { return s.t < v; });
}

std::string shortest_text(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

void require(bool present, const std::string& flight, const char* what) {
  if (!present) throw InputError(flight, 0, what, std::string("no ") + what + " samples in the flight");
}

/// A sample of the autopilot's attitude usable at t: within `max_age` before or after.
const RecordedFlight::Triple* attitude_near(const std::vector<RecordedFlight::Triple>& attitude, double t,
                                            double max_age) {
  const auto* sample = at_or_before(attitude, t);
  if (sample == nullptr && !attitude.empty() && attitude.front().t - t <= max_age) sample = &attitude.front();
  return sample != nullptr && std::abs(sample->t - t) <= max_age ? sample : nullptr;
}

/// The initial attitude: the autopilot's when it has one within 1 s, else levelled by the mean
/// accelerometer reading of the last 0.5 s with the heading of the magnetometer.
Vector3 initial_attitude(const RecordedFlight& flight, std::size_t first_imu, double declination,
                         std::vector<std::string>& notes) {
  const double t0 = flight.imu[first_imu].t;
  if (const auto* attitude = attitude_near(flight.attitude, t0, 1.0)) {
    notes.push_back("initial attitude: vehicle_attitude");
    return attitude->value;
  }
  Vector3 f = Vector3::Zero();
  int count = 0;
  for (std::size_t i = first_imu + 1; i-- > 0 && t0 - flight.imu[i].t <= 0.5;) {
    f += flight.imu[i].specific_force;
    ++count;
  }
  f /= std::max(count, 1);
  Vector3 attitude;
  attitude[0] = std::atan2(-f[1], -f[2]);
  attitude[1] = std::atan2(f[0], std::hypot(f[1], f[2]));
  const auto* mag = at_or_before(flight.magnetometer, t0);
  if (mag == nullptr) mag = &flight.magnetometer.front();
  const double heading = multicopter::heading_from_magnetometer(mag->value, attitude[0], attitude[1], declination);
  attitude[2] = std::isnan(heading) ? 0.0 : heading;
  notes.push_back("initial attitude: levelled by the accelerometer, heading from the magnetometer");
  return attitude;
}

/// The upper median of `values` (not empty).
double median_of(std::vector<double> values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

/// Median of successive differences of the times of imu[0..end).
double median_step(const std::vector<RecordedFlight::Imu>& imu, std::size_t end) {
  end = std::min(end, imu.size());
  if (end < 2) return 0.0;
  std::vector<double> steps;
  steps.reserve(end - 1);
  for (std::size_t i = 1; i < end; ++i) steps.push_back(imu[i].t - imu[i - 1].t);
  return median_of(std::move(steps));
}

}  // namespace

double median_step(const std::vector<RecordedFlight::Imu>& imu) { return median_step(imu, imu.size()); }

void InputNoiseEstimate::add(const RecordedFlight::Imu& sample) {
  if (previous_) {
    Vector<6> d;
    d << sample.specific_force - previous_->specific_force, sample.angular_rate - previous_->angular_rate;
    const double keep = std::exp(-std::max(sample.t - previous_->t, 0.0) / forgetting_time_);
    weight_ = keep * weight_ + 1.0;
    const Vector<6> before = mean_;
    mean_ += (d - mean_) / weight_;
    spread_ = keep * spread_ + (d - before).cwiseProduct(d - mean_);
    ++intervals_;
  }
  previous_ = sample;
}

Vector<6> InputNoiseEstimate::value() const {
  if (intervals_ < 2) return Vector<6>::Zero();
  const Vector<6> variance = (spread_ / weight_).cwiseMax(0.0);
  return (variance / 2.0).cwiseSqrt();  // var(x_i - x_{i-1}) = 2 var(x) for white x
}

Vector<6> input_sample_noise(const std::vector<RecordedFlight::Imu>& imu) {
  InputNoiseEstimate estimate;
  for (const auto& sample : imu) estimate.add(sample);
  return estimate.value();
}

// ---------------------------------------------------------------------------------------------
// Calibration

LogCalibration calibrate(const RecordedFlight& flight, const LogEvaluationSettings& settings) {
  require(flight.imu.size() >= 2, flight.name, "IMU");
  require(!flight.gps.empty(), flight.name, "GPS");
  require(!flight.baro_altitude.empty(), flight.name, "barometer");
  require(!flight.magnetometer.empty(), flight.name, "magnetometer");

  LogCalibration calibration;
  calibration.notes = flight.notes;
  calibration.declination = settings.declination_override_deg
                                ? *settings.declination_override_deg * std::numbers::pi / 180.0
                                : flight.declination;
  if (settings.declination_override_deg)
    calibration.notes.push_back("declination: set to " + std::to_string(*settings.declination_override_deg) + " deg");

  // The start: the first IMU sample at or after the first GPS fix (leading calibration: and
  // after the intervals the median step is taken from).
  const bool whole_log = settings.calibration == CalibrationSource::whole_log;
  auto first_imu = first_at_or_after(flight.imu, flight.gps.front().t);
  if (!whole_log && first_imu - flight.imu.begin() < settings.calibration_intervals)
    first_imu = flight.imu.begin() + std::min<std::ptrdiff_t>(settings.calibration_intervals,
                                                              static_cast<std::ptrdiff_t>(flight.imu.size()));
  if (first_imu == flight.imu.end())
    throw InputError(flight.name, 0, "IMU", "no IMU sample after the first GPS fix: nothing to evaluate");
  calibration.first_imu = static_cast<std::size_t>(first_imu - flight.imu.begin());
  const double t0 = first_imu->t;

  // The model for the log's median IMU step. The whole-log calibration fixes the input noises
  // here; the leading one estimates them step by step (LogStepAssembler).
  calibration.model = settings.model;
  const double step = median_step(flight.imu, whole_log ? flight.imu.size() : calibration.first_imu + 1);
  calibration.model.nominal_dt = std::clamp(step, 1e-4, settings.max_step);
  if (settings.input_noise_from_log && whole_log) {
    const Vector<6> noise = input_sample_noise(flight.imu);
    calibration.model.accel_noise = std::max(noise.head<3>().maxCoeff(), settings.model.accel_noise);
    calibration.model.gyro_noise = std::max(noise.tail<3>().maxCoeff(), settings.model.gyro_noise);
  }
  calibration.envelope = settings.envelope;
  if (settings.envelope.tilt_from_log && std::isfinite(flight.failure_tilt_deg)) {
    calibration.envelope.max_tilt_deg = flight.failure_tilt_deg;
    calibration.notes.push_back("envelope: tilt limit " + shortest_text(flight.failure_tilt_deg) +
                                " deg (the log's FD_FAIL_R / FD_FAIL_P)");
  }
  calibration.gates = settings.gates;
  calibration.range_aid = settings.range_aid;
  if (!flight.range_down.empty() && settings.range_aid.use) {
    // The autopilot's own range-finder settings where the log has them.
    RecordedFlight::RangeFinderParameters logged;
    if (settings.range_aid.parameters_from_log) logged = flight.range_finder;
    for (auto [from, to] : {std::pair{logged.noise, &calibration.model.range_noise},
                            std::pair{logged.scale_error, &calibration.model.range_scale_error},
                            std::pair{logged.gate, &calibration.gates.range},
                            std::pair{logged.max_height, &calibration.range_aid.max_height}})
      if (std::isfinite(from)) *to = from;
    const std::string source = logged.source.empty() ? std::string("without the log's parameters") : logged.source;
    calibration.notes.push_back("range finder: a height aid (" + source + ")");
  }
  calibration.notes.push_back(whole_log ? "calibration: whole log (not causal)"
                                        : "calibration: leading (causal), input noises forgetting over " +
                                              shortest_text(settings.input_noise_time) + " s");

  // Initial state: the latest GPS fix and the initial attitude; P(0) from the nominal noises.
  ImuModel::State& x0 = calibration.x0;
  x0.setZero();
  const auto* gps0 = at_or_before(flight.gps, t0);
  x0.segment<3>(kPn) = gps0->position;
  if (gps0->velocity_valid) x0.segment<3>(kVn) = gps0->velocity;
  x0.segment<3>(kRoll) = initial_attitude(flight, calibration.first_imu, calibration.declination, calibration.notes);
  const auto std0 = ImuModel(calibration.model).nominal_std();
  Vector<kStateDim> p0;
  const double b0 = calibration.model.accel_bias_initial_std;
  p0 << std0[kGpsN], std0[kGpsE], std0[kGpsD], std0[kGpsVn], std0[kGpsVe], std0[kGpsVd], 0.05, 0.05, std0[kHeading], b0,
      b0, b0;
  calibration.P0 = p0.array().square().matrix().asDiagonal();

  // The barometer's offset: its first reading (at or before t0, else the first) is p_D(0).
  const auto* baro0 = at_or_before(flight.baro_altitude, t0);
  if (baro0 == nullptr) baro0 = &flight.baro_altitude.front();
  calibration.baro_offset = baro0->value + x0[kPd];  // baro_D = -(altitude) + offset

  // B_ref of the field-strength row: the mean magnitude of the first readings from t0.
  auto mag = first_at_or_after(flight.magnetometer, t0);
  if (mag != flight.magnetometer.begin() && mag == flight.magnetometer.end()) --mag;
  double sum = 0.0;
  int count = 0;
  for (; mag != flight.magnetometer.end() && count < std::max(settings.mag_reference_samples, 1); ++mag, ++count)
    sum += mag->value.norm();
  calibration.mag_reference = sum / std::max(count, 1);
  return calibration;
}

// ---------------------------------------------------------------------------------------------
// Report evidence

namespace {

/// The severity of a check exceeded by `ratio` >= 1 (value / limit): 1 + ln(ratio), capped at
/// 6 (e^5 times the limit).
double severity_of(double ratio) { return std::min(1.0 + std::log(ratio), 6.0); }

/// The larger severity; NaN only when both are.
double worse(double a, double b) { return std::isnan(a) ? b : std::isnan(b) ? a : std::max(a, b); }

}  // namespace

void ReportMonitor::reading(double t, bool identical) {
  if (!std::isnan(last_t_) && std::isnan(nominal_interval_)) {
    first_intervals_.push_back(t - last_t_);
    if (static_cast<int>(first_intervals_.size()) >= std::max(checks_->nominal_intervals, 1))
      nominal_interval_ = median_of(first_intervals_);
  }
  if (identical) {
    ++identical_run_;
  } else {
    identical_run_ = 1;
    run_start_t_ = t;
  }
  last_t_ = t;
}

double ReportMonitor::severity(double t, bool reading_this_step) {
  double severity = multicopter::kNaN;
  if (reading_this_step && stuck())
    severity = severity_of(static_cast<double>(identical_run_) / std::max(checks_->stuck_readings, 1));
  if (!std::isnan(nominal_interval_)) {
    const double timeout = std::max(checks_->timeout_min, checks_->timeout_intervals * nominal_interval_);
    if (t - last_t_ > timeout && t - last_stale_report_t_ >= nominal_interval_) {
      severity = worse(severity, severity_of((t - last_t_) / timeout));
      last_stale_report_t_ = t;
    }
  }
  return severity;
}

double ReceiverMonitor::severity(const RecordedFlight::GpsReceiver& r) {
  const auto& required = *requirements_;
  double severity = multicopter::kNaN;
  // A value above its limit (below, for the satellites).
  const auto above = [&](double value, double limit) {
    if (std::isfinite(value) && limit > 0.0 && value > limit) severity = worse(severity, severity_of(value / limit));
  };
  if (std::isfinite(r.fix_type) && r.fix_type < 3) severity = worse(severity, 2.0);  // no 3D fix
  if (std::isfinite(r.satellites) && r.satellites < required.satellites)
    severity = worse(severity, severity_of(required.satellites / std::max(r.satellites, 0.5)));
  above(r.eph, required.eph);
  above(r.epv, required.epv);
  above(r.sacc, required.sacc);
  above(r.pdop, required.pdop);
  above(r.jamming_indicator, checks_->jamming_indicator);
  if (std::isfinite(r.jamming_state) && r.jamming_state >= checks_->jamming_state)
    severity = worse(severity, 1.0 + r.jamming_state - checks_->jamming_state);
  if (std::isfinite(r.noise_per_ms) && r.noise_per_ms > 0.0) {
    if (std::isnan(noise_reference_)) {
      first_noise_.push_back(r.noise_per_ms);
      if (static_cast<int>(first_noise_.size()) >= std::max(checks_->noise_reports, 1))
        noise_reference_ = median_of(first_noise_);
    } else {
      above(r.noise_per_ms, checks_->noise_factor * noise_reference_);
    }
  }
  return severity;
}

double DriftMonitor::severity(const RecordedFlight::Gps& fix) {
  // A receiver that reports no accuracy (the ArduPilot mapping) is not held to PX4's numbers.
  if (!fix.velocity_valid || !std::isfinite(fix.eph)) {
    window_.clear();  // the integral needs every velocity
    return multicopter::kNaN;
  }
  window_.push_back(fix);
  while (fix.t - window_.front().t > checks_->drift_window) window_.pop_front();
  const double span = fix.t - window_.front().t;
  if (span < 0.8 * checks_->drift_window) return multicopter::kNaN;
  // The drift rate of the positions from their velocities' integral since window_[first],
  // against the limits: the autopilot's, or the receiver's own accuracy over the window when it
  // claims less (a receiver is held to what it reports). As a ratio to the limit, the larger axis.
  const double epv = std::isfinite(fix.epv) ? fix.epv : 0.0;
  const double horizontal_limit = std::max(checks_->drift_factor * requirements_->hdrift, fix.eph / span);
  const double vertical_limit = std::max(checks_->drift_factor * requirements_->vdrift, epv / span);
  const auto ratio_since = [&](std::size_t first) {
    const double time = fix.t - window_[first].t;
    Vector3 drift = fix.position - window_[first].position;
    for (std::size_t i = first + 1; i < window_.size(); ++i)  // trapezoids
      drift -= 0.5 * (window_[i].velocity + window_[i - 1].velocity) * (window_[i].t - window_[i - 1].t);
    return std::max(drift.head<2>().norm() / time / horizontal_limit, std::abs(drift[2]) / time / vertical_limit);
  };
  // A drift shows over the whole window and over its latter half: a disturbance that has ended
  // (a burst of noise, a step) leaves the latter half half a window later, not a window later.
  std::size_t half = 0;
  while (half + 1 < window_.size() && fix.t - window_[half].t > 0.5 * span) ++half;
  const double ratio = std::min(ratio_since(0), half + 1 < window_.size() ? ratio_since(half) : 0.0);
  return ratio > 1.0 ? severity_of(ratio) : multicopter::kNaN;
}

// ---------------------------------------------------------------------------------------------
// Step assembly

LogStepAssembler::LogStepAssembler(const RecordedFlight& flight, const LogCalibration& calibration,
                                   const LogEvaluationSettings& settings)
    : flight_(flight),
      calibration_(calibration),
      settings_(settings),
      next_imu_(calibration.first_imu),
      t_previous_(calibration.first_imu == 0 ? flight.imu.front().t - calibration.model.nominal_dt
                                             : flight.imu[calibration.first_imu - 1].t),
      gps_(flight.gps),
      baro_(flight.baro_altitude),
      magnetometer_(flight.magnetometer),
      range_(flight.range_down),
      attitude_(flight.attitude),
      receiver_(flight.gps_receiver),
      motors_killed_(flight.motors_killed),
      gps_report_(settings.reports),
      baro_report_(settings.reports),
      mag_report_(settings.reports),
      receiver_report_(flight.gps_requirements, settings.receiver),
      drift_report_(flight.gps_requirements, settings.receiver),
      input_noise_(settings.input_noise_time) {
  // Readings before the start initialised the filter; they are not steps.
  const double t0 = flight.imu[calibration.first_imu].t;
  note_readings(gps_.advance(t0 - 1e-9), baro_.advance(t0 - 1e-9), magnetometer_.advance(t0 - 1e-9));
  range_.advance(t0 - 1e-9);
  for (const auto& report : receiver_.passed(receiver_.advance(t0 - 1e-9))) receiver_report_.severity(report);
  for (std::size_t i = 0; i < calibration.first_imu; ++i) input_noise_.add(flight.imu[i]);
}

void LogStepAssembler::input_noises(double& accel, double& gyro) const {
  accel = calibration_.model.accel_noise;
  gyro = calibration_.model.gyro_noise;
  if (settings_.calibration != CalibrationSource::leading || !settings_.input_noise_from_log) return;
  if (input_noise_.intervals() < settings_.calibration_intervals) return;
  const Vector<6> noise = input_noise_.value();
  accel = std::max(noise.head<3>().maxCoeff(), accel);
  gyro = std::max(noise.tail<3>().maxCoeff(), gyro);
}

namespace {

/// Passes the `count` samples `cursor` just passed to `monitor`, each marked identical to the
/// one before it or not by `same`.
template <class Sample, class Same>
void note(ReportMonitor& monitor, const SeriesCursor<Sample>& cursor, std::size_t count, Same same) {
  const Sample* previous = cursor.before_passed(count);
  for (const Sample& sample : cursor.passed(count)) {
    monitor.reading(sample.t, previous != nullptr && same(sample, *previous));
    previous = &sample;
  }
}

}  // namespace

void LogStepAssembler::note_readings(std::size_t gps, std::size_t baro, std::size_t magnetometer) {
  note(gps_report_, gps_, gps, [](const auto& a, const auto& b) { return a.position == b.position && a.velocity == b.velocity; });
  for (const auto& fix : gps_.passed(gps)) drift_ = worse(drift_, drift_report_.severity(fix));
  const auto same_value = [](const auto& a, const auto& b) { return a.value == b.value; };
  note(baro_report_, baro_, baro, same_value);
  note(mag_report_, magnetometer_, magnetometer, same_value);
}

double LogStepAssembler::mag_reference() const {
  if (settings_.calibration == CalibrationSource::whole_log) return calibration_.mag_reference;
  return mag_count_ > 0 ? mag_sum_ / mag_count_ : 0.0;
}

bool LogStepAssembler::next(const ImuModel::State& estimate, LogReadings& out) {
  if (next_imu_ >= flight_.imu.size()) return false;
  const RecordedFlight::Imu& imu = flight_.imu[next_imu_++];
  const double t = imu.t;
  out.t = t;
  out.u.specific_force = imu.specific_force;
  out.u.angular_rate = imu.angular_rate;
  out.u.dt = std::clamp(t - t_previous_, 0.0, settings_.max_step);
  t_previous_ = t;
  input_noise_.add(imu);
  input_noises(out.accel_noise, out.gyro_noise);

  ImuModel::Measurement& y = out.y;
  y.setConstant(multicopter::kNaN);
  out.gps = nullptr;
  const std::size_t fixes = gps_.advance(t), baro = baro_.advance(t), magnetometer = magnetometer_.advance(t);
  drift_ = multicopter::kNaN;
  note_readings(fixes, baro, magnetometer);
  if (settings_.use_reports) {
    double receiver = multicopter::kNaN;
    for (const auto& report : receiver_.passed(receiver_.advance(t)))
      receiver = worse(receiver, receiver_report_.severity(report));
    y[kGpsReport] = worse(worse(receiver, drift_), gps_report_.severity(t, fixes > 0));
    y[kBaroReport] = baro_report_.severity(t, baro > 0);
    y[kMagReport] = mag_report_.severity(t, magnetometer > 0);
  }
  // A reading that repeats the one before measures nothing new (and stuck ones nothing at
  // all): only their report row carries them.
  const bool stuck_ok = !settings_.use_reports;
  if (fixes > 0 && (stuck_ok || !gps_report_.repeated())) {
    const auto* fix = out.gps = gps_.latest();
    // Positions that drift from their own velocities measure nothing either.
    // The position the fix measured gps_delay before it was logged, carried to the step's time
    // with our velocity (a faulty fix's own velocity may be as faulty as its position).
    if (stuck_ok || std::isnan(drift_))
      y.segment<3>(kGpsN) = fix->position + estimate.segment<3>(kVn) * (t - fix->t + settings_.gps_delay);
    if (fix->velocity_valid) y.segment<3>(kGpsVn) = fix->velocity;
    if (settings_.use_gps_accuracy && std::isfinite(fix->eph) && fix->eph > 0.0)
      y[kGpsAccuracy] = std::log(fix->eph / calibration_.model.gps_eph_nominal);
  }
  if (baro > 0 && (stuck_ok || !baro_report_.repeated())) y[kBaroD] = calibration_.baro_offset - baro_.latest()->value;
  motors_killed_.advance(t);
  out.motors_killed = motors_killed_.latest() != nullptr && motors_killed_.latest()->value != 0.0;
  attitude_.advance(t);
  out.autopilot_roll = out.autopilot_pitch = multicopter::kNaN;
  if (const auto* a = attitude_.latest(); a != nullptr && t - a->t <= 0.5) {
    out.autopilot_roll = a->value[0];
    out.autopilot_pitch = a->value[1];
  }
  // Tilt compensation of the compass and the range finder: with the autopilot's roll and pitch
  // when logged (its attitude comes from the full-rate IMU), else with our estimate.
  double roll = estimate[kRoll], pitch = estimate[kPitch];
  if (settings_.tilt_from_autopilot && !std::isnan(out.autopilot_roll)) {
    roll = out.autopilot_roll;
    pitch = out.autopilot_pitch;
  }
  out.range_distance = multicopter::kNaN;
  const RangeAid& aid = calibration_.range_aid;
  if (range_.advance(t) > 0 && aid.use) {
    const double distance = range_.latest()->value, level = std::cos(roll) * std::cos(pitch);
    const double vertical = distance * level;
    if (level >= std::cos(aid.max_tilt_deg * std::numbers::pi / 180.0) && vertical <= aid.max_height) {
      y[kRangeD] = -vertical;
      out.range_distance = distance;
    }
  }
  if (magnetometer > 0 && (stuck_ok || !mag_report_.repeated())) {
    const Vector3& field = magnetometer_.latest()->value;
    y[kHeading] = multicopter::heading_from_magnetometer(field, roll, pitch, calibration_.declination);
    if (mag_count_ < std::max(settings_.mag_reference_samples, 1)) {
      mag_sum_ += field.norm();
      ++mag_count_;
    }
    if (settings_.use_mag_strength && mag_reference() > 0.0) y[kMagStrength] = field.norm() / mag_reference() - 1.0;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Envelope

bool EnvelopeMonitor::step(double t, const Vector3& specific_force, double roll, double pitch, bool motors_killed) {
  const auto& limits = *limits_;
  const double tilt = std::acos(std::clamp(std::cos(roll) * std::cos(pitch), -1.0, 1.0));
  const double force = specific_force.norm();
  // A condition that has held since `since` for at least `time`; NaN since: not holding.
  const auto held = [t](bool holding, double& since, double time) {
    if (!holding) since = multicopter::kNaN;
    else if (std::isnan(since)) since = t;
    return holding && t - since >= time;
  };
  const bool tilted = held(tilt > limits.max_tilt_deg * std::numbers::pi / 180.0, tilted_since_, limits.tilt_time);
  const bool falling = held(force < limits.free_fall, falling_since_, limits.free_fall_time);
  recent_force_.emplace_back(t, force);
  recent_force_sum_ += force;
  while (t - recent_force_.front().first > limits.impact_window) {
    recent_force_sum_ -= recent_force_.front().second;
    recent_force_.pop_front();
  }
  const bool impact = recent_force_sum_ / static_cast<double>(recent_force_.size()) > limits.impact;
  if (tilted || falling || impact || (motors_killed && limits.motors_killed)) last_outside_ = t;
  return t - last_outside_ <= limits.hold;
}

// ---------------------------------------------------------------------------------------------
// Reference

LogReference::LogReference(const RecordedFlight& flight, const LogCalibration& calibration,
                           const LogEvaluationSettings& settings)
    : calibration_(calibration),
      settings_(settings),
      setpoint_(flight.setpoint),
      autopilot_(flight.autopilot_position),
      status_(flight.autopilot_status),
      flight_mode_(flight.flight_mode),
      armed_(flight.armed) {}

void LogReference::advance(double t) {
  t_ = t;
  setpoint_.advance(t);
  autopilot_.advance(t);
  status_.advance(t);
  flight_mode_.advance(t);
  armed_.advance(t);
}

namespace {

/// The value of the last sample a cursor passed, NaN before any.
double latest_value(const SeriesCursor<RecordedFlight::Scalar>& cursor) {
  return cursor.latest() != nullptr ? cursor.latest()->value : multicopter::kNaN;
}

}  // namespace

double LogReference::flight_mode() const { return latest_value(flight_mode_); }

double LogReference::armed() const { return latest_value(armed_); }

Vector3 LogReference::centre(std::string& sources) const {
  const auto* setpoint = settings_.health_set.centre == health::CentreSource::setpoint ? setpoint_.latest() : nullptr;
  const auto* autopilot = autopilot_.latest();
  const auto fresh = [&](const RecordedFlight::Triple* sample, int axis) {
    return sample != nullptr && t_ - sample->t <= settings_.setpoint_max_age && std::isfinite(sample->value[axis]);
  };
  Vector3 centre;
  sources.assign(3, 'H');
  for (int i = 0; i < 3; ++i) {
    if (fresh(setpoint, i)) {
      centre[i] = setpoint->value[i];
      sources[i] = 'S';
    } else if (fresh(autopilot, i)) {
      centre[i] = autopilot->value[i];
      sources[i] = 'A';
    } else {
      centre[i] = calibration_.x0[kPn + i];
    }
  }
  return centre;
}

Vector3 LogReference::autopilot_position() const {
  return autopilot_.latest() != nullptr ? autopilot_.latest()->value : Vector3::Constant(multicopter::kNaN);
}

double LogReference::autopilot_position_time() const {
  return autopilot_.latest() != nullptr ? autopilot_.latest()->t : multicopter::kNaN;
}

RecordedFlight::AutopilotStatus LogReference::autopilot_status() const {
  return status_.latest() != nullptr ? *status_.latest() : RecordedFlight::AutopilotStatus{t_};
}

// ---------------------------------------------------------------------------------------------
// Filtering

namespace {

hybrid::Imm<ImuModel> make_imm(const LogCalibration& calibration, const LogEvaluationSettings& settings) {
  const ImuModel model(calibration.model);
  hybrid::ImmOptions options = settings.imm;
  options.consistency_memory = settings.consistency_window / calibration.model.nominal_dt;
  options.unexplained_ratio = settings.unexplained_ratio;
  return hybrid::Imm<ImuModel>(model, options, model.transition_matrix(), model.initial_probabilities(),
                               calibration.x0, calibration.P0);
}

}  // namespace

/// The rows the state is measured by (the others are evidence rows with zero H).
constexpr int kStateRows = kRangeD + 1;

LogFilter::LogFilter(const LogCalibration& calibration, const LogEvaluationSettings& settings)
    : settings_(settings), calibration_(calibration), imm_(make_imm(calibration, settings)) {
  for (const TestRatioGroup& group : kTestRatioGroups)
    for (int row = group.first; row <= group.last; ++row)
      row_gate_[static_cast<std::size_t>(row)] = calibration.gates.*group.gate;
  last_reading_t_.fill(-std::numeric_limits<double>::infinity());
  y_.setConstant(multicopter::kNaN);
}

bool LogFilter::evidence_holds(int status, double t) const {
  const auto& anomaly = imm_.model().observation(status - 1);
  for (int row = kGpsReport; row < kMeasurementDim; ++row)
    if (anomaly.suspect[row] && t - last_reading_t_[row] <= settings_.hold_window) return true;
  const auto& window = nis_window_[static_cast<std::size_t>(status - 1)];
  if (window.empty()) return false;
  double sum = 0.0;
  for (const auto& [time, nis] : window) sum += nis;
  return sum / static_cast<double>(window.size()) >= settings_.hold_ratio;
}

void LogFilter::place_range_reading(double t, double prior_down) {
  double& y = y_[kRangeD];
  if (std::isnan(y)) return;
  const bool rejected_long =
      !std::isnan(range_rejected_since_) && t - range_rejected_since_ >= calibration_.range_aid.reset_time;
  if (std::isnan(terrain_down_) || rejected_long) {
    terrain_down_ = prior_down - y;
    range_rejected_since_ = multicopter::kNaN;
  }
  y += terrain_down_;
}

const TestRatios& LogFilter::step(const LogReadings& readings, const std::string& flight) {
  ImuModel& model = imm_.model();
  y_ = readings.y;
  if (readings.gps != nullptr && settings_.gps_noise_from_receiver)
    model.set_gps_accuracy(readings.gps->eph, readings.gps->epv, readings.gps->sacc);
  model.set_input_noise(readings.accel_noise, readings.gyro_noise);
  model.set_speed(imm_.mean().segment<2>(kVn).norm());
  if (!std::isnan(readings.range_distance)) model.set_range(readings.range_distance);
  model.set_step_length(settings_.noise_scales_with_step ? readings.u.dt : model.settings().nominal_dt);

  // Test ratios against the fused estimate's one-step prediction (the EKF's own, healthy mode),
  // PX4 convention: r^2 / (gate^2 S) per row, the largest of each group.
  const ImuModel::ObservationType& healthy = model.observation(kHealthy);  // R changes with the GPS
  ImuModel::State prior = imm_.mean();
  ImuModel::StateCovariance prior_P = imm_.covariance();
  hybrid::ekf_predict(model, kHealthy, readings.u, prior, prior_P);
  place_range_reading(readings.t, prior[kPd]);
  std::array<double, kMeasurementDim> ratio;
  for (int i = 0; i < kMeasurementDim; ++i) {
    ratio[i] = multicopter::kNaN;
    const double y = y_[i];
    if (std::isnan(y)) continue;
    const double since = readings.t - last_reading_t_[i];
    last_reading_t_[i] = readings.t;
    const double gate = row_gate_[static_cast<std::size_t>(i)];
    if (gate == 0.0) continue;  // a row without a test ratio
    double r = y - healthy.H.row(i).dot(prior);
    if (healthy.angular[i]) r = wrap_to_pi(r);
    const double S = healthy.H.row(i) * prior_P * healthy.H.row(i).transpose() + healthy.R(i, i);
    ratio[i] = r * r / (gate * gate * S);
    if (i < kStateRows) {
      // The excess innovation power, forgetting with time constant anomaly_variance_time.
      const double keep = std::exp(-std::min(since, 1e6) / settings_.anomaly_variance_time);
      excess_[i] = keep * excess_[i] + (1.0 - keep) * (r * r - S);
      for (int status = 2; status <= multicopter::kHealthStatusCount; ++status)
        if (model.observation(status - 1).suspect[i])
          nis_window_[static_cast<std::size_t>(status - 1)].emplace_back(readings.t, r * r / S);
    }
  }
  // A range reading outside its gate is left out (a spike, or terrain that is not flat).
  if (ratio[kRangeD] > 1.0) {
    y_[kRangeD] = multicopter::kNaN;
    if (std::isnan(range_rejected_since_)) range_rejected_since_ = readings.t;
  } else if (!std::isnan(ratio[kRangeD])) {
    range_rejected_since_ = multicopter::kNaN;
  }
  for (auto& window : nis_window_)
    while (!window.empty() && readings.t - window.front().first > settings_.hold_window) window.pop_front();
  if (settings_.estimate_anomaly_variance)
    for (int row = 0; row < kStateRows; ++row)
      model.set_anomaly_variance(row, std::max(model.anomaly_variance_setting(row), excess_[row]));
  for (std::size_t g = 0; g < kTestRatioGroups.size(); ++g) {
    double largest = multicopter::kNaN;
    for (int i = kTestRatioGroups[g].first; i <= kTestRatioGroups[g].last; ++i)
      if (!std::isnan(ratio[i])) largest = std::isnan(largest) ? ratio[i] : std::max(largest, ratio[i]);
    ratios_[g] = largest;
  }

  const hybrid::FilterStatus result = imm_.step(readings.u, y_);
  if (result != hybrid::FilterStatus::ok)
    throw NumericalError(flight + ": IMM failed at t = " + std::to_string(readings.t) +
                         " s: " + std::string(hybrid::to_string(result)));

  mixture_.clear();
  for (int j = 0; j < kModeCount; ++j) {
    const double mu = imm_.mode_probabilities()[j];
    mixture_.add(mu, imm_.mode_mean(j).segment<3>(kPn),
                 imm_.uncertainty_scale() * imm_.mode_covariance(j).block<3, 3>(kPn, kPn));
    statuses_.probabilities[j] = mu;  // one mode per status
  }
  // The verdict: the IMM's recognised status, or the status held while its evidence lasts.
  constexpr int kHealthyStatus = static_cast<int>(multicopter::HealthStatus::healthy);
  int recognised = imm_.recognised_mode() + 1;
  if (recognised <= kHealthyStatus && held_ > kHealthyStatus && settings_.hold_ratio > 0.0 &&
      evidence_holds(held_, readings.t))
    recognised = held_;
  held_ = statuses_.recognised = recognised;
  return ratios_;
}

// ---------------------------------------------------------------------------------------------
// The evaluation: the stages wired, and the records.

/// The seed of a log's predictions (a log has no seed of its own): the same log gives the same H_N.
constexpr std::uint64_t kPredictionSeed = 1;
/// The shortest time over which the setpoint's velocity is taken [s] ([choice]): the prediction
/// moves the setpoint on at that velocity, as the autopilot's trajectory does, and flies the
/// vehicle's velocity relative to it (the autopilot feeds the setpoint's velocity forward). Logs
/// may hold their setpoints about a second (px4_fmuv3_quad_mission_rtl: 0.8 s), so 2 s spans two.
constexpr double kSetpointVelocityTime = 2.0;

LogEvaluation evaluate_recorded_flight(const RecordedFlight& flight, const LogEvaluationSettings& settings,
                                       const std::function<void(const LogStep&)>& on_step) {
  const LogCalibration calibration = calibrate(flight, settings);
  LogStepAssembler assembler(flight, calibration, settings);
  LogReference reference(flight, calibration, settings);
  LogFilter filter(calibration, settings);
  FlightEvaluator evaluator(settings.health_set, settings.window);

  LogSummary summary;
  summary.notes = calibration.notes;
  summary.nominal_dt = calibration.model.nominal_dt;
  summary.t_start = flight.imu[calibration.first_imu].t;
  std::array<long, kTestRatioCount> ratio_count{}, ratio_above{};
  std::map<std::string, long> sources;

  EnvelopeMonitor envelope(calibration.envelope);
  multicopter::TrackingPredictor predictor(settings.forecast, settings.health_set, flight.position_loop,
                                           settings.hold_std);
  if (settings.forecast.enabled()) summary.notes.push_back("position loop for the prediction: " + flight.position_loop_source);
  std::array<multicopter::KinematicEstimate, kModeCount> modes;
  // The setpoint's velocity, over the last kSetpointVelocityTime or more while its source stays.
  double setpoint_t = multicopter::kNaN;
  Vector3 setpoint_then = Vector3::Zero();
  std::string setpoint_source;
  Vector3 setpoint_velocity = Vector3::Zero();
  LogStep step;
  LogReadings readings;
  StepTimer timer;  // a step's cost: from assembling its readings to its H
  timer.start();
  while (assembler.next(filter.mean(), readings)) {
    throw_if_interrupted();
    // The envelope first (the tilt of the autopilot, else of the last estimate): outside it the
    // model does not hold, and the filter is held where it was.
    const bool autopilot_attitude = !std::isnan(readings.autopilot_roll);
    const double roll = autopilot_attitude ? readings.autopilot_roll : filter.mean()[kRoll];
    const double pitch = autopilot_attitude ? readings.autopilot_pitch : filter.mean()[kPitch];
    const bool outside =
        envelope.step(readings.t, readings.u.specific_force, roll, pitch, readings.motors_killed) &&
        settings.use_envelope;
    TestRatios ratios;
    ratios.fill(multicopter::kNaN);
    if (!outside) ratios = filter.step(readings, flight.name);
    const auto& imm = filter.imm();
    multicopter::StatusEstimate statuses = filter.statuses();
    if (outside) statuses.recognised = multicopter::kOutOfEnvelope;
    step.t = readings.t;
    step.mean = imm.mean();
    step.mean[kYaw] = wrap_to_pi(step.mean[kYaw]);
    for (int i = 0; i < 3; ++i) step.position_std[i] = std::sqrt(imm.covariance()(kPn + i, kPn + i));
    for (int j = 0; j < kModeCount; ++j) step.mu[j] = statuses.probabilities[j];
    step.mode_id = statuses.recognised;
    const ImuModel::Measurement& used = outside ? readings.y : filter.measurement();
    for (int i = 0; i < kMeasurementDim; ++i) step.y[i] = used[i];
    step.test_ratio = ratios;

    reference.advance(readings.t);
    step.reference = reference.centre(step.reference_source);
    step.autopilot_position = reference.autopilot_position();
    step.autopilot_position_t = reference.autopilot_position_time();
    step.flight_mode = reference.flight_mode();
    step.armed = reference.armed();
    step.autopilot = reference.autopilot_status();

    EvaluatedStep evaluated;
    evaluated.t = readings.t;
    evaluated.mixture = &filter.position_mixture();
    evaluated.position = imm.mean().segment<3>(kPn);
    evaluated.statuses = &statuses;
    evaluated.centre = step.reference;
    const HealthOfStep health = evaluator.add(evaluated);
    timer.stop();
    timer.record();
    if (step.reference_source != setpoint_source) {
      setpoint_t = readings.t;
      setpoint_then = step.reference;
      setpoint_source = step.reference_source;
      setpoint_velocity.setZero();
    } else if (readings.t - setpoint_t >= kSetpointVelocityTime) {
      setpoint_velocity = (step.reference - setpoint_then) / (readings.t - setpoint_t);
      setpoint_t = readings.t;
      setpoint_then = step.reference;
    }
    if (predictor.due(readings.t)) {  // outside the step's timer: it would run beside the filter
      for (int j = 0; j < kModeCount; ++j) {
        modes[j].weight = imm.mode_probabilities()[j];
        modes[j].mean << imm.mode_mean(j).segment<3>(kPn), imm.mode_mean(j).segment<3>(kVn) - setpoint_velocity;
        const multicopter::ImuModel::StateCovariance P = imm.uncertainty_scale() * imm.mode_covariance(j);
        modes[j].covariance << P.block<3, 3>(kPn, kPn), P.block<3, 3>(kPn, kVn), P.block<3, 3>(kVn, kPn),
            P.block<3, 3>(kVn, kVn);
      }
      step.H_pred = predictor.predict(readings.t, modes, step.reference, Random::derive_seed(kPredictionSeed, step.k));
    }
    step.H = health.H;
    step.H_threshold = health.H_threshold;
    on_step(step);

    ++sources[step.reference_source];
    for (std::size_t r = 0; r < ratios.size(); ++r) {
      if (std::isnan(ratios[r])) continue;
      ++ratio_count[r];
      if (ratios[r] > 1.0) ++ratio_above[r];
      summary.max_test_ratio[r] = std::max(summary.max_test_ratio[r], ratios[r]);
    }
    ++step.k;
    timer.start();
  }
  summary.step_time = timer.summary(summary.nominal_dt);

  FlightEvaluation evaluation = evaluator.evaluation();
  summary.steps = evaluation.summary.steps;
  summary.t_end = assembler.last_time();
  summary.accel_noise = readings.accel_noise;  // the last step's (the leading estimate at the end)
  summary.gyro_noise = readings.gyro_noise;
  summary.mag_reference = assembler.mag_reference();
  summary.time_fraction_recognised = evaluation.summary.recognised_share;
  summary.mean_mu = evaluation.summary.mean_status_probability;
  summary.mean_H = evaluation.summary.mean_H;
  for (std::size_t r = 0; r < ratio_count.size(); ++r)
    summary.fraction_test_ratio_above_1[r] = ratio_count[r] ? static_cast<double>(ratio_above[r]) / ratio_count[r] : 0.0;
  const double n = static_cast<double>(summary.steps);
  for (const auto& [source, count] : sources) {
    if (!summary.reference_sources.empty()) summary.reference_sources += ", ";
    summary.reference_sources += source + " " + std::to_string(static_cast<int>(std::lround(100.0 * count / n))) + "%";
  }
  return {summary, std::move(evaluation.interval_health)};
}

}  // namespace copterhealth::evaluation
