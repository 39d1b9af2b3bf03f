#include "copterhealth/health/forecast.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace copterhealth::health {

std::optional<std::string> ForecastSettings::problem() const {
  if (horizons.size() > static_cast<std::size_t>(kMaxHorizons))
    return "at most " + std::to_string(kMaxHorizons) + " horizons";
  for (std::size_t i = 0; i < horizons.size(); ++i) {
    if (!(horizons[i] > 0.0) || !std::isfinite(horizons[i])) return "horizons must be positive and finite [s]";
    if (i > 0 && !(horizons[i] > horizons[i - 1])) return "horizons must increase";
  }
  if (!(interval > 0.0) || !std::isfinite(interval)) return "prediction_interval must be positive and finite [s]";
  if (particles < 1 || particles > 100000) return "prediction_particles must lie in [1, 100000]";
  return std::nullopt;
}

std::optional<std::string> ForecastSettings::problem(double step) const {
  if (auto found = problem()) return found;
  const std::vector<long> steps = horizon_steps(step);
  for (std::size_t i = 1; i < steps.size(); ++i)
    if (steps[i] <= steps[i - 1]) return "horizons must be at least one step (" + std::to_string(step) + " s) apart";
  return std::nullopt;
}

std::vector<long> ForecastSettings::horizon_steps(double T) const {
  std::vector<long> steps;
  for (double horizon : horizons) steps.push_back(std::max(1L, std::lround(horizon / T)));
  return steps;
}

long ForecastSettings::interval_steps(double T) const { return std::max(1L, std::lround(interval / T)); }

std::vector<int> allocate_particles(std::span<const double> weights, int particles) {
  double total = 0.0;
  for (double w : weights) {
    if (!(w >= 0.0) || !std::isfinite(w)) throw std::invalid_argument("allocate_particles: weights must be finite and >= 0");
    total += w;
  }
  if (!(total > 0.0)) throw std::invalid_argument("allocate_particles: the weights sum to zero");
  if (particles < 1) throw std::invalid_argument("allocate_particles: at least one particle");
  // Point i sits at (i + 1/2) / M on the cumulative weight; a stratum gets the points in its span.
  std::vector<int> counts(weights.size(), 0);
  double cumulative = 0.0;
  long assigned = 0;
  for (std::size_t j = 0; j < weights.size(); ++j) {
    cumulative += weights[j] / total;
    const long below = j + 1 == weights.size() ? particles
                                               : std::min<long>(particles, std::lround(std::floor(cumulative * particles + 0.5)));
    counts[j] = static_cast<int>(std::max(0L, below - assigned));
    assigned += counts[j];
  }
  return counts;
}

FirstPassageCount::FirstPassageCount(std::span<const long> horizon_steps) {
  if (horizon_steps.size() > static_cast<std::size_t>(kMaxHorizons))
    throw std::invalid_argument("FirstPassageCount: too many horizons");
  for (std::size_t i = 0; i < horizon_steps.size(); ++i) {
    if (horizon_steps[i] < 0 || (i > 0 && horizon_steps[i] <= horizon_steps[i - 1]))
      throw std::invalid_argument("FirstPassageCount: horizon steps must be >= 0 and increase");
    steps_[i] = horizon_steps[i];
  }
  count_ = static_cast<int>(horizon_steps.size());
}

void FirstPassageCount::begin(double weight) {
  if (!(weight >= 0.0) || !std::isfinite(weight)) throw std::invalid_argument("FirstPassageCount: bad weight");
  if (trajectories_ > 0) {
    weight_sum_ += weight_;
    for (int h = 0; h < count_; ++h) sum_[h] += weight_ * static_cast<double>(inside_[h]) / trajectories_;
  }
  weight_ = weight;
  trajectories_ = 0;
  inside_.fill(0);
}

void FirstPassageCount::add(long exit_step) {
  ++trajectories_;
  for (int h = 0; h < count_; ++h) inside_[h] += exit_step == kNever || exit_step > steps_[h];
}

Forecast FirstPassageCount::finish() const {
  double weight_sum = weight_sum_;
  std::array<double, kMaxHorizons> sum = sum_;
  if (trajectories_ > 0) {
    weight_sum += weight_;
    for (int h = 0; h < count_; ++h) sum[h] += weight_ * static_cast<double>(inside_[h]) / trajectories_;
  }
  Forecast forecast;
  forecast.count = count_;
  for (int h = 0; h < count_; ++h) forecast.H[h] = weight_sum > 0.0 ? std::clamp(sum[h] / weight_sum, 0.0, 1.0) : 0.0;
  return forecast;
}

}  // namespace copterhealth::health
