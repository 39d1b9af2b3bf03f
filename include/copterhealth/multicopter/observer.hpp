// The observer in the closed loop (paper Fig. 2, Table 1): it turns the applied input and the
// measurements into the estimate the controller uses. The estimators of the hybrid layer plug
// in here through adapters; `ideal` and `measured` are the two reference observers.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string_view>

#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/multicopter/sensors.hpp"
#include "copterhealth/multicopter/state.hpp"

namespace copterhealth::multicopter {

/// What one step gives the observer. `truth` is there for the ideal observer only: no other
/// observer may read it.
struct ObserverInput {
  const Input& u;            // u(k), computed from x_hat(k-1)
  const Measurement& y;      // y(k); NaN entries: no reading
  const State& truth;        // x(k)
};

/// The observer's distribution of the state after step k: fused mean and covariance, the
/// mixture of position Gaussians the health degree integrates (eq. 13-14), and for the hybrid
/// estimators their verdict on the health status.
struct EstimateSnapshot {
  State mean = State::Zero();
  StateCovariance covariance = StateCovariance::Zero();
  health::PositionMixture position_mixture;
  std::optional<StatusEstimate> statuses;  // empty for an observer without health statuses
};

/// One mode's full-state estimate, for predicting the health (health_prediction.hpp): mu_j(k),
/// x_j(k|k), P_j(k|k) (scaled as the health degree scales it) and, per measurement row, the
/// variance [SI units^2] with which the mode corrects the state from that row's reading
/// (infinite: a row it does not correct the state with).
struct ModeEstimate {
  double weight = 0.0;
  State mean = State::Zero();
  StateCovariance covariance = StateCovariance::Zero();
  Vector<kStateDim> row_variance = Vector<kStateDim>::Zero();
};

/// The observer's mode estimates and the fused estimate the controller flies on.
struct ModeEstimates {
  static constexpr int kMaxModes = health::PositionMixture::kMaxComponents;
  std::array<ModeEstimate, kMaxModes> modes{};
  int count = 0;
  State fused = State::Zero();
};

class Observer {
 public:
  virtual ~Observer() = default;
  virtual std::string_view name() const = 0;
  /// Start from the initial estimate x_hat(0) with covariance P(0).
  virtual void reset(const State& initial_estimate, const StateCovariance& initial_covariance) = 0;
  /// One step: returns x_hat(k|k).
  virtual const State& step(const ObserverInput& input) = 0;
  /// The distribution after the last step.
  virtual void snapshot(EstimateSnapshot& out) const = 0;
  /// The mode estimates after the last step; false (and `out` untouched) for an observer that
  /// has none to predict from (the ideal and measured observers).
  virtual bool mode_estimates(ModeEstimates& /*out*/) const { return false; }
};

/// The estimate is the truth (for testing the controller and the plant).
class IdealObserver final : public Observer {
 public:
  std::string_view name() const override { return "ideal"; }
  void reset(const State& initial_estimate, const StateCovariance&) override { estimate_ = initial_estimate; }
  const State& step(const ObserverInput& input) override { return estimate_ = input.truth; }
  void snapshot(EstimateSnapshot& out) const override;

 private:
  State estimate_ = State::Zero();
};

/// The estimate is the raw measurement (C = I12); the covariance is the nominal R.
class MeasuredObserver final : public Observer {
 public:
  explicit MeasuredObserver(const Vector<kStateDim>& nominal_variance) : variance_(nominal_variance) {}
  std::string_view name() const override { return "measured"; }
  void reset(const State& initial_estimate, const StateCovariance&) override { estimate_ = initial_estimate; }
  const State& step(const ObserverInput& input) override;
  void snapshot(EstimateSnapshot& out) const override;

 private:
  Vector<kStateDim> variance_;
  State estimate_ = State::Zero();
};

/// Fill a one-component snapshot from a mean and covariance.
void single_gaussian_snapshot(const State& mean, const StateCovariance& covariance, EstimateSnapshot& out);

}  // namespace copterhealth::multicopter
