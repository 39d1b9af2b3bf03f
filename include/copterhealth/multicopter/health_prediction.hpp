// Predicted health H_N for the paper's model with its controller in the loop (beyond the paper,
// docs/health-prediction.md). From the estimate at step k, trajectories are sampled by mode
// (health::allocate_particles): the true state from the mode's N(x_j, P_j), the estimate the
// controller flies on from the fused one. Each trajectory then flies the mission as the loop of
// Fig. 2 does:
//   u(i+1) = control(x_hat(i), setpoint at t(i))                                  eq. (2)-(3)
//   x(i+1) = f(x(i), u(i+1)) + w,  w ~ N(0, Q)                                    eq. (7)
//   x_hat(i+1) = f(x_hat(i), u) + K_j (y(i+1) - f(x_hat(i), u)),  y = x(i+1) + v,  v ~ N(0, R_j)
// with a gain K_j fixed over the horizon: the mode's Kalman gain at k on the rows the mode
// corrects the state with (ModeEstimate::row_variance; a row without a reading at k gives none
// over the horizon). The mode is held over the horizon ([choice]): the plant is the same in every
// mode (eq. 7), and Pi(0) is a filter tuning whose dwell times (a third of a second) are not those
// of the anomalies. The first step at which the true position leaves the health set around the
// mission point is the trajectory's first exit (health::FirstPassageCount).
#pragma once

#include <vector>
#include <cstdint>

#include "copterhealth/health/forecast.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::multicopter {

class HealthPredictor {
 public:
  /// The scenario's vehicle, controller, T, Q, mission, health set and forecast settings.
  explicit HealthPredictor(const Scenario& scenario);

  /// Whether the scenario asks for predictions (health.horizons not empty): also the strict
  /// interval health, which comes with them.
  bool enabled() const { return !horizon_steps_.empty(); }
  /// Whether step k (time t = k T) is one to predict at: step 1, then every health.prediction_interval.
  bool due(long k) const;
  /// H_N(k) for each horizon, from the estimate after step k, the reading y(k) (its NaN
  /// rows give no reading over the horizon) and a seed for this prediction's random numbers.
  /// `hold`: the setpoint held over the horizon (a recorded flight's, whose future mission is not
  /// known at k); nullptr: the scenario's mission.
  health::Forecast predict(long k, const ModeEstimates& estimate, const Measurement& latest, std::uint64_t seed,
                           const MissionPoint* hold = nullptr) const;

  /// The strict interval health of Definition 3 (eq. 12) over the window of steps k..k+steps-1,
  /// as a forecast from the estimate after step k: P(inside at every step of it | data up to k).
  double predict_window(long k, long steps, const ModeEstimates& estimate, const Measurement& latest,
                        std::uint64_t seed, const MissionPoint* hold = nullptr) const;

  /// The horizons in steps.
  const std::vector<long>& horizon_steps() const { return horizon_steps_; }

 private:
  /// H_N for `horizon_steps` (increasing); `from_now`: step k itself counts, a trajectory that
  /// starts outside exits at step 0.
  health::Forecast first_exits(long k, const ModeEstimates& estimate, const Measurement& latest, std::uint64_t seed,
                               const std::vector<long>& horizon_steps, bool from_now, const MissionPoint* hold) const;

  Scenario scenario_;
  Vector<kStateDim> process_variance_;
  std::vector<long> horizon_steps_;
  long interval_steps_ = 1;
};

}  // namespace copterhealth::multicopter
