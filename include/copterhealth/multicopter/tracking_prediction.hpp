// Predicted health H_N for a real log (beyond the paper, docs/health-prediction.md, "Real logs").
// The log model is driven by the measured IMU, whose future is unknown; what flies the vehicle
// over the horizon is its autopilot, which holds the position setpoint. So the prediction models
// the autopilot's position loop, per axis a position P gain K_p [1/s] giving a velocity setpoint
// and a velocity P gain K_v [1/s] giving an acceleration, driven by a white acceleration
// disturbance w (gusts, the thrust's error):
//   d' = v,   v' = K_v (-K_p d - v) + w,   E[w(t) w(s)] = q delta(t - s)          d = p - setpoint
// a damped oscillator of natural frequency sqrt(K_v K_p) and damping sqrt(K_v / K_p) / 2, whose
// stationary position variance is q / (2 K_v^2 K_p). The gains are the log's own (PX4's MPC_XY_P,
// MPC_XY_VEL_P_ACC, MPC_Z_P, MPC_Z_VEL_P_ACC; ArduPilot's PSC_*), else PX4's defaults; q is set by
// the position-hold standard deviation hold_std it gives ([choice]). Trajectories start from each
// mode's position and velocity N(x_j, P_j) (health::allocate_particles), move in steps of
// kPredictionStep with the loop's exact discretisation, and their first exit from the health set
// around the held setpoint gives H_N (health::FirstPassageCount).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "copterhealth/core/types.hpp"
#include "copterhealth/health/forecast.hpp"
#include "copterhealth/health/health_set.hpp"

namespace copterhealth::multicopter {

/// The gains of the autopilot's position loop [1/s].
struct PositionLoopGains {
  double xy_p = 0.95;     // MPC_XY_P (PX4 default)
  double xy_vel_p = 1.8;  // MPC_XY_VEL_P_ACC
  double z_p = 1.0;       // MPC_Z_P
  double z_vel_p = 4.0;   // MPC_Z_VEL_P_ACC
};

/// One mode's position and velocity estimate (NED [m], [m/s]) with its covariance, and mu_j. The
/// velocity is relative to the setpoint's: a setpoint that moves on at constant velocity, with
/// the autopilot feeding that velocity forward, gives the same loop in the deviation d = p - sp.
struct KinematicEstimate {
  double weight = 0.0;
  Vector<6> mean = Vector<6>::Zero();  // p, v
  Covariance<6> covariance = Covariance<6>::Zero();
};

class TrackingPredictor {
 public:
  /// The time between two checks of a trajectory against the health set [s] ([choice]: a tenth
  /// of the loop's time constant of about a second).
  static constexpr double kPredictionStep = 0.1;

  /// `hold_std` [m] > 0: the stationary standard deviation of the position about a held setpoint
  /// on each axis, which sets the disturbance q.
  TrackingPredictor(const health::ForecastSettings& settings, const health::HealthSet& set,
                    const PositionLoopGains& gains, double hold_std);

  /// Whether a step at time t [s] is one to predict at: the first, then one every interval.
  bool due(double t) const;
  /// H_N at time t for each horizon, from the modes' estimates and the setpoint `centre` (which
  /// moves on with the velocity the estimates' velocities are relative to); marks the prediction
  /// as made (for due()).
  health::Forecast predict(double t, std::span<const KinematicEstimate> modes, const Vector3& centre,
                           std::uint64_t seed);

 private:
  /// One axis class (horizontal, vertical): the state transition and the square root of the
  /// process noise of one prediction step.
  struct Axis {
    Matrix<2, 2> transition;
    Matrix<2, 2> noise_root;
  };
  static Axis discretise(double position_gain, double velocity_gain, double hold_std);

  health::ForecastSettings settings_;
  health::HealthSet set_;
  std::vector<long> horizon_steps_;
  Axis horizontal_, vertical_;
  double last_ = 0.0;
  bool started_ = false;
};

}  // namespace copterhealth::multicopter
