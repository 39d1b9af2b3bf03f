// Predicted health (beyond the paper, docs/health-prediction.md): for a horizon of N steps,
//   H_N(k) = P(the position stays in the health set at every step k+1..k+N | data up to k),
// the paper's interval health of Definition 3 (eq. 12) over the next N steps, as a forecast.
// A model samples trajectories of the position from the estimate at k (stratified over its modes)
// and reports the step at which each first leaves the set; this layer turns the first exits into
// H_N for each horizon and knows nothing of the model that made them.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace copterhealth::health {

/// The most horizons a prediction reports.
inline constexpr int kMaxHorizons = 8;

/// When and how far to predict (scenario keys health.horizons, health.prediction_interval,
/// health.prediction_particles; [choice] defaults, docs/health-prediction.md).
struct ForecastSettings {
  std::vector<double> horizons{1.0, 5.0};  // [s], increasing, at most kMaxHorizons; empty: no prediction
  double interval = 1.0;                   // time between two predictions [s]
  int particles = 64;                      // sampled trajectories per prediction

  bool enabled() const { return !horizons.empty(); }
  double longest() const { return horizons.empty() ? 0.0 : horizons.back(); }
  /// The horizons and the interval in steps of T [s] (rounded, at least one step).
  std::vector<long> horizon_steps(double T) const;
  long interval_steps(double T) const;
  /// What is wrong with the settings, or empty; with a step [s], also horizons that round to the
  /// same number of steps.
  std::optional<std::string> problem() const;
  std::optional<std::string> problem(double step) const;
};

/// H_N for each horizon of the settings, in their order (count of them; none: count 0).
struct Forecast {
  std::array<double, kMaxHorizons> H{};
  int count = 0;
};

/// The number of trajectories each stratum (mode) gets out of `particles`: systematic
/// allocation in proportion to the weights (offset 1/2, so deterministic), which gives a stratum
/// of weight w either floor(w M) or ceil(w M) trajectories. Weights must be finite and >= 0 with a
/// positive sum; a stratum of weight below 1/M may get none.
std::vector<int> allocate_particles(std::span<const double> weights, int particles);

/// Turns first exits into H_N. For each stratum (mode j of weight w_j) in turn, begin() and then
/// one add() per trajectory; finish() gives
///   H_N = sum_j w_j S_j(N) / n_j / sum_j w_j   (over the strata with n_j > 0),
/// where S_j(N) counts the stratum's trajectories still inside after N steps.
class FirstPassageCount {
 public:
  /// `horizon_steps`: N for each horizon, increasing, at least 0 (0: the trajectory's start only,
  /// for a model that checks it, exit step 0); at most kMaxHorizons.
  explicit FirstPassageCount(std::span<const long> horizon_steps);

  void begin(double weight);
  /// A trajectory that first left the set at step `exit_step` (0..), or stayed inside over the
  /// longest horizon (exit_step > its N, or kNever).
  void add(long exit_step);
  Forecast finish() const;

  static constexpr long kNever = -1;

 private:

  std::array<long, kMaxHorizons> steps_{};
  int count_ = 0;
  double weight_ = 0.0;
  long trajectories_ = 0;
  std::array<long, kMaxHorizons> inside_{};
  double weight_sum_ = 0.0;
  std::array<double, kMaxHorizons> sum_{};
};

}  // namespace copterhealth::health
