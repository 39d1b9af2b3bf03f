// Health evaluation of a recorded real flight (docs/real-flights.md): an IMM over the IMU-driven
// model (multicopter/imu_model.hpp) stepped at every IMU sample, with the GPS, barometer and
// magnetometer readings that arrived since the previous step, the health degree H around a
// reference point, and per-sensor innovation test ratios in the PX4 convention.
//
// The evaluation runs in named stages: the topic mapping (io/: a log's topics -> a
// RecordedFlight), the calibration (what is fixed before the first step), the step assembly
// (each IMU sample and the readings that came with it), the reference (the health set's
// centre), the filtering (the IMM and the test ratios), and the flight evaluation shared with
// every other flight (flight_evaluation.hpp), whose results the records carry. This layer knows
// nothing of files.
#pragma once

#include <array>
#include <cstddef>
#include <deque>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "copterhealth/core/step_time.hpp"
#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/health/health_set.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/hybrid/options.hpp"
#include "copterhealth/multicopter/imu_model.hpp"
#include "copterhealth/multicopter/recorded_flight.hpp"

namespace copterhealth::evaluation {

using multicopter::RecordedFlight;

/// The gates of the test ratios, PX4's defaults (EKF2_GPS_P_GATE, EKF2_GPS_V_GATE,
/// EKF2_BARO_GATE, EKF2_HDG_GATE, EKF2_RNG_GATE): ratio = r^2 / (gate^2 S); above 1 the
/// autopilot would reject. The range row's reading is rejected there (RangeAid).
struct TestRatioGates {
  double gps_position = 5.0;
  double gps_velocity = 5.0;
  double baro = 5.0;
  double heading = 2.6;
  double range = 5.0;  // a log's EKF2_RNG_GATE when logged
  /// Ours, not PX4's (it has no such ratios): the field-strength row crosses 1 at a change of
  /// |B| by 3 mag_strength_std; the accuracy row at eph = 0.7 m * exp(4 * 0.36) = 3.0 m, PX4's
  /// EKF2_REQ_EPH default (the autopilot's pre-flight horizontal accuracy check).
  double mag_strength = 3.0;
  double gps_accuracy = 4.0;
};

/// A test ratio: the largest ratio of a group of measurement rows (PX4's convention: one ratio
/// per check), with the gate of those rows.
struct TestRatioGroup {
  std::string_view name;  // test_ratio_<name> in flight.csv, test_ratio_names in summary.json
  multicopter::imu::MeasurementIndex first, last;  // the rows first..last
  double TestRatioGates::*gate;
};

inline constexpr std::array<TestRatioGroup, 8> kTestRatioGroups = {{
    {"gps_pos", multicopter::imu::kGpsN, multicopter::imu::kGpsE, &TestRatioGates::gps_position},
    {"gps_vel", multicopter::imu::kGpsVn, multicopter::imu::kGpsVd, &TestRatioGates::gps_velocity},
    {"gps_hgt", multicopter::imu::kGpsD, multicopter::imu::kGpsD, &TestRatioGates::gps_position},
    {"baro", multicopter::imu::kBaroD, multicopter::imu::kBaroD, &TestRatioGates::baro},
    {"mag", multicopter::imu::kHeading, multicopter::imu::kHeading, &TestRatioGates::heading},
    {"mag_strength", multicopter::imu::kMagStrength, multicopter::imu::kMagStrength, &TestRatioGates::mag_strength},
    {"gps_accuracy", multicopter::imu::kGpsAccuracy, multicopter::imu::kGpsAccuracy, &TestRatioGates::gps_accuracy},
    {"range", multicopter::imu::kRangeD, multicopter::imu::kRangeD, &TestRatioGates::range},
}};
inline constexpr int kTestRatioCount = static_cast<int>(kTestRatioGroups.size());
using TestRatios = std::array<double, kTestRatioCount>;

/// A downward range finder as a height aid (docs/real-flights.md, "Range finder"): its distance
/// d, levelled with the tilt (the autopilot's when logged and tilt_from_autopilot, else ours),
/// is a down position over terrain taken as flat, p_D = terrain_D - d cos(roll) cos(pitch).
/// terrain_D is set from the prior estimate at the first reading used, and set again when the
/// readings have been rejected by the range gate (TestRatioGates::range) for reset_time: the
/// terrain changed under the vehicle. PX4's range-aid height limit is the default (a log's own
/// EKF2_RNG_A_HMAX when logged). Its speed limit (EKF2_RNG_A_VMAX) is not applied: without GPS
/// our speed is dead-reckoned and grows, and the limit would drop the height aid exactly when
/// it is needed; the gate stands guard over uneven terrain instead.
struct RangeAid {
  bool use = true;
  /// The log's EKF2_RNG_NOISE, _SFE, _GATE and _A_HMAX replace the defaults of
  /// model.range_noise, model.range_scale_error, gates.range and max_height (a --set of any of
  /// them turns this off).
  bool parameters_from_log = true;
  double max_height = 35.0;   // [m] levelled distance above which a reading is not used (EKF2_RNG_A_HMAX)
  double max_tilt_deg = 45.0; // [deg] ours: beyond it the beam leaves the terrain under the vehicle
  double reset_time = 1.0;    // [s] ours: rejected this long, the terrain's height is taken anew
};

/// Where the numbers the evaluation takes from the log itself come from.
enum class CalibrationSource {
  /// Causal: each step uses only the data up to its time. The input noises are estimated from
  /// the IMU samples so far, forgetting with time constant input_noise_time; the median IMU
  /// step from the intervals before the first step; B_ref from the first readings as they
  /// arrive.
  leading,
  /// The whole log, the fault included: the input noises and the median step of every IMU
  /// sample (not causal; kept for comparison).
  whole_log,
};

/// The report checks of one sensor (docs/real-flights.md, "Report evidence"; our choices).
struct ReportChecks {
  /// Readings that stop: none for longer than max(timeout_min, timeout_intervals x the sensor's
  /// nominal interval, the median of its first nominal_intervals intervals).
  double timeout_min = 1.5;  // [s]
  double timeout_intervals = 4.0;
  int nominal_intervals = 10;
  /// Readings that repeat: at least stuck_readings identical readings in a row, spanning at
  /// least stuck_min_s.
  int stuck_readings = 5;
  double stuck_min_s = 1.0;  // [s]
};

/// The GPS receiver's own checks beyond the autopilot's requirements (RecordedFlight::
/// GpsRequirements): ours, as the autopilots set none in flight.
struct ReceiverChecks {
  double jamming_indicator = 80.0;  // fails above (0-255; the shared clean logs stay <= 9)
  double jamming_state = 2.0;       // fails at or above (2 warning, 3 critical)
  /// noise_per_ms fails above this factor times its median over the first noise_reports reports.
  double noise_factor = 2.0;
  int noise_reports = 10;
  /// Position drift: over the fixes of the last drift_window, the position change less the
  /// integral of the reported velocity, per second, fails above drift_factor x the autopilot's
  /// EKF2_REQ_HDRIFT (horizontal) or EKF2_REQ_VDRIFT (vertical), or above the fix's eph (epv)
  /// per window length where that is larger: a receiver is held to its own reported accuracy. PX4 checks it on the ground,
  /// standing still; in flight we allow twice as much (the shared clean logs reach 0.12 m/s
  /// horizontally and 0.26 m/s vertically over 5 s). Only fixes with a reported eph are checked:
  /// the ArduPilot log's receiver, which reports none, drifts from its ground speed and course by
  /// 0.10 m/s (median) to 0.45 m/s (95th percentile). The drift must show over the whole
  /// window and over its latter half (the same limits): a burst of noise or a step that has
  /// ended then lets go of the check half a window after it, not a whole window.
  double drift_window = 5.0;  // [s]
  double drift_factor = 2.0;
};

/// The drift check of ReceiverChecks over the 3D fixes: the reported positions against the
/// integral of the reported velocities.
class DriftMonitor {
 public:
  DriftMonitor(const RecordedFlight::GpsRequirements& requirements, const ReceiverChecks& checks)
      : requirements_(&requirements), checks_(&checks) {}
  /// The severity of a fix (NaN: passes, or no full window yet).
  double severity(const RecordedFlight::Gps& fix);

 private:
  const RecordedFlight::GpsRequirements* requirements_;
  const ReceiverChecks* checks_;
  std::deque<RecordedFlight::Gps> window_;
};

/// The flight envelope the log model holds in (docs/real-flights.md, "Out of envelope").
struct EnvelopeLimits {
  /// Tilt beyond this for tilt_time: PX4's failure detector (FD_FAIL_R, FD_FAIL_P 60 deg;
  /// FD_FAIL_R_TTRI, FD_FAIL_P_TTRI 0.3 s), read from the log's parameters where present.
  double max_tilt_deg = 60.0;
  bool tilt_from_log = true;  // the log's FD_FAIL_R / FD_FAIL_P (the smaller) when logged
  double tilt_time = 0.3;     // [s]
  /// Free fall: |specific force| below this for free_fall_time (PX4's land detector,
  /// LNDMC_FFALL_THR 2 m/s^2, LNDMC_FFALL_TTRI 0.3 s).
  double free_fall = 2.0;       // [m/s^2]
  double free_fall_time = 0.3;  // [s]
  /// Impact: the mean |specific force| of the IMU samples of the last impact_window above this
  /// (ours: 5 g over 50 ms; single samples of a vibrating airframe reach 4-11 g in the shared
  /// logs, their 50 ms means stay below 4 g in flight).
  double impact = 5.0 * 9.80665;  // [m/s^2]
  double impact_window = 0.05;    // [s]
  /// Motors killed by the autopilot (kill switch, termination) count as out of envelope.
  bool motors_killed = true;
  /// The verdict lasts until this long after the last sample outside the envelope (ours).
  double hold = 2.0;  // [s]
};

/// Watches the envelope: the tilt (the autopilot's attitude when a sample is at most 0.5 s old,
/// else the estimate's) and the IMU's specific force.
class EnvelopeMonitor {
 public:
  explicit EnvelopeMonitor(const EnvelopeLimits& limits) : limits_(&limits) {}
  /// One IMU sample at t with the roll and pitch of that time and whether the motors are
  /// killed; true while out of envelope.
  bool step(double t, const Vector3& specific_force, double roll, double pitch, bool motors_killed);

 private:
  const EnvelopeLimits* limits_;
  std::deque<std::pair<double, double>> recent_force_;  // (t, |f|) of the last impact_window
  double recent_force_sum_ = 0.0;
  double tilted_since_ = multicopter::kNaN, falling_since_ = multicopter::kNaN;
  double last_outside_ = -std::numeric_limits<double>::infinity();
};

/// The observation policy of a log evaluation: inflate, so that a suspect row keeps
/// contributing at R + V (navigating through a fault; the other policies drop it from the update).
inline constexpr hybrid::ObservationPolicy kLogPolicy = hybrid::ObservationPolicy::inflate;

struct LogEvaluationSettings {
  multicopter::ImuModelSettings model;     // nominal_dt is replaced by the log's median IMU step
  /// accel_noise and gyro_noise from the log: the largest per-axis standard deviation of the
  /// logged samples' sample-to-sample changes / sqrt 2 (vibration included), floored by the
  /// model settings' values. Off when the user sets either noise.
  bool input_noise_from_log = true;
  CalibrationSource calibration = CalibrationSource::leading;
  /// [s] The leading calibration's forgetting of the input noises (exponential weights
  /// exp(-age / input_noise_time)): long against a manoeuvre, short against a flight, so that
  /// the in-flight vibration replaces that of the ground within a minute.
  double input_noise_time = 30.0;
  /// The fewest IMU intervals the leading calibration estimates from: the evaluation starts no
  /// earlier than this many intervals into the log, and the input noises stay at the model
  /// settings' values until as many intervals have been seen.
  int calibration_intervals = 10;
  hybrid::ImmOptions imm = hybrid::modified_imm_options(kLogPolicy);
  /// V of each state row (GPS, barometer, heading) from the data: the larger of its setting and
  /// the row's excess innovation power r^2 - S against the fused prediction, averaged over its
  /// readings with exponential forgetting of time constant anomaly_variance_time. Off: V is
  /// the setting.
  bool estimate_anomaly_variance = true;
  double anomaly_variance_time = 2.0;  // [s]
  /// A recognised anomaly status holds, while the IMM falls back to healthy or none, as long as
  /// its sensor's evidence over the last hold_window seconds supports it: a mean normalised
  /// innovation squared r^2 / S of its readings there of at least hold_ratio (healthy readings
  /// average 1: a windowed chi-square test), or a report on its report row. 0: no hold.
  double hold_ratio = 3.0;
  double hold_window = 1.0;  // [s]
  /// Self-awareness of the IMM (docs/imm.md, "Self-awareness"): the consistency window [s] (in
  /// steps of the log's median IMU interval) and the mean normalised innovation squared per
  /// degree of freedom above which no mode explains the data (0: never).
  double consistency_window = 1.0;
  double unexplained_ratio = 2.0;
  /// [choice] eps = 2 m around the setpoint (the reference, docs/real-flights.md).
  health::HealthSet health_set{health::Region::ball, 2.0, health::CentreSource::setpoint};
  double window = 5.0;                     // [s] interval health window
  /// The predicted health (health.horizons, health.prediction_interval,
  /// health.prediction_particles) with the autopilot's position loop of the log
  /// (multicopter::TrackingPredictor) and its position-hold standard deviation health.hold_std
  /// [m] ([choice], docs/health-prediction.md).
  health::ForecastSettings forecast;
  double hold_std = 0.25;
  TestRatioGates gates;
  RangeAid range_aid;
  /// [s] The GPS receiver's latency: a fix logged at t_fix measured the position at t_fix -
  /// gps_delay, and the step at t takes it as position + v (t - t_fix + gps_delay), v our
  /// velocity. 0 by default: the fix is carried from its own time to the step's only. PX4
  /// allows 110 ms (EKF2_GPS_DELAY), but the fix's velocity is as old as its position, and
  /// carrying the position alone made the clean logs' GPS innovations 3-9 times larger
  /// (docs/real-flights.md); a consistent compensation fuses the fix at its own time.
  double gps_delay = 0.0;
  double setpoint_max_age = 1.0;           // [s] an older setpoint no longer counts
  double max_step = 0.5;                   // [s] a longer IMU gap is integrated as this long
  std::optional<double> declination_override_deg;
  /// Level the magnetometer with the autopilot's roll and pitch (vehicle_attitude, when a
  /// sample is at most 0.5 s old) instead of our estimate's: a log's IMU may be logged at a few
  /// Hz only, and our roll and pitch then carry errors of 0.1-0.2 rad (docs/real-flights.md).
  bool tilt_from_autopilot = true;
  /// Q of each step for that step's own length (ImuModel::set_step_length); off: every step
  /// gets the Q of the median step.
  bool noise_scales_with_step = true;
  /// The field-strength row (compass status) and the receiver-accuracy row (GPS status); off:
  /// those rows are never filled (no reading).
  bool use_mag_strength = true;
  /// The GPS rows' noise from the receiver's own accuracy (as PX4's EKF does): std =
  /// max(nominal, eph) horizontally, max(nominal, epv) vertically, max(nominal, sacc) for the
  /// velocity. Off: always the nominal std (the model settings).
  bool gps_noise_from_receiver = true;
  /// The receiver-accuracy row (ln(eph / eph_nominal)); off by default: every good fix there
  /// speaks for healthy, which hid GPS anomalies, and the GPS report row now holds the receiver
  /// to the autopilot's requirements (eph among them) instead.
  bool use_gps_accuracy = false;
  /// B_ref of the field-strength row: the mean |B| of the first this many magnetometer
  /// readings from the start of the evaluation.
  int mag_reference_samples = 5;
  /// The report rows (gps_report, baro_report, mag_report); off: never filled.
  bool use_reports = true;
  ReportChecks reports;
  ReceiverChecks receiver;
  /// The out-of-envelope verdict (mode_id S + 1); off: never given.
  bool use_envelope = true;
  EnvelopeLimits envelope;
};

// ---------------------------------------------------------------------------------------------
// Calibration: what the evaluation fixes from the flight before its first step.

struct LogCalibration {
  multicopter::ImuModelSettings model;  // the settings' model with the log's step and input noises
  EnvelopeLimits envelope;              // the settings' limits with the log's tilt limit
  TestRatioGates gates;                 // the settings' gates with the log's range gate
  RangeAid range_aid;                   // the settings' range aid with the log's limits
  double declination = 0.0;             // [rad], the log's or the settings' override
  /// The first IMU sample evaluated: at or after the first GPS fix, and (leading calibration)
  /// at least calibration_intervals samples into the log.
  std::size_t first_imu = 0;
  multicopter::ImuModel::State x0;      // the initial state and its covariance
  multicopter::ImuModel::StateCovariance P0;
  double baro_offset = 0.0;             // baro_D = baro_offset - barometric altitude [m]
  /// B_ref of the field-strength row [gauss]: the mean |B| of the first mag_reference_samples
  /// readings from the start (the leading calibration builds the same mean reading by reading).
  double mag_reference = 0.0;
  std::vector<std::string> notes;       // the flight's notes and what the calibration chose
};

/// The calibration of `flight` under `settings`. InputError when a required series is empty or
/// no IMU sample follows the first GPS fix.
LogCalibration calibrate(const RecordedFlight& flight, const LogEvaluationSettings& settings);

/// Per axis (accelerometer x y z, gyroscope x y z) the standard deviation of successive
/// differences / sqrt 2 of the samples added so far: the white part of the logged input
/// samples. With a finite forgetting time the differences are weighted by exp(-age / time)
/// (West's weighted incremental mean and variance); infinite: all alike.
class InputNoiseEstimate {
 public:
  explicit InputNoiseEstimate(double forgetting_time = std::numeric_limits<double>::infinity())
      : forgetting_time_(forgetting_time) {}
  void add(const RecordedFlight::Imu& sample);
  long intervals() const { return intervals_; }
  Vector<6> value() const;  // zero with fewer than two intervals

 private:
  double forgetting_time_;
  std::optional<RecordedFlight::Imu> previous_;
  double weight_ = 0.0;
  Vector<6> mean_ = Vector<6>::Zero(), spread_ = Vector<6>::Zero();  // weighted mean, sum of squares
  long intervals_ = 0;
};

/// InputNoiseEstimate over every sample of `imu`.
Vector<6> input_sample_noise(const std::vector<RecordedFlight::Imu>& imu);

/// Median of successive differences of the IMU times (0 with fewer than two samples).
double median_step(const std::vector<RecordedFlight::Imu>& imu);

// ---------------------------------------------------------------------------------------------
// Step assembly: each IMU sample with the readings that arrived since the previous one.

/// What one step of the log gives the filter.
struct LogReadings {
  double t = 0.0;
  multicopter::ImuInput u;                    // the IMU sample, dt since the previous step
  multicopter::ImuModel::Measurement y;       // the readings (NaN: none this step)
  const RecordedFlight::Gps* gps = nullptr;   // the fix behind the GPS rows, when fresh
  double accel_noise = 0.0, gyro_noise = 0.0;  // the input noises of this step's Q
  /// The autopilot's roll and pitch at the step (NaN: no sample at most 0.5 s old).
  double autopilot_roll = multicopter::kNaN, autopilot_pitch = multicopter::kNaN;
  bool motors_killed = false;  // the autopilot's latest word
  /// The range finder's distance [m] behind y[kRangeD] (NaN: no reading used this step); that
  /// row holds -d cos(roll) cos(pitch), the down position over the terrain, until the filter
  /// adds the terrain's height.
  double range_distance = multicopter::kNaN;
};

/// A time-sorted series walked forward: `advance(t)` moves past every sample at or before t
/// and returns how many it passed (the last ones of `passed()`); `latest()` is the last sample
/// passed.
template <class Sample>
class SeriesCursor {
 public:
  explicit SeriesCursor(const std::vector<Sample>& samples) : samples_(&samples) {}
  std::size_t advance(double t) {
    const std::size_t before = next_;
    while (next_ < samples_->size() && (*samples_)[next_].t <= t) ++next_;
    return next_ - before;
  }
  const Sample* latest() const { return next_ == 0 ? nullptr : &(*samples_)[next_ - 1]; }
  /// The `count` samples passed last, oldest first, and the sample before them (nullptr: none).
  std::span<const Sample> passed(std::size_t count) const {
    return std::span<const Sample>(samples_->data() + (next_ - count), count);
  }
  const Sample* before_passed(std::size_t count) const {
    return next_ > count ? &(*samples_)[next_ - count - 1] : nullptr;
  }

 private:
  const std::vector<Sample>* samples_;
  std::size_t next_ = 0;
};

/// The report checks of one sensor's readings: readings that stop and readings that repeat.
class ReportMonitor {
 public:
  explicit ReportMonitor(const ReportChecks& checks) : checks_(&checks) {}
  /// A reading at t, identical to the previous one or not.
  void reading(double t, bool identical);
  /// What the readings up to step time t show: a severity >= 1 (1 + ln of how far a check is
  /// exceeded), NaN when nothing. A stopped sensor is reported once per nominal interval.
  double severity(double t, bool reading_this_step);
  /// Whether the last readings are stuck (the repeat check fails).
  bool stuck() const {
    return identical_run_ >= checks_->stuck_readings && last_t_ - run_start_t_ >= checks_->stuck_min_s;
  }
  /// Whether the last reading repeats the one before it: it carries no new measurement, stuck
  /// or not yet (fusing it again would count one measurement twice).
  bool repeated() const { return identical_run_ > 1; }

 private:
  const ReportChecks* checks_;
  double last_t_ = multicopter::kNaN;
  std::vector<double> first_intervals_;
  double nominal_interval_ = multicopter::kNaN;
  int identical_run_ = 1;
  double run_start_t_ = 0.0;
  double last_stale_report_t_ = -std::numeric_limits<double>::infinity();
};

/// The receiver's checks of one report: the autopilot's requirements and ours. A severity
/// >= 1 (1 + ln of the largest ratio of a value to its limit), NaN when every check passes.
class ReceiverMonitor {
 public:
  ReceiverMonitor(const RecordedFlight::GpsRequirements& requirements, const ReceiverChecks& checks)
      : requirements_(&requirements), checks_(&checks) {}
  double severity(const RecordedFlight::GpsReceiver& report);

 private:
  const RecordedFlight::GpsRequirements* requirements_;
  const ReceiverChecks* checks_;
  std::vector<double> first_noise_;
  double noise_reference_ = multicopter::kNaN;
};

class LogStepAssembler {
 public:
  LogStepAssembler(const RecordedFlight& flight, const LogCalibration& calibration,
                   const LogEvaluationSettings& settings);
  /// The next step, false after the last IMU sample. `estimate`: the fused estimate after the
  /// previous step, whose roll and pitch level the compass when the autopilot's are not at hand.
  bool next(const multicopter::ImuModel::State& estimate, LogReadings& out);
  /// The time of the last step (the start's IMU sample before the first).
  double last_time() const { return t_previous_; }
  /// B_ref of the field-strength row so far (0 before the first magnetometer reading).
  double mag_reference() const;

 private:
  /// Passes the readings the cursors just passed to the report monitors.
  void note_readings(std::size_t gps, std::size_t baro, std::size_t magnetometer);
  /// The input noises for the step after the IMU samples seen so far.
  void input_noises(double& accel, double& gyro) const;

  const RecordedFlight& flight_;
  const LogCalibration& calibration_;
  const LogEvaluationSettings& settings_;
  std::size_t next_imu_;
  double t_previous_;
  SeriesCursor<RecordedFlight::Gps> gps_;
  SeriesCursor<RecordedFlight::Scalar> baro_;
  SeriesCursor<RecordedFlight::Triple> magnetometer_;
  SeriesCursor<RecordedFlight::Scalar> range_;
  SeriesCursor<RecordedFlight::Triple> attitude_;
  SeriesCursor<RecordedFlight::GpsReceiver> receiver_;
  SeriesCursor<RecordedFlight::Scalar> motors_killed_;
  ReportMonitor gps_report_, baro_report_, mag_report_;
  ReceiverMonitor receiver_report_;
  DriftMonitor drift_report_;
  InputNoiseEstimate input_noise_;  // leading calibration: the samples so far
  double drift_ = multicopter::kNaN;  // the drift check's severity over this step's fixes
  double mag_sum_ = 0.0;            // leading calibration: B_ref's readings so far
  int mag_count_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Reference: the centre of the health set, and what the autopilot said at the same time.

class LogReference {
 public:
  LogReference(const RecordedFlight& flight, const LogCalibration& calibration,
               const LogEvaluationSettings& settings);
  /// Moves to time t.
  void advance(double t);
  /// pM(t), axis by axis (settings.health_set.centre): the setpoint, else the autopilot's
  /// estimate, each at most setpoint_max_age old, else the start. `sources` gets one letter per
  /// axis: S setpoint, A autopilot estimate, H hold.
  Vector3 centre(std::string& sources) const;
  /// The autopilot's latest position estimate (NaN before any) and its log time, and its
  /// innovation checks.
  Vector3 autopilot_position() const;
  double autopilot_position_time() const;
  RecordedFlight::AutopilotStatus autopilot_status() const;
  /// The autopilot's latest flight mode number and armed state (NaN before any).
  double flight_mode() const;
  double armed() const;

 private:
  const LogCalibration& calibration_;
  const LogEvaluationSettings& settings_;
  double t_ = 0.0;
  SeriesCursor<RecordedFlight::Triple> setpoint_;
  SeriesCursor<RecordedFlight::Triple> autopilot_;
  SeriesCursor<RecordedFlight::AutopilotStatus> status_;
  SeriesCursor<RecordedFlight::Scalar> flight_mode_, armed_;
};

// ---------------------------------------------------------------------------------------------
// Filtering: the IMM over the log model, and the test ratios of each step's readings.

class LogFilter {
 public:
  LogFilter(const LogCalibration& calibration, const LogEvaluationSettings& settings);
  /// One step: the model takes the step's length and the fix's accuracy, the test ratios are
  /// computed against the one-step prediction of the previous fused estimate (healthy mode),
  /// then the IMM steps. NumericalError naming `flight` and t when the IMM fails.
  const TestRatios& step(const LogReadings& readings, const std::string& flight);

  const hybrid::Imm<multicopter::ImuModel>& imm() const { return imm_; }
  const multicopter::ImuModel::State& mean() const { return imm_.mean(); }
  /// The position mixture (one component per mode) and the status estimate after the step.
  const health::PositionMixture& position_mixture() const { return mixture_; }
  const multicopter::StatusEstimate& statuses() const { return statuses_; }
  /// The readings the last step used: the assembler's, with the range row over the terrain's
  /// height, or NaN when the range gate rejected it.
  const multicopter::ImuModel::Measurement& measurement() const { return y_; }

 private:
  const LogEvaluationSettings& settings_;
  const LogCalibration& calibration_;
  /// The range row of y_ from the assembler's -d cos(roll) cos(pitch) and the prior down
  /// position: over terrain_D, taken anew at the first reading and after reset_time of rejections.
  void place_range_reading(double t, double prior_down);
  /// Whether `status`'s sensor still shows its anomaly at t (the hold of a recognised status).
  bool evidence_holds(int status, double t) const;

  hybrid::Imm<multicopter::ImuModel> imm_;
  std::array<double, multicopter::imu::kMeasurementDim> row_gate_{};
  /// Per row: the excess innovation power (forgetting average of r^2 - S) and the time of its
  /// last reading.
  std::array<double, multicopter::imu::kMeasurementDim> excess_{};
  std::array<double, multicopter::imu::kMeasurementDim> last_reading_t_{};
  /// Per status (index status - 1): (t, r^2 / S) of the readings of the rows it suspects, over
  /// the last hold_window.
  std::array<std::deque<std::pair<double, double>>, multicopter::kHealthStatusCount> nis_window_;
  int held_ = 0;  // the status reported at the previous step
  multicopter::ImuModel::Measurement y_;
  double terrain_down_ = multicopter::kNaN;      // terrain_D [m]; NaN: not yet taken
  double range_rejected_since_ = multicopter::kNaN;  // the first of the current rejections
  TestRatios ratios_{};
  health::PositionMixture mixture_;
  multicopter::StatusEstimate statuses_;
};

// ---------------------------------------------------------------------------------------------
// Records: what one step and the whole flight give the output.

/// One step (flight.csv, docs/formats.md "flight.csv of a log").
struct LogStep {
  long k = 0;
  double t = 0.0;
  multicopter::ImuModel::State mean;
  Vector3 position_std;                     // sqrt of the fused covariance's position diagonal
  std::array<double, multicopter::kHealthStatusCount> mu{};  // status probabilities, in table order
  int mode_id = 0;                          // recognised status 1..S, 0 when max mu < mu_T
  double H = 1.0, H_threshold = 1.0;
  health::Forecast H_pred;                  // the latest predicted health (count 0: none yet)
  Vector3 reference;                        // pM
  std::string reference_source;             // per axis: S setpoint, A autopilot estimate, H hold
  std::array<double, multicopter::imu::kMeasurementDim> y{};  // the step's readings (NaN: none)
  /// The test ratios of kTestRatioGroups (NaN: no reading this step); the field-strength and
  /// receiver-accuracy ratios are ours, with no PX4 counterpart.
  TestRatios test_ratio{};
  RecordedFlight::AutopilotStatus autopilot;  // the latest logged values (NaN before any)
  Vector3 autopilot_position = Vector3::Constant(multicopter::kNaN);
  double autopilot_position_t = multicopter::kNaN;  // the log time of that sample
  double flight_mode = multicopter::kNaN, armed = multicopter::kNaN;  // the autopilot's, latest
};

struct LogSummary {
  long steps = 0;
  double t_start = 0.0, t_end = 0.0;
  double nominal_dt = 0.0;
  double accel_noise = 0.0, gyro_noise = 0.0;        // the input noises used
  std::array<double, multicopter::kVerdictCount> time_fraction_recognised{};  // none, 1..S, out of envelope
  std::array<double, multicopter::kHealthStatusCount> mean_mu{};
  double mean_H = 0.0;
  double mag_reference = 0.0;                         // B_ref of the field-strength row [gauss]
  TestRatios max_test_ratio{};                        // in the order of kTestRatioGroups
  TestRatios fraction_test_ratio_above_1{};
  std::string reference_sources;                      // e.g. "SSS 80%, AAA 20%"
  std::vector<std::string> notes;
  /// The CPU time of each step (readings, envelope, filter, H), against the nominal IMU step.
  StepTimeSummary step_time;
};

struct LogEvaluation {
  LogSummary summary;
  std::vector<health::IntervalHealth> interval_health;  // eq. (15) windows of settings.window
};

/// Runs the stages; `on_step` receives every step in order (streaming output and progress).
/// Throws InputError when the flight has no step (no IMU sample after the first GPS fix) and
/// NumericalError when the filter fails.
LogEvaluation evaluate_recorded_flight(const RecordedFlight& flight, const LogEvaluationSettings& settings,
                                       const std::function<void(const LogStep&)>& on_step);

}  // namespace copterhealth::evaluation
