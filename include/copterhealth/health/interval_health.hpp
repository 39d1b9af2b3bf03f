// The interval health degree (paper eq. 12, 15): the mean of the instantaneous health
// degree H over the samples of a time window.
//
// The paper prints eq. (15) as sum_{i=k1..k2} H(i) / (k2 - k1), which divides k2 - k1 + 1
// terms by k2 - k1; we use the mean over the window's samples (docs/health-degree.md 6).
//
// Windows tile the time axis from the first sample: window n covers
// [t_first + n L, t_first + (n+1) L), closed on the left and open on the right, so every
// sample belongs to exactly one window. Windows without samples are not reported; the last
// window is reported even when the data end before it does (it is then partial: its t_end is
// still t_start + L, and its mean is over the samples it has).
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace copterhealth::health {

/// One sample of the instantaneous health degree H(k) at time t [s].
struct HealthSample {
  double t = 0.0;
  double health = 0.0;
};

/// The interval health degree over [t_start, t_end).
struct IntervalHealth {
  double t_start = 0.0;
  double t_end = 0.0;
  double health = 0.0;      // H(k1, k2) of eq. (15), corrected: the mean of H
  std::size_t samples = 0;  // k2 - k1 + 1
  /// Definition 3's strict interval health, P(inside at every step of the window), as the source
  /// forecast it at the window's first step (docs/health-prediction.md); empty: not forecast.
  std::optional<double> strict;
};

/// Default window length of the paper's case study [s].
inline constexpr double kDefaultIntervalLength = 5.0;

/// Streaming form: add samples in time order; a window is returned when the first sample
/// past it arrives (finish() returns the last one). No allocation.
class IntervalHealthAccumulator {
 public:
  /// window_length [s] > 0 and finite (std::invalid_argument otherwise).
  explicit IntervalHealthAccumulator(double window_length = kDefaultIntervalLength);

  /// Adds H at time t. Times must not decrease and must be finite, and H must lie in [0, 1]
  /// (std::invalid_argument otherwise). Returns the window this sample closed, if any.
  std::optional<IntervalHealth> add(double t, double health);

  /// Whether a sample at time t would open a new window (the first sample, or one past the window
  /// in progress).
  bool opens_window(double t) const;
  /// Sets the strict interval health of the window in progress (after the add() that opened it).
  void set_strict(double strict) { strict_ = strict; }

  /// The window in progress, if it has samples; the accumulator is then empty again.
  std::optional<IntervalHealth> finish();
  /// The window in progress, if it has samples, without ending it.
  std::optional<IntervalHealth> in_progress() const;

  double window_length() const { return window_length_; }

 private:
  IntervalHealth current() const;

  double window_length_;
  double origin_ = 0.0;        // t of the first sample: the windows' common origin
  long window_index_ = 0;      // index n of the window in progress
  double sum_ = 0.0;           // sum of H over the window in progress
  std::size_t count_ = 0;      // its sample count
  std::optional<double> strict_;  // its strict interval health, if forecast
  double last_t_ = 0.0;
  bool started_ = false;
};

/// All windows of a time-ordered sample sequence (see the accumulator for the rules).
std::vector<IntervalHealth> interval_health(std::span<const HealthSample> samples,
                                            double window_length = kDefaultIntervalLength);

}  // namespace copterhealth::health
