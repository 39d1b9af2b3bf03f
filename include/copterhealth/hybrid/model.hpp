// The contract between a stochastic hybrid system and the filters that estimate it.
//
// A model has discrete modes q_1..q_r (paper Definition 1) and, in every mode j,
//   x(k) = f_j(x(k-1), u(k)) + w_j(k),   w_j ~ N(0, Q_j)          (eq. 7, first line)
//   y(k) = H_j x(k) + v_j(k),            v_j ~ N(0, R_j)          (eq. 7, second line)
// The filters (EKF, classic and modified IMM) are templates over this concept and never
// know which model they run.
//
// Mode-specific measurement sets (paper eq. 9-10: in an anomaly mode the filter "does not
// consider" some rows) are expressed on the full measurement vector: Observation::suspect marks the rows
// that mode j distrusts, and the filter's ObservationPolicy (docs/imm.md)
// decides what that means for the update and for the likelihood. This keeps every
// measurement the same size in every mode, so fixed-size types suffice and no cycle allocates.
#pragma once

#include <array>
#include <cassert>
#include <concepts>
#include <numbers>
#include <type_traits>
#include <vector>

#include "copterhealth/core/types.hpp"

namespace copterhealth::hybrid {

/// One T per mode: a std::array when the mode count is fixed (no allocation, ever), a
/// std::vector when it is Eigen::Dynamic (sized once, at construction).
template <class T, int ModeCount>
using PerMode = std::conditional_t<ModeCount == Eigen::Dynamic, std::vector<T>,
                                   std::array<T, static_cast<std::size_t>(ModeCount)>>;

/// A PerMode holding `count` copies of `value` (`count` must equal ModeCount when it is fixed).
template <int ModeCount, class T>
PerMode<T, ModeCount> per_mode_filled([[maybe_unused]] int count, const T& value) {
  if constexpr (ModeCount == Eigen::Dynamic) {
    return PerMode<T, ModeCount>(static_cast<std::size_t>(count), value);
  } else {
    assert(count == ModeCount);
    PerMode<T, ModeCount> storage;
    storage.fill(value);
    return storage;
  }
}

/// The observation of one mode: y = H x + v, v ~ N(0, R).
template <int N, int M>
struct Observation {
  Matrix<M, N> H;
  Covariance<M> R;
  /// Rows this mode distrusts (the rows C_j of eq. 9-10 removes). All false for a healthy mode.
  RowMask<M> suspect;
  /// Variance V added to a suspect row by the `inflate` and `discard` policies.
  Vector<M> anomaly_variance;
  /// Rows whose residual is an angle: wrapped into (-full_turn / 2, full_turn / 2] before use.
  RowMask<M> angular;
  /// A stuck sensor (beyond the paper; docs/stuck-sensors.md): in this mode the rows `stuck`
  /// repeat their previous fresh reading, y_i(k) = y_i(k-1) + N(0, stuck_variance_i). They do
  /// not move the state, and the likelihood scores y_i(k) - y_i(k-1) instead of the residual.
  /// `stuck` and `stuck_variance` are read only when has_stuck_rows is set.
  bool has_stuck_rows = false;
  RowMask<M> stuck = RowMask<M>::Constant(M == Eigen::Dynamic ? 0 : M, false);
  Vector<M> stuck_variance = Vector<M>::Ones(M == Eigen::Dynamic ? 0 : M);
  /// A drifting sensor (beyond the paper; docs/drift.md): in this mode the rows `drift` read
  ///   y_i(k) = (H x(k))_i + b_i(k) + v_i(k),   b_i(k) = b_i(k-1) + drift_step d_i(k-1),
  ///   d_i(k) = d_i(k-1) + N(0, drift_rate_variance_i)
  /// with a bias b_i that moves at a rate d_i [unit/s], and the rate walks: a drift is a ramp
  /// whose slope may change. Bias and rate are the mode's own estimate (hybrid::RowBias, which
  /// the IMM keeps beside x_j and does not mix): the rows move them, not the state, and the
  /// likelihood scores y_i - (H x)_i - b_i. `drift`, `drift_rate_variance` and `drift_step` [s]
  /// are read only when has_drift_rows is set.
  bool has_drift_rows = false;
  RowMask<M> drift = RowMask<M>::Constant(M == Eigen::Dynamic ? 0 : M, false);
  Vector<M> drift_rate_variance = Vector<M>::Zero(M == Eigen::Dynamic ? 0 : M);
  double drift_step = 0.0;
  /// Nats taken off the mode's log-likelihood at every step (>= 0; 0: none): an Occam factor for
  /// a mode that fits more than the others, such as a drifting mode whose bias can be zero and so
  /// explains anything another mode explains (docs/drift.md). The mode probabilities are then
  /// those of a penalised likelihood, no longer the chain's posterior alone.
  double likelihood_penalty = 0.0;
  /// A full turn in the unit of the angular rows (2 pi: radians; 360: degrees).
  double full_turn = 2.0 * std::numbers::pi;
  /// Optional structure the filter may exploit (both false by default: the general update).
  /// A model sets them only when they hold exactly: identity_H means M == N and H = I (row i
  /// observes state i), diagonal_R that R has no off-diagonal entry. With both, ekf_update
  /// takes the rows one at a time (sequential scalar updates, docs/performance.md): the same
  /// posterior and likelihood in exact arithmetic, at a fraction of the cost.
  bool identity_H = false;
  bool diagonal_R = false;
};

/// The concept every hybrid model implements. Sizes may be Eigen::Dynamic (JSON model).
template <class Model>
concept HybridModel = requires(const Model& model, const typename Model::State& x,
                               const typename Model::Input& u, int mode) {
  typename Model::State;        // Vector<kStateDim>
  typename Model::Input;        // anything the transition needs (control input)
  typename Model::Measurement;  // Vector<kMeasurementDim>; NaN entry = no reading this step
  { Model::kStateDim } -> std::convertible_to<int>;
  { Model::kMeasurementDim } -> std::convertible_to<int>;
  { Model::kModeCount } -> std::convertible_to<int>;  // may be Eigen::Dynamic
  { model.state_dim() } -> std::convertible_to<int>;
  { model.measurement_dim() } -> std::convertible_to<int>;
  { model.mode_count() } -> std::convertible_to<int>;
  // f_j(x, u) and its Jacobian A_j = df_j/dx at (x, u) (Table 2 step 2.1-2.2).
  { model.transition(mode, x, u) } -> std::convertible_to<typename Model::State>;
  {
    model.transition_jacobian(mode, x, u)
  } -> std::convertible_to<Jacobian<Model::kStateDim, Model::kStateDim>>;
  // Gamma_w Q_j Gamma_w^T.
  { model.process_noise(mode) } -> std::convertible_to<Covariance<Model::kStateDim>>;
  {
    model.observation(mode)
  } -> std::convertible_to<Observation<Model::kStateDim, Model::kMeasurementDim>>;
};

/// Optional: a model whose f_j and A_j share work (trigonometry of the state, say) also offers
///   State transition_with_jacobian(mode, x, u, A&)   returns f_j(x, u), writes A_j at (x, u),
/// with the same values as transition() and transition_jacobian(); the EKF then calls it once
/// instead of the two.
template <class Model>
concept HasTransitionWithJacobian =
    HybridModel<Model> && requires(const Model& model, const typename Model::State& x, const typename Model::Input& u,
                                   int mode, Jacobian<Model::kStateDim, Model::kStateDim>& A) {
      { model.transition_with_jacobian(mode, x, u, A) } -> std::convertible_to<typename Model::State>;
    };

/// Entry (r, c) true where the Jacobian A_j = df_j/dx may be nonzero.
template <int N>
using JacobianPattern = std::array<std::array<bool, N>, N>;

/// Optional: a model whose Jacobians have a known structure declares it,
///   static constexpr JacobianPattern<kStateDim> kJacobianPattern
/// true wherever A_j may be nonzero, in any mode, at any state and input (every other entry of
/// every A_j is exactly zero); the covariance prediction then sums only those products, with
/// the nonzeros listed at compile time (ekf.hpp, detail::propagate_covariance).
template <class Model>
concept HasJacobianPattern =
    HybridModel<Model> && Model::kStateDim != Eigen::Dynamic && requires {
      { Model::kJacobianPattern } -> std::convertible_to<JacobianPattern<Model::kStateDim>>;
    };

}  // namespace copterhealth::hybrid
