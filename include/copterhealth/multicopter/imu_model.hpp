// An IMU-driven kinematic multicopter model as a hybrid::HybridModel, for real flight logs
// (docs/real-flights.md). Real logs carry normalised actuator commands, not thrust in newtons,
// so the paper's force-driven plant (eq. 4) cannot run on them; this model is driven by the
// measured specific force and angular rate instead (strapdown inertial navigation, first
// order), and keeps the paper's four health statuses as its modes.
//
//   state x = [p_N p_E p_D  v_N v_E v_D  phi theta psi  b_x b_y b_z]   (NED position [m],
//             velocity [m/s], ZYX Euler angles [rad]: roll, pitch, yaw, body to NED
//             R = Rz(psi) Ry(theta) Rx(phi); accelerometer bias b [m/s^2], body frame)
//   input u = accelerometer f_b [m/s^2] (specific force, body FRD), gyroscope w_b [rad/s], dt [s]
//   f(x, u):  p' = p + v dt
//             v' = v + (R(phi, theta, psi) (f_b - b) + g e_D) dt
//             b' = b (random walk)
//             [phi theta psi]' = [phi theta psi] + E(phi, theta) w_b dt   (Euler-rate matrix)
//   y = [gps_N gps_E gps_D  gps_vN gps_vE gps_vD  baro_D  heading  range_D  mag_strength
//        gps_accuracy]:
//       y = H x + v, H selecting p, v, p_D, psi and p_D. The barometer row is the barometric
//       altitude turned into a down position (offset fixed at the start); the heading row is the
//       magnetometer's heading, tilt-compensated with the attitude (heading_from_magnetometer
//       below), and is angular; the range row is a downward range finder's distance, levelled
//       with the attitude and turned into a down position over terrain taken as flat (the
//       evaluation sets the terrain's height; std sqrt(noise^2 + (scale_error d)^2) at distance
//       d, set_range). No mode suspects the range row: it is an aid, not a status. The last two
//       rows do not depend on the state (their H rows are
//       zero, so they never move it): they are evidence about the sensors' status only.
//       mag_strength = |B| / B_ref - 1, the relative change of the field's magnitude from a
//       reference (the evaluation's: the first reading); gps_accuracy = ln(eph / eph_nominal),
//       the receiver's own reported horizontal accuracy against a nominal one.
//   y also has one report row per sensor (gps_report, baro_report, mag_report), zero H rows
//       too: evidence from how the sensor reports rather than what it measures (a receiver that
//       fails its requirements, readings that stop or repeat exactly). The evaluation fills
//       such a row only when there is something to report, with a severity >= 1
//       (docs/real-flights.md, "Report evidence"); a healthy sensor leaves it empty, so that
//       its absence is no evidence either way.
//
// Modes: one per health status (health_status.hpp), mode = status - 1: healthy, GPS anomaly (the
// six GPS rows and the accuracy row suspect), baro anomaly (the baro row), compass anomaly
// (heading and field strength). imu_model.cpp's suspect-row table says which rows each suspects.
// A NaN entry of y is "no reading this step": the sensors run at different rates and each step
// carries only the readings that arrived since the previous step.
//
// The process noise is that of one step of length dt (set_step_length): the logged IMU sample
// is a short average held over the whole step, so its error e moves the velocity by e dt and
// the attitude by e_gyro dt, with variance (sigma dt)^2, while the position and bias random
// walks grow as dt. A log's IMU steps vary (0.1-0.4 s on a slowly logged IMU).
//
// Every number here (noises, anomaly variances, mode rates, g) is our choice, not the paper's:
// ImuModelSettings holds them with their defaults (docs/real-flights.md, "Model and defaults").
#pragma once

#include <array>

#include "copterhealth/hybrid/model.hpp"
#include "copterhealth/multicopter/health_status.hpp"

namespace copterhealth::multicopter {

namespace imu {
inline constexpr int kStateDim = 12;
inline constexpr int kMeasurementDim = 14;
inline constexpr int kModeCount = kHealthStatusCount;  // one mode per status, in table order
enum StateIndex : int { kPn = 0, kPe, kPd, kVn, kVe, kVd, kRoll, kPitch, kYaw, kBx, kBy, kBz };
enum MeasurementIndex : int {
  kGpsN = 0, kGpsE, kGpsD, kGpsVn, kGpsVe, kGpsVd, kBaroD, kHeading, kRangeD, kMagStrength, kGpsAccuracy,
  kGpsReport, kBaroReport, kMagReport
};
/// The modes of the paper's statuses, by name (mode = status - 1).
enum Mode : int {
  kHealthy = static_cast<int>(HealthStatus::healthy) - 1,
  kGpsAnomaly = static_cast<int>(HealthStatus::gps) - 1,
  kBaroAnomaly = static_cast<int>(HealthStatus::barometer) - 1,
  kCompassAnomaly = static_cast<int>(HealthStatus::compass) - 1,
};
}  // namespace imu

/// One IMU sample: what drives the transition.
struct ImuInput {
  Vector3 specific_force = Vector3(0, 0, -9.80665);  // accelerometer [m/s^2], body FRD
  Vector3 angular_rate = Vector3::Zero();             // gyroscope [rad/s], body FRD
  double dt = 0.0;                                    // time since the previous step [s]
};

/// The model's numbers ([choice] all of them; docs/real-flights.md gives the reasons).
struct ImuModelSettings {
  double g = 9.80665;                 // [m/s^2]
  // Process noise, as white-noise densities of the inputs: Q per step = (sigma dt)^2.
  double accel_noise = 0.5;           // [m/s^2] accelerometer (and unmodelled bias) noise
  double gyro_noise = 0.05;           // [rad/s] gyroscope noise (the logged rate is a sample)
  double position_noise = 0.05;       // [m/sqrt(s)] extra random walk on position
  double accel_bias_noise = 0.02;     // [m/s^2/sqrt(s)] random walk of the accelerometer bias
  double accel_bias_initial_std = 0.5;  // [m/s^2] P(0) of the bias (for the evaluation's start)
  // Nominal measurement noise (standard deviations).
  double gps_horizontal_std = 0.7;    // [m]
  double gps_vertical_std = 1.0;      // [m]
  double gps_velocity_std = 0.3;      // [m/s]
  double baro_std = 1.2;              // [m]
  /// The static-pressure error of the barometer at speed, as a fraction k of the dynamic
  /// pressure: its std at horizontal speed v gains k v^2 / (2 g) metres (set_speed). PX4 can
  /// compensate the error inside its EKF (EKF2_PCOEF_*, fitted per airframe, documented range
  /// -0.5 to 0.5); the logged barometer is uncompensated, and k is the range's bound (ours).
  double baro_static_pressure_coefficient = 0.5;
  double heading_std = 0.2;           // [rad]
  /// A downward range finder's std at distance d: sqrt(range_noise^2 + (range_scale_error d)^2),
  /// PX4's defaults (EKF2_RNG_NOISE, EKF2_RNG_SFE; the evaluation takes a log's own values).
  double range_noise = 0.1;           // [m]
  double range_scale_error = 0.05;    // [m/m]
  // Anomaly variances V added to the suspect rows (policies inflate and discard).
  double gps_position_anomaly_variance = 9.0;   // [m^2]
  /// [(m/s)^2] small: a receiver's Doppler velocity does not share the errors of its position
  /// solution, so the GPS anomaly mode keeps it at 90% of its weight (R = 0.09) and navigates
  /// on it; a velocity that is itself off gets its V from the data (the evaluation's estimate of
  /// V). A large floor also let every good fix speak for healthy by sqrt((S + V) / S) per row:
  /// with 4 (m/s)^2 the three velocity rows made that 300 per fix, which outweighed a failed
  /// receiver check.
  double gps_velocity_anomaly_variance = 0.01;
  double baro_anomaly_variance = 25.0;          // [m^2]
  double compass_anomaly_variance = 1.0;        // [rad^2]
  // Magnetic field strength row: y = |B| / B_ref - 1 (dimensionless).
  /// Healthy std of the relative change: 10%. A vehicle's own currents move |B| in flight (the
  /// shared octocopter log: 19% at the 95th percentile at high thrust), and PX4 tolerates
  /// 0.2 gauss from the expected field (EKF2_MAG_CHK_STR), some 40%.
  double mag_strength_std = 0.1;
  double mag_strength_anomaly_variance = 0.25;  // V of the compass anomaly on that row ((50%)^2)
  // Receiver accuracy row: y = ln(eph / gps_eph_nominal).
  double gps_eph_nominal = 0.7;                 // [m] the eph of a good fix
  double gps_accuracy_log_std = 0.36;           // healthy std of ln(eph / gps_eph_nominal)
  double gps_accuracy_anomaly_variance = 4.0;   // V of the GPS anomaly on that row
  // Report rows (y = severity >= 1 when a sensor fails a report check, else no reading): one
  // report of severity y is sqrt(s^2 / (s^2 + V)) exp(y^2 (1/s^2 - 1/(s^2 + V)) / 2) times more
  // likely in the sensor's anomaly status than in healthy: 2.4e4 at y = 1, 3e6 at y = 1.18 (5
  // satellites of 6) with these values.
  double report_std = 0.2;                      // healthy std of a report row
  double report_anomaly_variance = 4.0;         // V of the sensor's anomaly on its report row
  // Mode switching as rates [1/s] (turned into a per-step matrix for the step length).
  double anomaly_onset_rate = 0.01;    // healthy -> each anomaly status
  double anomaly_recovery_rate = 0.5;  // anomaly -> healthy
  double anomaly_switch_rate = 0.01;   // anomaly -> each other anomaly
  double initial_healthy_probability = 0.97;  // mu(0) of healthy; the rest split equally
  /// The nominal step length [s] Pi is computed for and the process noise Q until
  /// set_step_length() is called (the IMU's median logged interval).
  double nominal_dt = 0.01;
};

class ImuModel {
 public:
  static constexpr int kStateDim = imu::kStateDim;
  static constexpr int kMeasurementDim = imu::kMeasurementDim;
  static constexpr int kModeCount = imu::kModeCount;
  using State = Vector<kStateDim>;
  using Input = ImuInput;
  using Measurement = Vector<kMeasurementDim>;
  using StateCovariance = Covariance<kStateDim>;
  using StateJacobian = Jacobian<kStateDim, kStateDim>;
  using ObservationType = hybrid::Observation<kStateDim, kMeasurementDim>;
  using ModeMatrix = Matrix<kModeCount, kModeCount>;
  using ModeVector = Vector<kModeCount>;

  explicit ImuModel(const ImuModelSettings& settings = {});

  int state_dim() const { return kStateDim; }
  int measurement_dim() const { return kMeasurementDim; }
  int mode_count() const { return kModeCount; }

  /// The same in every mode: the modes differ only in the rows they trust.
  State transition(int mode, const State& x, const Input& u) const;
  StateJacobian transition_jacobian(int mode, const State& x, const Input& u) const;
  const StateCovariance& process_noise(int) const { return process_noise_; }
  const ObservationType& observation(int mode) const { return observations_[static_cast<std::size_t>(mode)]; }

  /// Pi for the settings' nominal step: pi_ij = 1 - exp(-rate_ij dt) off the diagonal, the
  /// diagonal takes the rest. And mu(0).
  ModeMatrix transition_matrix() const;
  ModeVector initial_probabilities() const;
  /// Q for a step of length dt [s] (the filters read process_noise(mode), which cannot see the
  /// step's input: the evaluation calls this before each step, through Imm::model()).
  void set_step_length(double dt);
  /// R of the GPS rows in every mode from the receiver's reported accuracy (standard
  /// deviations; NaN: none): max(nominal, reported) per row. The nominal stds are the settings'.
  void set_gps_accuracy(double eph, double epv, double sacc);
  /// R of the barometer row in every mode for a horizontal speed [m/s]: baro_std^2 + (k v^2 /
  /// (2 g))^2, k = baro_static_pressure_coefficient (the ground speed stands for the airspeed).
  void set_speed(double horizontal_speed);
  /// R of the range row in every mode for a range finder distance d [m]: range_noise^2 +
  /// (range_scale_error d)^2.
  void set_range(double distance);
  /// V of `row` in every mode that suspects it (the anomaly variance the inflate and discard
  /// policies add), until set again; and the settings' value of it (0 for a row no mode suspects).
  void set_anomaly_variance(int row, double variance);
  double anomaly_variance_setting(int row) const;
  /// The input noises (settings accel_noise, gyro_noise) that Q is made of from the next
  /// set_step_length() on.
  void set_input_noise(double accel_noise, double gyro_noise);
  /// Q for a step of length dt, without changing the model.
  StateCovariance process_noise_for(double dt) const;
  /// sqrt of diag R of the healthy mode (the nominal measurement standard deviations).
  Measurement nominal_std() const;
  const ImuModelSettings& settings() const { return settings_; }

 private:
  ImuModelSettings settings_;
  StateCovariance process_noise_;
  std::array<ObservationType, kModeCount> observations_;
};

static_assert(hybrid::HybridModel<ImuModel>);

/// Body-to-NED rotation R = Rz(yaw) Ry(pitch) Rx(roll).
Matrix3 rotation_from_euler(double roll, double pitch, double yaw);
/// ZYX Euler angles (roll, pitch, yaw) of a unit quaternion (w, x, y, z), body to NED.
Vector3 euler_from_quaternion(double w, double x, double y, double z);

/// The heading [rad] (yaw of the body x axis from true north, in (-pi, pi]) that a body-frame
/// magnetometer reading `field` implies once levelled with `roll` and `pitch`:
/// m_level = Ry(pitch) Rx(roll) m_b, heading = atan2(-m_level_E, m_level_N) + declination
/// (declination: east of true north, positive). NaN when the levelled horizontal field is zero.
double heading_from_magnetometer(const Vector3& field, double roll, double pitch, double declination);

}  // namespace copterhealth::multicopter
