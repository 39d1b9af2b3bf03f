// A recorded real flight as plain data: what a flight log's topics give the log evaluation
// (evaluation/log_evaluation.hpp). The readers of io/ fill it from a PX4 ULog or an ArduPilot
// DataFlash log; nothing here knows of files.
#pragma once

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "copterhealth/core/types.hpp"
#include "copterhealth/multicopter/tracking_prediction.hpp"

namespace copterhealth::multicopter {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A series of samples with a time member t, in time order (a stable sort: samples with equal
/// times keep their order).
template <class Sample>
void sort_by_time(std::vector<Sample>& series) {
  std::stable_sort(series.begin(), series.end(), [](const Sample& a, const Sample& b) { return a.t < b.t; });
}

/// Times in seconds (the log's clock), positions in a local NED frame [m] whose origin the
/// reader chose (`notes` says which).
struct RecordedFlight {
  struct Imu { double t; Vector3 specific_force; Vector3 angular_rate; };
  /// eph, epv, sacc: the receiver's own accuracy estimates (horizontal, vertical position [m],
  /// speed [m/s], standard deviations); NaN when the log has none.
  struct Gps {
    double t;
    Vector3 position;
    Vector3 velocity;
    bool velocity_valid;
    double eph;
    double epv;
    double sacc = kNaN;
  };
  /// What the GPS receiver reports about its own solution: one entry per receiver message, with
  /// or without a fix (gps holds the 3D fixes only). NaN where the log has no such field.
  struct GpsReceiver {
    double t;
    double satellites = kNaN;         // satellites used
    double fix_type = kNaN;           // 0-1 no fix, 2 2D, 3 3D, 4 and up DGPS/RTK
    double eph = kNaN, epv = kNaN;    // [m] position accuracy (standard deviations)
    double sacc = kNaN;               // [m/s] speed accuracy
    double pdop = kNaN;               // position dilution of precision
    double jamming_indicator = kNaN;  // 0 (none) - 255 (strong CW jamming), u-blox scale
    double jamming_state = kNaN;      // 0 unknown, 1 ok, 2 warning, 3 critical
    double noise_per_ms = kNaN;       // the receiver's noise level (units of the receiver)
  };
  /// The receiver's requirements a fix must meet (PX4's EKF2_REQ_*; their PX4 defaults unless
  /// the log's parameters say otherwise; `source` says which).
  struct GpsRequirements {
    double satellites = 6;  // EKF2_REQ_NSATS
    double eph = 3.0;       // EKF2_REQ_EPH [m]
    double epv = 5.0;       // EKF2_REQ_EPV [m]
    double sacc = 0.5;      // EKF2_REQ_SACC [m/s]
    double pdop = 2.5;      // EKF2_REQ_PDOP
    double hdrift = 0.1;    // EKF2_REQ_HDRIFT [m/s] (horizontal position drift, stationary)
    double vdrift = 0.2;    // EKF2_REQ_VDRIFT [m/s]
    std::string source = "PX4 defaults";
  };
  /// The autopilot's range-finder settings (PX4's EKF2_RNG_*), NaN where the log has none;
  /// `source` names the parameters read.
  struct RangeFinderParameters {
    double noise = kNaN;        // EKF2_RNG_NOISE [m]
    double scale_error = kNaN;  // EKF2_RNG_SFE [m/m]
    double gate = kNaN;         // EKF2_RNG_GATE [standard deviations]
    double max_height = kNaN;   // EKF2_RNG_A_HMAX [m]
    std::string source;
  };
  struct Scalar { double t; double value; };
  struct Triple { double t; Vector3 value; };  // NaN components allowed where stated
  struct AutopilotStatus {                     // the autopilot's own innovation checks
    double t;
    double mag_test_ratio = kNaN, vel_test_ratio = kNaN, pos_test_ratio = kNaN, hgt_test_ratio = kNaN;
    double gps_check_fail_flags = kNaN;
  };

  std::string name;
  std::vector<Imu> imu;                  // required
  std::vector<Gps> gps;                  // required
  std::vector<GpsReceiver> gps_receiver;  // every receiver message (empty: the log has none)
  GpsRequirements gps_requirements;
  std::vector<Scalar> baro_altitude;     // required: barometric altitude, up [m], any offset
  std::vector<Triple> magnetometer;      // required: body-frame field [gauss]
  /// A downward range finder's distance [m] along its axis, the readings inside the sensor's
  /// own valid interval only; empty when the log has none.
  std::vector<Scalar> range_down;
  RangeFinderParameters range_finder;
  /// The autopilot's position loop, for predicting the health (tracking_prediction.hpp): the log's
  /// own gains where it has them, else PX4's defaults; `position_loop_source` says which.
  PositionLoopGains position_loop;
  std::string position_loop_source = "PX4 defaults";
  std::vector<Triple> attitude;          // roll, pitch, yaw [rad] of the autopilot (initialisation)
  std::vector<Triple> setpoint;          // position setpoints in the same NED frame; NaN per axis
  std::vector<Triple> autopilot_position;  // the autopilot's position estimate, same frame
  std::vector<AutopilotStatus> autopilot_status;
  /// The autopilot's flight mode (PX4 vehicle_status.nav_state, its number) and whether it is
  /// armed (1) or not (0); empty when not logged.
  std::vector<Scalar> flight_mode;
  std::vector<Scalar> armed;
  /// 1 while the autopilot holds the motors killed (PX4 actuator_armed lockdown or
  /// manual_lockdown: the kill switch, flight termination), else 0; empty when not logged.
  std::vector<Scalar> motors_killed;
  double declination = 0.0;              // magnetic declination [rad], east positive
  /// The autopilot's failure-detector tilt limit [deg] (PX4: the smaller of FD_FAIL_R and
  /// FD_FAIL_P); NaN when the log has none.
  double failure_tilt_deg = kNaN;
  std::vector<std::string> notes;        // what the reader chose (topics, origin, declination)

  /// Puts every series in time order (sort_by_time). The log readers call it last.
  void sort_by_time() {
    multicopter::sort_by_time(imu);
    multicopter::sort_by_time(gps);
    multicopter::sort_by_time(gps_receiver);
    multicopter::sort_by_time(baro_altitude);
    multicopter::sort_by_time(magnetometer);
    multicopter::sort_by_time(range_down);
    multicopter::sort_by_time(attitude);
    multicopter::sort_by_time(setpoint);
    multicopter::sort_by_time(autopilot_position);
    multicopter::sort_by_time(autopilot_status);
    multicopter::sort_by_time(flight_mode);
    multicopter::sort_by_time(armed);
    multicopter::sort_by_time(motors_killed);
  }

  /// Readings no sensor can give (a flipped bit, a corrupted float) are left out, each series'
  /// count and first time added to the notes: IMU samples not finite or beyond 1600 m/s^2 or
  /// 175 rad/s (five times the widest MEMS ranges, 32 g and 2000 deg/s), GPS fixes beyond 1e7 m
  /// from the origin or 600 m/s, barometric altitudes outside [-1 km, 100 km], fields beyond 100
  /// gauss, ranges not finite or outside [0, 1 km]. The log readers call it after sort_by_time().
  void drop_implausible_readings();
  /// The required series that hold no reading ("IMU, GPS"), empty when every one has some.
  std::string series_without_readings() const;
};

}  // namespace copterhealth::multicopter
