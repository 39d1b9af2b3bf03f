#include "copterhealth/health/interval_health.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace copterhealth::health {

IntervalHealthAccumulator::IntervalHealthAccumulator(double window_length) : window_length_(window_length) {
  if (!(window_length > 0.0) || !std::isfinite(window_length))
    throw std::invalid_argument("interval health: window length must be positive and finite, got " +
                                std::to_string(window_length));
}

std::optional<IntervalHealth> IntervalHealthAccumulator::add(double t, double health) {
  if (!std::isfinite(t)) throw std::invalid_argument("interval health: sample time is not finite");
  if (!(health >= 0.0 && health <= 1.0))
    throw std::invalid_argument("interval health: H must lie in [0, 1], got " + std::to_string(health));
  if (!started_) {
    started_ = true;
    origin_ = t;
    last_t_ = t;
  }
  if (t < last_t_) throw std::invalid_argument("interval health: sample times must not decrease");
  last_t_ = t;

  // Window of this sample, from the common origin (no accumulated rounding of boundaries).
  const long index = static_cast<long>(std::floor((t - origin_) / window_length_));
  std::optional<IntervalHealth> closed;
  if (index != window_index_) {
    if (count_ > 0) closed = current();
    window_index_ = index;
    sum_ = 0.0;
    count_ = 0;
    strict_.reset();
  }
  sum_ += health;
  ++count_;
  return closed;
}

std::optional<IntervalHealth> IntervalHealthAccumulator::finish() {
  const std::optional<IntervalHealth> last = in_progress();
  if (last) *this = IntervalHealthAccumulator(window_length_);
  return last;
}

std::optional<IntervalHealth> IntervalHealthAccumulator::in_progress() const {
  if (count_ == 0) return std::nullopt;
  return current();
}

IntervalHealth IntervalHealthAccumulator::current() const {
  const double t_start = origin_ + static_cast<double>(window_index_) * window_length_;
  const double t_end = origin_ + static_cast<double>(window_index_ + 1) * window_length_;
  return {t_start, t_end, sum_ / static_cast<double>(count_), count_, strict_};
}

bool IntervalHealthAccumulator::opens_window(double t) const {
  return !started_ || static_cast<long>(std::floor((t - origin_) / window_length_)) != window_index_;
}

std::vector<IntervalHealth> interval_health(std::span<const HealthSample> samples, double window_length) {
  IntervalHealthAccumulator accumulator(window_length);
  std::vector<IntervalHealth> windows;
  for (const HealthSample& sample : samples)
    if (const std::optional<IntervalHealth> window = accumulator.add(sample.t, sample.health))
      windows.push_back(*window);
  if (const std::optional<IntervalHealth> last = accumulator.finish()) windows.push_back(*last);
  return windows;
}

}  // namespace copterhealth::health
