// The mode-matched extended Kalman filter: Table 2 step 2 (predict, residual, gain, update)
// and the likelihood of Table 2 step 3.1, for one mode j of any HybridModel.
//
// Notation (Table 2):  x0, P0   the estimate the cycle starts from (mixed, in the IMM)
//                      A_j      df_j/dx at (x0, u)
//                      r_j, S_j residual and its covariance
//                      K_j      gain
// The free functions are what the IMM runs per mode; Ekf<Model> is the single-mode filter
// (the paper's SCS baseline, Fig. 8 and 12).
//
// Rows of y that are not used in a step (no reading: NaN; or suspect, by the observation
// policy) are masked, not removed: the H row is zeroed, the R row and column are replaced by
// a unit diagonal and the residual by 0. S then has an identity block on those rows, which
// adds nothing to r^T S^-1 r nor to log det S, the gain gets zero columns there, and only the
// 2 pi constant needs the count of rows used. So the sizes never change and a fixed-size
// model never allocates.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include <Eigen/Cholesky>

#include "copterhealth/core/angle.hpp"
#include "copterhealth/hybrid/detail/covariance_propagation.hpp"
#include "copterhealth/hybrid/detail/lower_triangle.hpp"
#include "copterhealth/hybrid/detail/posterior_check.hpp"
#include "copterhealth/hybrid/model.hpp"
#include "copterhealth/hybrid/options.hpp"

namespace copterhealth::hybrid {

/// Outcome of a filter step. Numerical failure is a value, never an exception or an assert:
/// the caller (the IMM, a CLI verb) decides what it means. On failure the estimate is left
/// at its prediction (no update applied).
enum class FilterStatus {
  ok,
  not_positive_definite,  // the Cholesky factorisation of an innovation covariance S failed
  non_finite,             // the likelihood came out NaN or infinite (NaN/Inf in x, P or y)
  covariance_not_positive_semidefinite,  // the updated state covariance P is not finite or not
                                         // positive semi-definite (ekf_cycle checks it): the
                                         // estimate has diverged beyond double precision
};

inline std::string_view to_string(FilterStatus status) {
  switch (status) {
    case FilterStatus::ok: return "ok";
    case FilterStatus::not_positive_definite: return "innovation covariance not positive definite";
    case FilterStatus::non_finite: return "non-finite likelihood";
    case FilterStatus::covariance_not_positive_semidefinite: return "state covariance not positive semi-definite";
  }
  return "?";
}

/// What a measurement update reports besides the new estimate.
struct UpdateReport {
  FilterStatus status = FilterStatus::ok;
  /// log N(r; 0, S) (Table 2 step 3.1) over the likelihood's rows; -inf on failure.
  double log_likelihood = 0.0;
  int update_rows = 0;      // rows of y that moved the state
  int likelihood_rows = 0;  // rows of y scored by the likelihood (m_used of its 2 pi constant)
  /// r^T S^-1 r over the likelihood's rows: chi-square with likelihood_rows degrees of freedom
  /// when the mode explains the data (the consistency test of docs/imm.md, "Self-awareness").
  double innovation_square = 0.0;
};

using copterhealth::wrap_angle;  // angular residuals (core/angle.hpp)

/// A mode's estimate of the biases of its drifting rows (Observation::has_drift_rows): per
/// measurement row the bias and its rate with their 2 x 2 covariance, zero on the other rows. The
/// rows are taken as independent of each other and of the state (the mode's filter does not carry
/// them in x).
template <int M>
struct RowBias {
  Vector<M> mean;
  Vector<M> variance;
  Vector<M> rate;           // the bias's rate of change [unit/s]
  Vector<M> rate_variance;
  Vector<M> covariance;     // of the bias and its rate

  explicit RowBias(Eigen::Index rows = M == Eigen::Dynamic ? 0 : M)
      : mean(Vector<M>::Zero(rows)), variance(Vector<M>::Zero(rows)), rate(Vector<M>::Zero(rows)),
        rate_variance(Vector<M>::Zero(rows)), covariance(Vector<M>::Zero(rows)) {}
};

namespace detail {

/// The observation restricted to the rows `used` by masking (see the file comment), with the
/// anomaly variance V added on the rows `inflated`.
template <int N, int M>
struct MaskedInnovation {
  Matrix<M, N> H;
  Covariance<M> R;
  Vector<M> residual;
  int rows = 0;
};

template <int N, int M>
void mask_innovation(const Observation<N, M>& observation, const Vector<M>& residual,
                     const RowMask<M>& used, const RowMask<M>& inflated, MaskedInnovation<N, M>& out) {
  const Eigen::Index m = residual.size();
  out.H = observation.H;
  out.R = observation.R;
  out.residual = residual;
  out.rows = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (used[i]) {
      ++out.rows;
      if (inflated[i]) out.R(i, i) += observation.anomaly_variance[i];
      continue;
    }
    out.H.row(i).setZero();
    out.R.row(i).setZero();
    out.R.col(i).setZero();
    out.R(i, i) = 1.0;
    out.residual[i] = 0.0;
  }
}

/// log N(r; 0, S) = -0.5 (r^T S^-1 r + log det S + rows log 2 pi) from S = L L^T:
/// r^T S^-1 r = |L^-1 r|^2 and log det S = 2 sum log L_ii. Masked rows have L_ii = 1, r_i = 0.
template <int M>
double gaussian_log_density(const Eigen::LLT<Covariance<M>>& S_factor, const Vector<M>& residual,
                            int rows, double& quadratic) {
  const Vector<M> whitened = S_factor.matrixL().solve(residual);
  const double log_det = 2.0 * S_factor.matrixLLT().diagonal().array().log().sum();
  quadratic = whitened.squaredNorm();
  return -0.5 * (quadratic + log_det + rows * std::log(2.0 * std::numbers::pi));
}

/// ekf_update for H = I and diagonal R (Observation::identity_H, diagonal_R): the rows taken one
/// at a time, each a scalar Kalman update,
///   e_i = r_i - (x - x_pred)_i   the residual of row i given the rows before it
///   s_i = P_ii + R_ii (+ V_i)    its variance (the i-th pivot of the Cholesky factor of S)
///   x += P(:, i) e_i / s_i,   P -= P(:, i) P(:, i)^T / s_i,   log L += log N(e_i; 0, s_i)
/// which in exact arithmetic is the batch update and likelihood above (chain rule of the
/// Gaussian; the Joseph form equals P - K S K^T for the optimal gain). The discard policy's
/// likelihood adds the suspect rows after the update rows, conditioned on them, without moving
/// the state; `extra_log_likelihood` (the stuck rows' term) is added. P leaves exactly
/// symmetric (see the loop). On failure (a pivot s_i <= 0, or a non-finite likelihood) x and P
/// are left part-updated: the caller restores its prediction (update_in_place).
template <int N, int M>
UpdateReport sequential_update(const Observation<N, M>& observation, ObservationPolicy policy,
                               const Vector<M>& residual, const RowMask<M>& has_reading,
                               double extra_log_likelihood, Vector<N>& x, Covariance<N>& P) {
  static_assert(N == M && N != Eigen::Dynamic);
  const Eigen::Index m = residual.size();
  const Vector<N> x_predicted = x;
  UpdateReport report;
  report.log_likelihood = -std::numeric_limits<double>::infinity();
  auto fail = [&](FilterStatus status) {
    report.status = status;
    report.log_likelihood = -std::numeric_limits<double>::infinity();
    return report;
  };
  // The rank-1 updates write only the lower triangle, each column's part a fixed-size segment
  // (lower_triangle.hpp; Eigen's rankUpdate, with run-time segment lengths, cost twice as much as
  // the whole-matrix update), and P(:, i) is read from it; the lower triangle is mirrored onto
  // the upper one at the end. Only P's lower triangle is read: the update is that of the
  // symmetric matrix it defines.
  // log det S = sum log s_i is taken as the log of the product of the s_i (one log instead of
  // one per row), flushed into the sum before it could leave the range of normal numbers.
  constexpr double kProductLimit = 1e100;
  double quadratic = 0.0, log_det = 0.0, pivot_product = 1.0;
  int rows = 0;
  Vector<N> column, gain;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (!has_reading[i]) continue;
    const bool suspect = observation.suspect[i];
    if (suspect && policy != ObservationPolicy::inflate) continue;
    const double variance = observation.R(i, i) + (suspect ? observation.anomaly_variance[i] : 0.0);
    const double e = residual[i] - (x[i] - x_predicted[i]);
    const double s = P(i, i) + variance;
    if (!(s > 0.0)) return fail(FilterStatus::not_positive_definite);
    const double inverse = 1.0 / s;
    quadratic += e * e * inverse;
    if (s > 1.0 / kProductLimit && s < kProductLimit) {
      pivot_product *= s;
      if (!(pivot_product > 1.0 / kProductLimit && pivot_product < kProductLimit)) {
        log_det += std::log(pivot_product);
        pivot_product = 1.0;
      }
    } else {
      log_det += std::log(s);
    }
    ++rows;
    for (Eigen::Index r = 0; r < i; ++r) column[r] = P(i, r);
    for (Eigen::Index r = i; r < m; ++r) column[r] = P(r, i);
    x += column * (e * inverse);
    gain = column * inverse;
    for_each_column<N>(m, [&](auto c) { lower_column(P, c) -= from_row(gain, c) * column[Eigen::Index{c}]; });
  }
  mirror_lower(P);
  log_det += std::log(pivot_product);
  report.update_rows = rows;
  if (policy == ObservationPolicy::discard) {
    // The suspect rows with a reading, given the update rows: N(e_S; 0, P_SS + R_SS + V_S)
    // with P the posterior, taken row by row on a copy of that block.
    std::array<Eigen::Index, static_cast<std::size_t>(M)> suspect_rows{};
    int count = 0;
    for (Eigen::Index i = 0; i < m; ++i)
      if (has_reading[i] && observation.suspect[i]) suspect_rows[static_cast<std::size_t>(count++)] = i;
    if (count > 0) {
      Covariance<M> block;
      Vector<M> e;
      for (int a = 0; a < count; ++a) {
        const Eigen::Index ia = suspect_rows[static_cast<std::size_t>(a)];
        e[a] = residual[ia] - (x[ia] - x_predicted[ia]);
        for (int b = 0; b < count; ++b) block(a, b) = P(ia, suspect_rows[static_cast<std::size_t>(b)]);
        block(a, a) += observation.R(ia, ia) + observation.anomaly_variance[ia];
      }
      for (int t = 0; t < count; ++t) {
        const double s = block(t, t);
        if (s <= 0.0) return fail(FilterStatus::not_positive_definite);
        const double inverse = 1.0 / s;
        quadratic += e[t] * e[t] * inverse;
        log_det += std::log(s);
        for (int a = t + 1; a < count; ++a) {
          e[a] -= block(a, t) * inverse * e[t];
          for (int b = t + 1; b < count; ++b) block(a, b) -= (block(a, t) * block(b, t)) * inverse;
        }
      }
      rows += count;
    }
  }
  report.likelihood_rows = rows;
  report.innovation_square = quadratic;
  report.log_likelihood =
      -0.5 * (quadratic + log_det + rows * std::log(2.0 * std::numbers::pi)) + extra_log_likelihood;
  if (!std::isfinite(report.log_likelihood)) return fail(FilterStatus::non_finite);
  return report;
}

}  // namespace detail

/// Table 2 steps 2.1-2.2, in place: x = f_j(x0, u), P = A_j P0 A_j^T + Q_j with A_j = df_j/dx at
/// (x0, u). (Q_j is the model's Gamma_w Q_j Gamma_w^T.) A model that computes f_j and A_j
/// together (HasTransitionWithJacobian, model.hpp) is asked for both in one call.
template <HybridModel Model>
void ekf_predict(const Model& model, int mode, const typename Model::Input& u,
                 typename Model::State& x, Covariance<Model::kStateDim>& P) {
  constexpr int N = Model::kStateDim;
  if constexpr (HasTransitionWithJacobian<Model>) {
    Jacobian<N, N> A(model.state_dim(), model.state_dim());
    x = model.transition_with_jacobian(mode, x, u, A);
    detail::propagate_covariance<Model>(A, model.process_noise(mode), P);
  } else {
    // The Jacobian is taken at x0, before x is overwritten.
    detail::propagate_covariance<Model>(model.transition_jacobian(mode, x, u), model.process_noise(mode), P);
    x = model.transition(mode, x, u);
  }
}

/// Table 2 steps 2.3-2.7 and 3.1, in place, under an observation policy (options.hpp):
///   residual  r = y - H x, angular rows wrapped into half a turn either side (step 2.3)
///   S = H P H^T + R, factored once as L L^T                             (step 2.4)
///   K = P H^T S^-1                                                       (step 2.5)
///   x = x + K r                                                          (step 2.6)
///   P = (I - K H) P (I - K H)^T + K R K^T, symmetrised                   (step 2.7, Joseph form:
///       equal to P - K S K^T for this K, but stays symmetric PSD under rounding)
///   log L = log N(r; 0, S)                                               (step 3.1)
/// NaN entries of y are "no reading this step": that row leaves the update and the likelihood
/// whatever the policy. Rows marked suspect for this mode are treated per policy:
///   drop     removed from the update and the likelihood (paper eq. 9-10);
///   inflate  kept, with R + V, in both;
///   discard  removed from the update; the likelihood keeps every row with a reading, using
///            S + diag(V on the suspect rows) (so it equals the inflate likelihood).
///
/// Rows the mode explains as stuck (Observation::has_stuck_rows) leave the update and the
/// Gaussian part of the likelihood and each adds log N(y_i - previous_i; 0, stuck_variance_i)
/// instead, when `previous_reading` has a value for it (the last fresh reading of that row);
/// without one the row is an ordinary row of that mode.
///
/// On failure (x, P) are left at the prediction they came in with. The update checks its
/// innovation covariance S, but a P whose condition number is beyond double precision (a
/// diverged estimate: entries of 1e60 next to 1e-2) can pass that check and still come out of
/// the Joseph form indefinite. So the posterior is checked too: x and P finite, no negative
/// variance and no correlation beyond 1, up to rounding (O(N^2), detail::posterior_valid). If
/// not, the status is covariance_not_positive_semidefinite, the log-likelihood -inf and (x, P)
/// the prediction, as for any failed update. docs/robustness.md, "Numerical robustness".
///
/// Rows the mode explains as drifting (Observation::has_drift_rows), when `bias` is given, leave
/// the update too: after it, each scores log N(e_i; 0, s_i), s_i = (H P H^T)_ii + R_ii + v_i, with
/// e_i = y_i - (H x)_i - b_i at the posterior (x, P) of the other rows and b_i, v_i the bias and
/// its variance predicted a step on, and moves bias and rate by their Kalman update from e_i.
/// Without `bias` they are ordinary rows.
template <HybridModel Model>
UpdateReport ekf_update(const Model& model, int mode, ObservationPolicy policy,
                        const typename Model::Measurement& y, typename Model::State& x,
                        Covariance<Model::kStateDim>& P,
                        const typename Model::Measurement* previous_reading = nullptr,
                        RowBias<Model::kMeasurementDim>* bias = nullptr);

namespace detail {

/// ekf_update without the posterior check, and on failure (x, P) may be left part-updated: the
/// caller, which holds a copy of the prediction, restores it.
template <HybridModel Model>
UpdateReport update_in_place(const Model& model, int mode, ObservationPolicy policy,
                             const typename Model::Measurement& y, typename Model::State& x,
                             Covariance<Model::kStateDim>& P, const typename Model::Measurement* previous_reading) {
  constexpr int N = Model::kStateDim;
  constexpr int M = Model::kMeasurementDim;
  const auto& observation = model.observation(mode);
  const Eigen::Index m = y.size();

  RowMask<M> has_reading(m);
  Vector<M> residual;
  if constexpr (N == M) {
    // H = I (Observation::identity_H): y - x, without the 12 x 12 product (which equals x
    // exactly for finite x).
    if (observation.identity_H)
      residual = y - x;
    else
      residual = y - observation.H * x;
  } else {
    residual = y - observation.H * x;
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    has_reading[i] = !std::isnan(y[i]);
    if (has_reading[i] && observation.angular[i]) residual[i] = wrap_angle(residual[i], observation.full_turn);
  }
  const RowMask<M> no_rows = RowMask<M>::Constant(m, false);
  // A stuck row's reading carries no information on the state: from here on it counts as absent.
  // With no previous fresh reading (the first one) "stuck" cannot be told from "working": the row
  // is then scored as an ordinary one, so that every mode's likelihood keeps the same dimension.
  double stuck_log_likelihood = 0.0, stuck_quadratic = 0.0;
  int stuck_rows = 0;
  if (observation.has_stuck_rows) {
    for (Eigen::Index i = 0; i < m; ++i) {
      if (!has_reading[i] || !observation.stuck[i]) continue;
      if (previous_reading == nullptr || std::isnan((*previous_reading)[i])) continue;
      has_reading[i] = false;
      const double change = y[i] - (*previous_reading)[i];
      const double variance = observation.stuck_variance[i];
      stuck_log_likelihood -= 0.5 * (change * change / variance + std::log(2.0 * std::numbers::pi * variance));
      stuck_quadratic += change * change / variance;
      ++stuck_rows;
    }
  }
  if constexpr (N == M && N != Eigen::Dynamic) {
    if (observation.identity_H && observation.diagonal_R) {
      UpdateReport report =
          detail::sequential_update(observation, policy, residual, has_reading, stuck_log_likelihood, x, P);
      report.innovation_square += stuck_quadratic;
      report.likelihood_rows += stuck_rows;
      return report;
    }
  }
  const RowMask<M> suspect_reading = has_reading && observation.suspect;

  detail::MaskedInnovation<N, M> update;
  if (policy == ObservationPolicy::inflate)
    detail::mask_innovation(observation, residual, has_reading, suspect_reading, update);
  else
    detail::mask_innovation<N, M>(observation, residual, has_reading && !observation.suspect, no_rows,
                                  update);

  const Matrix<M, N> HP = detail::product(update.H, P);
  const Eigen::LLT<Covariance<M>> S_factor(detail::product(HP, update.H.transpose()) + update.R);
  UpdateReport report;
  report.update_rows = update.rows;
  report.log_likelihood = -std::numeric_limits<double>::infinity();
  if (S_factor.info() != Eigen::Success) {
    report.status = FilterStatus::not_positive_definite;
    return report;
  }

  if (policy == ObservationPolicy::discard && suspect_reading.any()) {
    // The likelihood lives in the full measurement space (every row with a reading), the
    // suspect rows scored with S + V: a second factorisation.
    detail::MaskedInnovation<N, M> full;
    detail::mask_innovation(observation, residual, has_reading, suspect_reading, full);
    const Eigen::LLT<Covariance<M>> S_full_factor(
        detail::product(detail::product(full.H, P), full.H.transpose()) + full.R);
    if (S_full_factor.info() != Eigen::Success) {
      report.status = FilterStatus::not_positive_definite;
      return report;
    }
    report.likelihood_rows = full.rows;
    report.log_likelihood =
        detail::gaussian_log_density(S_full_factor, full.residual, full.rows, report.innovation_square);
  } else {
    report.likelihood_rows = update.rows;
    report.log_likelihood =
        detail::gaussian_log_density(S_factor, update.residual, update.rows, report.innovation_square);
  }
  report.log_likelihood += stuck_log_likelihood;
  report.innovation_square += stuck_quadratic;
  report.likelihood_rows += stuck_rows;
  if (!std::isfinite(report.log_likelihood)) {
    report.status = FilterStatus::non_finite;
    report.log_likelihood = -std::numeric_limits<double>::infinity();
    return report;
  }

  // K^T = S^-1 H P, since S and P are symmetric: one solve with the factor already computed.
  const Matrix<N, M> K = S_factor.solve(HP).transpose();
  x += K * update.residual;
  const Matrix<N, N> I_KH = Matrix<N, N>::Identity(P.rows(), P.cols()) - detail::product(K, update.H);
  const Covariance<N> P_joseph = detail::product(detail::product(I_KH, P), I_KH.transpose()) +
                                 detail::product(detail::product(K, update.R), K.transpose());
  P = 0.5 * (P_joseph + P_joseph.transpose());
  return report;
}

}  // namespace detail

namespace detail {

/// The drifting rows of ekf_update, after the update of the others: their likelihood (added to
/// `report`), and their biases' prediction and update (a two-state Kalman filter per row).
template <int N, int M>
void score_drift_rows(const Observation<N, M>& observation, const Vector<M>& y, const Vector<N>& x,
                      const Covariance<N>& P, RowBias<M>& bias, UpdateReport& report) {
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    if (!observation.drift[i]) continue;
    // The prediction: b += T d, d walks.
    const double T = observation.drift_step;
    bias.mean[i] += T * bias.rate[i];
    bias.variance[i] += T * (2.0 * bias.covariance[i] + T * bias.rate_variance[i]);
    bias.covariance[i] += T * bias.rate_variance[i];
    bias.rate_variance[i] += observation.drift_rate_variance[i];
    if (std::isnan(y[i])) continue;
    const double variance = bias.variance[i];
    double e = y[i] - observation.H.row(i).dot(x) - bias.mean[i];
    if (observation.angular[i]) e = wrap_angle(e, observation.full_turn);
    const double s = observation.H.row(i).dot(P * observation.H.row(i).transpose()) + observation.R(i, i) + variance;
    report.log_likelihood -= 0.5 * (e * e / s + std::log(2.0 * std::numbers::pi * s));
    report.innovation_square += e * e / s;
    ++report.likelihood_rows;
    const double gain = variance / s, rate_gain = bias.covariance[i] / s;
    bias.mean[i] += gain * e;
    bias.rate[i] += rate_gain * e;
    bias.variance[i] -= gain * gain * s;
    bias.rate_variance[i] -= rate_gain * rate_gain * s;
    bias.covariance[i] -= gain * rate_gain * s;
  }
}

}  // namespace detail

template <HybridModel Model>
UpdateReport ekf_update(const Model& model, int mode, ObservationPolicy policy,
                        const typename Model::Measurement& y, typename Model::State& x,
                        Covariance<Model::kStateDim>& P, const typename Model::Measurement* previous_reading,
                        RowBias<Model::kMeasurementDim>* bias) {
  const typename Model::State x_predicted = x;
  const Covariance<Model::kStateDim> P_predicted = P;
  const auto& observation = model.observation(mode);
  const bool drifting = observation.has_drift_rows && bias != nullptr;
  const typename Model::Measurement* update_rows = &y;
  typename Model::Measurement without_drift;
  if (drifting) {  // the drifting rows leave the update: no reading there, for it
    without_drift = y;
    for (Eigen::Index i = 0; i < y.size(); ++i)
      if (observation.drift[i]) without_drift[i] = std::numeric_limits<double>::quiet_NaN();
    update_rows = &without_drift;
  }
  UpdateReport report = detail::update_in_place(model, mode, policy, *update_rows, x, P, previous_reading);
  if (report.status == FilterStatus::ok && !detail::posterior_valid(x, P)) {
    report.status = FilterStatus::covariance_not_positive_semidefinite;
    report.log_likelihood = -std::numeric_limits<double>::infinity();
  }
  if (report.status == FilterStatus::ok && drifting) {
    detail::score_drift_rows(observation, y, x, P, *bias, report);
    if (!std::isfinite(report.log_likelihood)) {
      report.status = FilterStatus::non_finite;
      report.log_likelihood = -std::numeric_limits<double>::infinity();
    }
  }
  if (report.status != FilterStatus::ok) {
    x = x_predicted;
    P = P_predicted;
  }
  return report;
}

/// One full mode-matched cycle (Table 2 steps 2.1-2.7 and 3.1): predict with u(k), update with
/// y(k). On entry (x, P) is the estimate the cycle starts from (x0_j, P0_j); on exit the
/// posterior (x_j(k|k), P_j(k|k)), or the prediction if the update failed.
template <HybridModel Model>
UpdateReport ekf_cycle(const Model& model, int mode, ObservationPolicy policy,
                       const typename Model::Input& u, const typename Model::Measurement& y,
                       typename Model::State& x, Covariance<Model::kStateDim>& P,
                       const typename Model::Measurement* previous_reading = nullptr) {
  ekf_predict(model, mode, u, x, P);
  return ekf_update(model, mode, policy, y, x, P, previous_reading);
}

/// The single-mode EKF: the paper's SCS baseline, which assumes one mode (normally the healthy
/// one, 0) throughout. The filter owns a copy of its model.
template <HybridModel Model>
class Ekf {
 public:
  using State = typename Model::State;
  using Input = typename Model::Input;
  using Measurement = typename Model::Measurement;
  using StateCovariance = Covariance<Model::kStateDim>;

  explicit Ekf(Model model, int mode = 0, ObservationPolicy policy = ObservationPolicy::drop)
      : model_(std::move(model)),
        mode_(mode),
        policy_(policy),
        x_(State::Zero(model_.state_dim())),
        P_(StateCovariance::Identity(model_.state_dim(), model_.state_dim())) {}

  /// Start from x(0) with covariance P(0).
  void reset(const State& x0, const StateCovariance& P0) {
    x_ = x0;
    P_ = P0;
    log_likelihood_ = 0.0;
    status_ = FilterStatus::ok;
  }

  /// One cycle: predict with u(k), update with y(k). Returns the status (also status()).
  FilterStatus step(const Input& u, const Measurement& y) {
    const UpdateReport report = ekf_cycle(model_, mode_, policy_, u, y, x_, P_);
    log_likelihood_ = report.log_likelihood;
    status_ = report.status;
    return status_;
  }

  const State& mean() const { return x_; }
  const StateCovariance& covariance() const { return P_; }
  /// log N(r; 0, S) of the last step.
  double log_likelihood() const { return log_likelihood_; }
  FilterStatus status() const { return status_; }
  const Model& model() const { return model_; }

 private:
  Model model_;
  int mode_;
  ObservationPolicy policy_;
  State x_;
  StateCovariance P_;
  double log_likelihood_ = 0.0;
  FilterStatus status_ = FilterStatus::ok;
};

}  // namespace copterhealth::hybrid
