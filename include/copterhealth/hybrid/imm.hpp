// The interacting multiple model estimator: the classic IMM of Table 2 and the modified IMM of
// Table 3 (Remark 6), one class switched by ImmOptions (options.hpp):
//   covariance = mixed                 Table 2 step 1.4 (classic)
//   covariance = own | mixed_no_spread Table 3 step 1.4, the two readings of its misprint
//   transition_update = relabel        Table 3 step 5, Pi(k) = Theta Pi(k-1) Theta
// With covariance = mixed and transition_update = none the code path is Table 2 exactly.
//
// Notation (Table 2; modes are 0-based here, 1-based in the paper):
//   mu_i(k-1)    mode probabilities after the previous cycle      log_mu_
//   mu_j(k|k-1)  predicted mode probabilities                      log_predicted_
//   mu_ij(k-1)   mixing probabilities P{q_i(k-1) | q_j(k), Y^k-1}  mixing_(i, j)
//   x0_j, P0_j   the estimate mode j's filter starts from          mixed_x_, mixed_P_
//   x_j, P_j     mode j's posterior                                x_, P_
//   L_j          mode j's likelihood                               log_likelihood_
//   x, P         the fused estimate                                fused_x_, fused_P_
//
// Mode probabilities are kept as logarithms: the likelihoods of a measurement of a dozen rows
// can differ by hundreds of nats between modes, and their exponentials underflow.
// Every sum of probabilities is a log-sum-exp; no division by a predicted probability that is
// zero ever happens. Each posterior mode probability is floored at kModeProbabilityFloor, so a
// mode the data have ruled out can come back when they favour it again, even when the Markov
// chain gives it no inflow (a zero column of Pi, or a chain near the identity).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "copterhealth/hybrid/ekf.hpp"
#include "copterhealth/hybrid/model.hpp"
#include "copterhealth/hybrid/options.hpp"

namespace copterhealth::hybrid {

/// Lower bound on every posterior mode probability (Table 2 step 3.2). It is far below any
/// probability that matters (the recognition threshold is 0.9, the paper's smallest transition
/// probability 0.01) and still a normal double, so exp(log mu) never flushes to zero. A mode at
/// the floor comes back after about -log(1e-300) = 691 nats of evidence in its favour.
inline constexpr double kModeProbabilityFloor = 1e-300;

/// Terms of the interaction's and the fusion's weighted sums (Table 2 steps 1.3-1.4 and 4) whose
/// weight is below this are left out [choice, docs/imm.md]. The weights of each sum add up to 1,
/// so such a term is below 1e-200 relative to the weights and cannot change a rounded sum unless
/// the state or covariance it weighs is some 1e180 times larger than the result. What it avoids:
/// a mode at the floor gives weights near 1e-300, whose products with covariance entries below
/// 1e-8 are subnormal numbers, each operation on which costs about a hundred cycles on Intel
/// cores (the 7-mode cycle ran 3x slower for it).
inline constexpr double kNegligibleWeight = 1e-200;

namespace detail {

/// log(sum_i exp(v_i)), exact for entries of very different size; -inf when all are -inf.
template <class Derived>
double log_sum_exp(const Eigen::DenseBase<Derived>& values) {
  const double largest = values.maxCoeff();
  if (largest == -std::numeric_limits<double>::infinity()) return largest;
  return largest + std::log((values.derived().array() - largest).exp().sum());
}

}  // namespace detail

template <HybridModel Model>
class Imm {
 public:
  static constexpr int kStateDim = Model::kStateDim;
  static constexpr int kModeCount = Model::kModeCount;
  using State = typename Model::State;
  using Input = typename Model::Input;
  using Measurement = typename Model::Measurement;
  using StateCovariance = Covariance<kStateDim>;
  using ModeVector = Vector<kModeCount>;
  using TransitionMatrix = Matrix<kModeCount, kModeCount>;

  /// `transition` is Pi(0): transition(i, j) = P{q(k) = j | q(k-1) = i}, rows summing to 1.
  /// `initial_mode_probabilities` is mu(0), non-negative; it is normalised here. Every mode's
  /// filter starts from (x0, P0). Throws std::invalid_argument on sizes that do not match the
  /// model or on a Pi or mu(0) that is not a probability distribution (a programmer error: the
  /// file readers refuse such input with a message naming the field).
  Imm(Model model, const ImmOptions& options, const TransitionMatrix& transition,
      const ModeVector& initial_mode_probabilities, const State& x0, const StateCovariance& P0)
      : model_(std::move(model)),
        options_(options),
        mode_count_(model_.mode_count()),
        transition_(transition),
        initial_transition_(transition),
        log_transition_(transition.array().log().matrix()),
        x_(per_mode_filled<kModeCount>(mode_count_, x0)),
        P_(per_mode_filled<kModeCount>(mode_count_, P0)),
        mixed_x_(x_),
        mixed_P_(P_),
        fused_x_(x0),
        fused_P_(P0),
        bias_(per_mode_filled<kModeCount>(mode_count_, RowBias<Model::kMeasurementDim>(model_.measurement_dim()))),
        last_reading_(Measurement::Constant(model_.measurement_dim(), std::numeric_limits<double>::quiet_NaN())) {
    for (int j = 0; j < mode_count_; ++j) has_drift_modes_ = has_drift_modes_ || model_.observation(j).has_drift_rows;
    check_arguments(initial_mode_probabilities, x0, P0);
    mu_ = initial_mode_probabilities / initial_mode_probabilities.sum();
    log_mu_ = mu_.array().log().matrix();
    log_predicted_ = log_mu_;
    log_likelihood_ = ModeVector::Zero(mode_count_);
    innovation_square_ = ModeVector::Zero(mode_count_);
    innovation_rows_ = ModeVector::Zero(mode_count_);
    const Measurement no_rows = Measurement::Zero(model_.measurement_dim());
    row_square_ = row_variance_ = row_state_variance_ = per_mode_filled<kModeCount>(mode_count_, no_rows);
    row_square_sum_ = row_variance_sum_ = row_state_variance_sum_ = no_rows;
    mixing_ = TransitionMatrix::Zero(mode_count_, mode_count_);
    // Table 3 step 5.1 needs q(k-1) before any mode has been recognised: the mode that mu(0)
    // makes most likely.
    mu_.maxCoeff(&last_recognised_mode_);
  }

  /// One cycle k, in the order of Table 2 (and Table 3): interaction with mu(k-1) and Pi(k-1);
  /// mode-matched prediction with u(k) and update with y(k); mode probabilities; fusion; mode
  /// recognition; transition-matrix update (Table 3 step 5, if enabled). A NaN entry of y is
  /// "no reading this step". Returns the status (also status()): not ok if some mode's filter
  /// failed numerically; that mode then keeps its prediction and gets likelihood zero.
  FilterStatus step(const Input& u, const Measurement& y) {
    predict(u);
    return update(y);
  }

  /// The first half of step(): interaction (Table 2 step 1) and each mode's prediction with
  /// u(k) (steps 2.1-2.2). mode_mean(j) and mode_covariance(j) are then the predictions.
  void predict(const Input& u) {
    interact();
    for (int j = 0; j < mode_count_; ++j) {
      const std::size_t jj = index(j);
      x_[jj] = mixed_x_[jj];
      P_[jj] = mixed_P_[jj];
      ekf_predict(model_, j, u, x_[jj], P_[jj]);
    }
    predicted_ = true;
  }

  /// The second half of step(), after predict(): each mode's update with y(k) (Table 2 steps
  /// 2.3-2.7, 3.1), mode probabilities, fusion, mode recognition and the transition-matrix
  /// update. Throws std::logic_error when predict() has not been called since the last update.
  FilterStatus update(const Measurement& y) {
    if (!predicted_) throw std::logic_error("Imm::update: predict() must come first in every cycle");
    predicted_ = false;
    status_ = FilterStatus::ok;
    if (options_.consistency_memory > 0.0)
      for (int j = 0; j < mode_count_; ++j) row_evidence(j, y);
    for (int j = 0; j < mode_count_; ++j) {
      const std::size_t jj = index(j);
      const UpdateReport report = ekf_update(model_, j, options_.policy, y, x_[jj], P_[jj], &last_reading_, &bias_[jj]);
      // -inf on failure: the mode is not believed.
      log_likelihood_[j] = report.log_likelihood - model_.observation(j).likelihood_penalty;
      if (report.status != FilterStatus::ok && status_ == FilterStatus::ok) status_ = report.status;
      const bool scored = report.status == FilterStatus::ok;
      innovation_square_[j] = scored ? report.innovation_square : 0.0;
      innovation_rows_[j] = scored ? report.likelihood_rows : 0.0;
    }
    // The last fresh reading of every row, for modes that explain a row as stuck.
    for (Eigen::Index i = 0; i < y.size(); ++i)
      if (!std::isnan(y[i])) last_reading_[i] = y[i];
    update_mode_probabilities();
    if (options_.consistency_memory > 0.0) update_consistency();
    fuse();
    recognise_mode();
    if (options_.transition_update == TransitionUpdate::relabel) update_transition_matrix();
    return status_;
  }

  /// mu_j(k), Table 2 step 3.2: summing to 1; after a step none is below kModeProbabilityFloor
  /// (up to rounding). Before the first step, mu(0) normalised.
  const ModeVector& mode_probabilities() const { return mu_; }
  /// log mu_j(k): the values the filter computes with; mode_probabilities() is their exp.
  const ModeVector& log_mode_probabilities() const { return log_mu_; }
  /// Table 2 step 3.3: argmax_j mu_j(k) if that probability reaches mu_T, else -1 (0-based).
  int recognised_mode() const { return recognised_mode_; }
  /// Table 2 step 4.1: x(k|k) = sum_j mu_j(k) x_j(k|k).
  const State& mean() const { return fused_x_; }
  /// Table 2 step 4.2: P(k|k) = sum_j mu_j(k) [P_j + (x - x_j)(x - x_j)^T] (with the spread).
  const StateCovariance& covariance() const { return fused_P_; }
  /// x_j(k|k), P_j(k|k): mode j's posterior (Table 2 steps 2.6-2.7).
  const State& mode_mean(int mode) const { return x_[index(mode)]; }
  const StateCovariance& mode_covariance(int mode) const { return P_[index(mode)]; }
  /// log L_j(k), Table 2 step 3.1, less the observation's likelihood_penalty (-inf if mode j's
  /// update failed).
  double mode_log_likelihood(int mode) const { return log_likelihood_[mode]; }
  /// Mode j's estimate of the biases of its drifting rows (zero for a mode without such rows).
  const RowBias<Model::kMeasurementDim>& mode_bias(int mode) const { return bias_[index(mode)]; }
  /// Self-awareness (ImmOptions::consistency_memory; docs/imm.md): the windowed normalised
  /// innovation squared per degree of freedom of the most probable mode of each step, about 1
  /// when the modes explain the data; NaN when off or before any reading.
  double consistency() const { return consistency_; }
  /// Whether no mode explains the data: consistency() above ImmOptions::unexplained_ratio once
  /// the window has filled. No mode is then recognised.
  bool unexplained() const { return unexplained_; }
  /// The factor the modes' covariances are to be read with for the health degree while
  /// unexplained, else 1: the excess of the windowed innovation power over its prediction laid on
  /// the state, max_i 1 + max(0, sum r_i^2 - sum S_ii) / sum (H P H^T)_ii over the rows of each
  /// step's most probable mode (S with V on its suspect rows; stuck and drifting rows left out).
  /// The filter itself does not use it.
  double uncertainty_scale() const { return unexplained_ ? uncertainty_scale_ : 1.0; }
  /// Pi(k), the matrix the next cycle mixes with (changes only under TransitionUpdate::relabel).
  const TransitionMatrix& transition() const { return transition_; }
  FilterStatus status() const { return status_; }
  const ImmOptions& options() const { return options_; }
  const Model& model() const { return model_; }
  /// The model, to change between steps: a model whose noise depends on the step (a step
  /// length that varies, a sensor's own accuracy report) is updated here before step().
  /// Its sizes and mode count must not change.
  Model& model() { return model_; }
  int mode_count() const { return mode_count_; }

 private:
  static std::size_t index(int mode) { return static_cast<std::size_t>(mode); }

  void check_arguments(const ModeVector& mu0, const State& x0, const StateCovariance& P0) const {
    const int n = model_.state_dim();
    const int r = mode_count_;
    auto refuse = [](const std::string& message) { throw std::invalid_argument("Imm: " + message); };
    if (transition_.rows() != r || transition_.cols() != r) refuse("Pi must be mode_count x mode_count");
    if (mu0.size() != r) refuse("mu(0) must have mode_count entries");
    if (x0.size() != n || P0.rows() != n || P0.cols() != n) refuse("x0, P0 must match the state dimension");
    if (!(transition_.array() >= 0.0).all() || !transition_.allFinite())
      refuse("Pi must have finite non-negative entries");
    if (((transition_.rowwise().sum().array() - 1.0).abs() > 1e-9).any()) refuse("rows of Pi must sum to 1");
    if (!(mu0.array() >= 0.0).all() || !mu0.allFinite() || !(mu0.sum() > 0.0))
      refuse("mu(0) must be finite, non-negative, with a positive sum");
    if (!(options_.recognition_threshold >= 0.0 && options_.recognition_threshold <= 1.0))
      refuse("the recognition threshold mu_T must lie in [0, 1]");
    if (options_.transition_update == TransitionUpdate::relabel && has_drift_modes_) {
      // keep_drift_links gives row i the diagonal pi_jj + onset_j - onset_i for any two other modes.
      double largest_onset = 0.0, smallest_kept = std::numeric_limits<double>::infinity();
      for (int a = 0; a < r; ++a) {
        if (model_.observation(a).has_drift_rows) continue;
        double onset = 0.0;
        for (int d = 0; d < r; ++d)
          if (model_.observation(d).has_drift_rows) onset += transition_(a, d);
        largest_onset = std::max(largest_onset, onset);
        smallest_kept = std::min(smallest_kept, transition_(a, a) + onset);
      }
      if (smallest_kept < largest_onset)
        refuse("with relabel, each mode's persistence plus its drift onsets must reach every mode's drift onsets");
    }
  }

  /// Table 2 step 1 (Table 3 step 1 for the covariance settings).
  void interact() {
    constexpr double kMinusInfinity = -std::numeric_limits<double>::infinity();
    for (int j = 0; j < mode_count_; ++j) {
      // Step 1.1: log mu_j(k|k-1) = log sum_i pi_ij mu_i(k-1).
      log_predicted_[j] = detail::log_sum_exp(log_transition_.col(j) + log_mu_);
      // Step 1.2: mu_ij = pi_ij mu_i / mu_j(k|k-1). A mode that no mode can reach (zero
      // predicted probability) has no conditional past to mix: its filter carries on alone.
      if (log_predicted_[j] == kMinusInfinity) {
        mixing_.col(j).setZero();
        mixing_(j, j) = 1.0;
      } else {
        mixing_.col(j) = ((log_transition_.col(j) + log_mu_).array() - log_predicted_[j]).exp().matrix();
      }
    }
    for (int j = 0; j < mode_count_; ++j) {
      const std::size_t jj = index(j);
      // Step 1.3: x0_j = sum_i mu_ij x_i(k-1|k-1).
      mixed_x_[jj].setZero();
      for (int i = 0; i < mode_count_; ++i)
        if (mixing_(i, j) >= kNegligibleWeight) mixed_x_[jj] += mixing_(i, j) * x_[index(i)];
      // Step 1.4.
      switch (options_.covariance) {
        case CovarianceSetting::mixed:  // Table 2: sum_i mu_ij [P_i + (x_i - x0_j)(x_i - x0_j)^T]
          mixed_P_[jj].setZero();
          for (int i = 0; i < mode_count_; ++i) {
            if (mixing_(i, j) < kNegligibleWeight) continue;
            const State spread = x_[index(i)] - mixed_x_[jj];
            add_lower(mixed_P_[jj], mixing_(i, j), P_[index(i)], spread);
          }
          detail::mirror_lower(mixed_P_[jj]);
          break;
        case CovarianceSetting::own:  // Table 3 reading (a): P0_j = P_j(k-1|k-1)
          mixed_P_[jj] = P_[jj];
          break;
        case CovarianceSetting::mixed_no_spread:  // Table 3 reading (b): sum_i mu_ij P_i
          mixed_P_[jj].setZero();
          for (int i = 0; i < mode_count_; ++i)
            if (mixing_(i, j) >= kNegligibleWeight) add_lower(mixed_P_[jj], mixing_(i, j), P_[index(i)]);
          detail::mirror_lower(mixed_P_[jj]);
          break;
      }
    }
  }

  /// Table 2 step 3.2 in the log domain: log mu_j(k) = log mu_j(k|k-1) + log L_j - log c,
  /// c = sum_i mu_i(k|k-1) L_i; then the floor.
  void update_mode_probabilities() {
    const double log_normaliser = detail::log_sum_exp(log_predicted_ + log_likelihood_);
    if (log_normaliser == -std::numeric_limits<double>::infinity()) {
      // Every mode's update failed (status_ says so): nothing was learnt from y(k).
      log_mu_ = (log_predicted_.array() - detail::log_sum_exp(log_predicted_)).matrix();
    } else {
      log_mu_ = ((log_predicted_ + log_likelihood_).array() - log_normaliser).matrix();
    }
    const double log_floor = std::log(kModeProbabilityFloor);
    if ((log_mu_.array() < log_floor).any()) {
      log_mu_ = log_mu_.cwiseMax(log_floor);
      log_mu_.array() -= detail::log_sum_exp(log_mu_);
    }
    mu_ = log_mu_.array().exp().matrix();
  }

  /// Table 2 step 4 (Table 3 step 4 prints only 4.1; the covariance is computed for both).
  void fuse() {
    fused_x_.setZero();
    for (int j = 0; j < mode_count_; ++j)
      if (mu_[j] >= kNegligibleWeight) fused_x_ += mu_[j] * x_[index(j)];
    fused_P_.setZero();
    for (int j = 0; j < mode_count_; ++j) {
      if (mu_[j] < kNegligibleWeight) continue;
      const State spread = x_[index(j)] - fused_x_;
      add_lower(fused_P_, mu_[j], P_[index(j)], spread);
    }
    detail::mirror_lower(fused_P_);
  }

  /// The lower triangle of `sum` += weight [P + spread spread^T]: a term of Table 2 steps 1.4
  /// and 4.2, whose callers mirror the sum once it is complete (lower_triangle.hpp). The P_j are
  /// symmetric (ekf_cycle's posteriors are, exactly; a prediction kept after a failed update is
  /// read through its lower triangle).
  static void add_lower(StateCovariance& sum, double weight, const StateCovariance& P, const State& spread) {
    detail::for_each_column<kStateDim>(sum.cols(), [&](auto c) {
      detail::lower_column(sum, c) +=
          weight * (detail::lower_column(P, c) + detail::from_row(spread, c) * spread[Eigen::Index{c}]);
    });
  }
  /// The same without the spread term (Table 3 step 1.4, reading (b)).
  static void add_lower(StateCovariance& sum, double weight, const StateCovariance& P) {
    detail::for_each_column<kStateDim>(sum.cols(),
                                       [&](auto c) { detail::lower_column(sum, c) += weight * detail::lower_column(P, c); });
  }

  /// Table 2 step 3.3.
  void recognise_mode() {
    int most_likely = 0;
    const double largest = mu_.maxCoeff(&most_likely);
    recognised_mode_ = largest >= options_.recognition_threshold && !unexplained_ ? most_likely : -1;
  }

  /// Mode j's residual r_i^2, its predicted variance S_ii and the state's part (H P H^T)_ii of it
  /// at its prediction, row by row (zero for rows without a reading, stuck or drifting rows).
  void row_evidence(int j, const Measurement& y) {
    const std::size_t jj = index(j);
    const auto& observation = model_.observation(j);
    for (Eigen::Index i = 0; i < y.size(); ++i) {
      const bool skipped = std::isnan(y[i]) || (observation.has_stuck_rows && observation.stuck[i]) ||
                           (observation.has_drift_rows && observation.drift[i]);
      double r = 0.0, state = 0.0;
      if (!skipped) {
        if (observation.identity_H) {  // H = I: row i reads state i
          r = y[i] - x_[jj][i];
          state = P_[jj](i, i);
        } else {
          r = y[i] - observation.H.row(i).dot(x_[jj]);
          state = observation.H.row(i).dot(P_[jj] * observation.H.row(i).transpose());
        }
        if (observation.angular[i]) r = wrap_angle(r, observation.full_turn);
      }
      const double anomaly = observation.suspect[i] ? observation.anomaly_variance[i] : 0.0;
      row_square_[jj][i] = r * r;
      row_state_variance_[jj][i] = state;
      row_variance_[jj][i] = skipped ? 0.0 : state + observation.R(i, i) + anomaly;
    }
  }

  /// The window of the consistency test: each step adds the r^T S^-1 r and the degrees of freedom
  /// of the mode most probable after it, so the test follows the mode the filter believes in at
  /// each step (a window per mode would carry, into a status that has just begun, the evidence of
  /// the steps before it was the right one; weighting all modes by mu_j would let an unlikely mode's
  /// huge residuals dominate). Exponential forgetting, memory consistency_memory steps.
  void update_consistency() {
    const double keep = 1.0 - 1.0 / std::max(options_.consistency_memory, 1.0);
    int best = 0;
    mu_.maxCoeff(&best);
    innovation_square_sum_ = keep * innovation_square_sum_ + innovation_square_[best];
    innovation_rows_sum_ = keep * innovation_rows_sum_ + innovation_rows_[best];
    const std::size_t b = index(best);
    row_square_sum_ = keep * row_square_sum_ + row_square_[b];
    row_variance_sum_ = keep * row_variance_sum_ + row_variance_[b];
    row_state_variance_sum_ = keep * row_state_variance_sum_ + row_state_variance_[b];
    uncertainty_scale_ = 1.0;
    for (Eigen::Index i = 0; i < row_square_sum_.size(); ++i) {
      if (!(row_state_variance_sum_[i] > 0.0)) continue;
      const double excess = std::max(0.0, row_square_sum_[i] - row_variance_sum_[i]);
      uncertainty_scale_ = std::max(uncertainty_scale_, 1.0 + excess / row_state_variance_sum_[i]);
    }
    consistency_ = innovation_rows_sum_ > 0.0 ? innovation_square_sum_ / innovation_rows_sum_
                                              : std::numeric_limits<double>::quiet_NaN();
    ++consistency_steps_;
    unexplained_ = options_.unexplained_ratio > 0.0 && consistency_steps_ >= options_.consistency_memory &&
                   consistency_ > options_.unexplained_ratio;
  }

  /// Table 3 step 5 with our reading of the missing eq. (16) (docs/imm.md): Theta exchanges
  /// modes i = the last recognised mode and j = the mode recognised now, so
  /// Theta Pi Theta swaps rows i, j and columns i, j: the mode now recognised takes over the
  /// row and column the previous one had. Theta = I when i == j or no mode is recognised now.
  void update_transition_matrix() {
    if (recognised_mode_ < 0) return;  // keeps last_recognised_mode_: "no mode" does not reset it
    // A drifting mode keeps its own rows: its onset and end rates are the model's (docs/drift.md),
    // and one that took the healthy row's persistence would outlast the drift it explained.
    if (model_.observation(recognised_mode_).has_drift_rows) return;
    const int i = last_recognised_mode_;
    const int j = recognised_mode_;
    if (i != j) {
      transition_.row(i).swap(transition_.row(j));
      transition_.col(i).swap(transition_.col(j));
      keep_drift_links(i, j);
      log_transition_ = transition_.array().log().matrix();
    }
    last_recognised_mode_ = j;
  }

  /// Undoes the exchange of rows and columns i, j for the drifting modes' entries: a drifting
  /// mode stays entered from and left for the modes the model says (docs/drift.md), whatever
  /// mode is recognised. Exchanged with a recognised anomaly, the drifting modes would be left
  /// for that anomaly's mode and stay tied to it after it ends. The diagonals of rows i and j
  /// then take up the difference of their onsets, so every row still sums to 1 (the constructor
  /// checks that they can). Last, each drifting mode's persistence keeps its ratio in Pi(0) to
  /// that of the mode it is entered from: a healthy mode exchanged into an anomaly's row (0.88
  /// against 0.97) would otherwise be outlasted on its own data by a drifting mode that fits them
  /// as well.
  void keep_drift_links(int i, int j) {
    if (!has_drift_modes_) return;
    for (int d = 0; d < mode_count_; ++d) {
      if (!model_.observation(d).has_drift_rows) continue;
      std::swap(transition_(d, i), transition_(d, j));
      std::swap(transition_(i, d), transition_(j, d));
    }
    for (const int row : {i, j}) transition_(row, row) += 1.0 - transition_.row(row).sum();
    for (int d = 0; d < mode_count_; ++d) {
      if (!model_.observation(d).has_drift_rows) continue;
      int parent = -1;  // the mode with the largest onset into d
      for (int a = 0; a < mode_count_; ++a)
        if (!model_.observation(a).has_drift_rows && initial_transition_(a, d) > 0.0 &&
            (parent < 0 || initial_transition_(a, d) > initial_transition_(parent, d)))
          parent = a;
      if (parent < 0 || !(initial_transition_(parent, parent) > 0.0) || initial_transition_(d, d) >= 1.0) continue;
      const double ratio = transition_(parent, parent) / initial_transition_(parent, parent);
      const double stay = std::min(1.0, initial_transition_(d, d) * ratio);
      const double leave = (1.0 - stay) / (1.0 - initial_transition_(d, d));
      for (int b = 0; b < mode_count_; ++b) transition_(d, b) = b == d ? stay : initial_transition_(d, b) * leave;
    }
  }

  Model model_;
  ImmOptions options_;
  int mode_count_;
  TransitionMatrix transition_;          // Pi(k)
  TransitionMatrix initial_transition_;  // Pi(0)
  TransitionMatrix log_transition_;      // log pi_ij(k), -inf where pi_ij = 0
  TransitionMatrix mixing_;              // mu_ij(k-1): column j is mode j's mixing distribution
  ModeVector mu_;
  ModeVector log_mu_;
  ModeVector log_predicted_;
  ModeVector log_likelihood_;
  PerMode<State, kModeCount> x_;
  PerMode<StateCovariance, kModeCount> P_;
  PerMode<State, kModeCount> mixed_x_;
  PerMode<StateCovariance, kModeCount> mixed_P_;
  State fused_x_;
  StateCovariance fused_P_;
  // Each mode's biases of its drifting rows (Observation::has_drift_rows): the mode's own memory,
  // not mixed (docs/drift.md): mixed with the other modes' zero biases at every step, a drift
  // mode the data do not yet favour would forget the residuals it has seen, and a slow drift
  // could never build up evidence for it.
  PerMode<RowBias<Model::kMeasurementDim>, kModeCount> bias_;
  Measurement last_reading_;         // last fresh (non-NaN) reading of each row; NaN before any
  // Self-awareness: each mode's r^T S^-1 r and its degrees of freedom this step, and the windowed
  // sums of the most probable mode's.
  ModeVector innovation_square_;
  ModeVector innovation_rows_;
  double innovation_square_sum_ = 0.0;
  double innovation_rows_sum_ = 0.0;
  // Row by row, each mode's r_i^2, S_ii and (H P H^T)_ii this step, and their windowed sums for
  // the most probable mode of each step (uncertainty_scale()).
  PerMode<Measurement, kModeCount> row_square_, row_variance_, row_state_variance_;
  Measurement row_square_sum_, row_variance_sum_, row_state_variance_sum_;
  double uncertainty_scale_ = 1.0;
  double consistency_ = std::numeric_limits<double>::quiet_NaN();
  double consistency_steps_ = 0.0;
  bool unexplained_ = false;
  int recognised_mode_ = -1;
  int last_recognised_mode_ = 0;  // q(k-1) of Table 3 step 5.1
  bool has_drift_modes_ = false;  // some mode's observation has drifting rows
  FilterStatus status_ = FilterStatus::ok;
  bool predicted_ = false;  // predict() has run since the last update()
};

}  // namespace copterhealth::hybrid
