// Ground-truth metrics of one flight (the paper shows plots only; docs/reproducing-the-paper.md):
// position RMSE, mode confusion and identification accuracy, detection delay per anomaly onset,
// false alarms, and the calibration of the health degree against the true event dp <= eps.
// Everything is accumulated step by step, so a flight of any length costs constant memory.
// Statuses are integers 1..S (1 = healthy); a recognised status of 0 means "none recognised".
#pragma once

#include <array>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "copterhealth/core/types.hpp"
#include "copterhealth/health/forecast.hpp"

namespace copterhealth::evaluation {

/// A stretch of the flight with one true status: the steps with start < t <= end.
struct Interval {
  double start = 0.0;  // [s]
  double end = 0.0;    // [s]
  int status = 1;      // 1..S
  std::string label;   // "none", "gps_noise", ...
};

/// What the metrics see of one step.
struct StepOutcome {
  double t = 0.0;                 // [s]
  int status_true = 1;            // 1..S
  std::optional<int> status_recognised;  // 0 none, 1..S; empty for an estimator without modes
  Vector3 position_true = Vector3::Zero();
  Vector3 position_estimate = Vector3::Zero();
  bool healthy_event = true;      // the true event of eq. (11): the truth is in the health set
  double H = 1.0;                 // health degree
  double H_threshold = 1.0;       // the 0/1 rule of Fig. 13
};

struct DetectionDelay {
  double onset = 0.0;  // [s]
  int status = 1;
  std::string label;
  std::optional<double> delay;  // [s]; empty if never recognised and held within the interval
};

struct ReliabilityBin {
  double low = 0.0, high = 0.0;
  long count = 0;
  std::optional<double> mean_H;     // empty for an empty bin
  std::optional<double> observed;   // frequency of the true event in the bin
};

/// Ten equal bins of a probability forecast, each with the mean forecast and the frequency of
/// the event in it (a reliability diagram).
class ReliabilityTable {
 public:
  static constexpr int kBins = 10;
  void add(double forecast, bool event);
  std::vector<ReliabilityBin> bins() const;

 private:
  std::array<long, kBins> count_{};
  std::array<double, kBins> sum_forecast_{}, events_{};
};

/// The predicted health H_N scored against what the truth did (docs/health-prediction.md): the
/// event is "the true position stayed in the health set at every step k+1..k+N", and the
/// forecasts are those made at least N steps before the flight's end. The two baselines are the
/// current H(k) and the 0/1 rule at k used as forecasts of the same event.
struct ForecastMetrics {
  double horizon = 0.0;          // N T [s]
  long forecasts = 0;            // scored forecasts
  double event_rate = 0.0;       // share of them after which the truth stayed inside
  double brier = 0.0;            // mean (H_N - event)^2
  double brier_current_H = 0.0;  // mean (H(k) - event)^2
  double brier_threshold = 0.0;  // mean (H_threshold(k) - event)^2
  std::vector<ReliabilityBin> reliability;  // of H_N
};

/// The strict interval health of Definition 3 scored against what the truth did over each window
/// (docs/health-prediction.md): the event is "the true position was in the health set at every
/// step of the window"; the baseline is eq. (15)'s mean of H over the window.
struct StrictIntervalMetrics {
  long windows = 0;          // windows with a strict interval health
  double event_rate = 0.0;   // share of them the truth stayed inside over
  double brier_strict = 0.0;  // mean (H_strict - event)^2
  double brier_mean = 0.0;    // mean (H_interval - event)^2
};

class WindowScore {
 public:
  void add(double strict, double mean, bool event);
  StrictIntervalMetrics result() const;

 private:
  StrictIntervalMetrics sums_;
};

struct FlightMetrics {
  long steps = 0;
  double position_rmse = 0.0;                          // [m]
  std::vector<double> position_rmse_per_interval;      // [m]
  bool has_modes = false;                              // false: the fields below on modes are empty
  std::optional<double> identification_accuracy;
  std::vector<std::optional<double>> identification_accuracy_per_interval;
  std::vector<std::vector<long>> confusion;            // [true 1..S][recognised 0..S]
  std::vector<DetectionDelay> detection_delays;        // one per anomaly interval
  std::optional<double> false_alarm_rate;              // anomaly recognised in healthy steps
  std::optional<double> no_mode_share;                 // steps with no status recognised
  double brier = 0.0;                                  // mean (H - event)^2
  double brier_threshold = 0.0;                        // the same for the 0/1 rule
  std::vector<ReliabilityBin> reliability;             // 10 bins of H
  std::vector<double> mean_H_per_interval;
  std::vector<ForecastMetrics> forecasts;              // one per horizon; empty without prediction
  std::optional<StrictIntervalMetrics> strict_interval;  // empty without strict interval health
};

class MetricsAccumulator {
 public:
  /// `intervals` tile the flight in time order; `status_count` is S; `T` the step [s];
  /// `hold` how long the recognised status must equal the true one to count as detected [s].
  MetricsAccumulator(std::vector<Interval> intervals, int status_count, double T, double hold = 0.5);

  /// Steps must come in time order.
  void add(const StepOutcome& step);

  FlightMetrics finish() const;
  const std::vector<Interval>& intervals() const { return intervals_; }

 private:
  struct PerInterval {
    long steps = 0;
    double squared_error = 0.0;
    long correct = 0;
    double sum_H = 0.0;
    // Detection: the current run of correct recognitions, and the first that lasted `hold`.
    long run_length = 0;
    double run_start = 0.0;
    std::optional<double> detected_at;
  };
  std::size_t interval_of(double t);

  std::vector<Interval> intervals_;
  int status_count_;
  double T_;
  long hold_steps_;
  std::size_t cursor_ = 0;
  std::vector<PerInterval> per_interval_;
  long steps_ = 0;
  double squared_error_ = 0.0;
  bool has_modes_ = false;
  long correct_ = 0, no_mode_ = 0, healthy_steps_ = 0, false_alarms_ = 0;
  std::vector<std::vector<long>> confusion_;
  double brier_sum_ = 0.0, brier_threshold_sum_ = 0.0;
  ReliabilityTable reliability_;
};

/// Scores forecasts of H_N against the truth, step by step (constant memory per pending forecast).
class ForecastScore {
 public:
  /// The horizons [s] and in steps (increasing, at least one step).
  ForecastScore(std::span<const double> horizons, std::span<const long> horizon_steps);

  /// The next step: whether the truth is in the health set, and, when a forecast was made at this
  /// step, it (for the horizons in order) with the step's H and 0/1 rule.
  void add(bool inside, const health::Forecast* made, double H, double H_threshold);
  std::vector<ForecastMetrics> finish() const;

 private:
  struct Pending {
    long step = 0;
    health::Forecast forecast;
    double H = 0.0, H_threshold = 0.0;
  };
  struct PerHorizon {
    double horizon = 0.0;
    long steps = 0;
    long forecasts = 0, events = 0;
    double brier = 0.0, brier_current_H = 0.0, brier_threshold = 0.0;
    ReliabilityTable reliability;
  };
  std::vector<PerHorizon> horizons_;
  std::deque<Pending> pending_;
  long step_ = 0;
  long last_outside_ = 0;  // the last step with the truth outside (0: none yet)
};

}  // namespace copterhealth::evaluation
