// The cost of every step on record: the CPU time of each step of a flight (this thread's CPU
// clock, so that other threads and an idle wait do not count) and its distribution, beside the
// data's own sample period (the real-time margin).
#pragma once

#include <ctime>
#include <vector>

namespace copterhealth {

/// The distribution of the steps' CPU times [µs] (nearest-rank quantiles) and the real-time
/// margin: the sample period over the 99.9th percentile (> 1: the steps keep up with the data
/// 999 times in 1000). All zero without steps.
struct StepTimeSummary {
  long steps = 0;
  double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;  // [µs]
  double sample_period = 0.0;                          // [s]
  double realtime_margin = 0.0;
};

/// Measures steps: start() before a step's work, stop() after it; several start/stop pairs
/// between two record() calls add up to one step.
class StepTimer {
 public:
  void start() { started_ = now_us(); }
  void stop() { current_ += now_us() - started_; }
  /// Closes the step timed since the last record().
  void record() {
    times_.push_back(current_);
    current_ = 0.0;
  }
  const std::vector<double>& times_us() const { return times_; }
  StepTimeSummary summary(double sample_period) const;

 private:
  static double now_us() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) * 1e-3;
  }
  double started_ = 0.0, current_ = 0.0;
  std::vector<double> times_;
};

/// The summary of given step times [µs] (for tests and for times measured elsewhere).
StepTimeSummary summarise_step_times(std::vector<double> times_us, double sample_period);

}  // namespace copterhealth
