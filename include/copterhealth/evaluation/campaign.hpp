// Monte Carlo campaigns: many seeded flights per sweep point, per estimator, with the
// metrics of each flight and their mean, spread and 95% confidence interval.
// Run i of a campaign with seed S always uses seed derive_seed(S, i), so the results do not
// depend on how the runs are spread over threads (or MPI ranks).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/evaluation/metrics.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::evaluation {

/// One swept key and its values ("--sweep health.eps=0.2,0.3,0.5").
struct Sweep {
  std::string key;
  std::vector<std::string> values;
};

/// Parses "KEY=V1,V2,..." (values split at commas outside brackets, so "[1, 2],[3, 4]" works).
Sweep parse_sweep(const std::string& text);

/// The scenario of a sweep point from the overrides that define it (the caller reads the
/// scenario file: for the CLI, io::load_scenario). May throw InputError.
using ScenarioFactory = std::function<multicopter::Scenario(const std::vector<multicopter::ScenarioOverride>&)>;

struct CampaignSpec {
  std::string scenario = "paper";                        // its name, for the summary
  ScenarioFactory make_scenario;                         // required
  std::vector<multicopter::ScenarioOverride> overrides;  // applied to every point
  std::vector<Sweep> sweeps;                    // the points are their Cartesian product
  std::vector<std::string> estimators;          // observer names
  long runs = 100;                              // flights per point and estimator
  std::uint64_t seed = 1;
};

/// A sweep point: the overrides that define it.
struct SweepPoint {
  std::vector<multicopter::ScenarioOverride> assignments;
  std::string label() const;  // "health.eps=0.3 estimator.policy=drop", or "base"
};

/// The most points a campaign's sweeps may make (their Cartesian product), and the most flights
/// (points x runs x estimators) it may fly: each flight's result is held until the end.
inline constexpr std::size_t kMaxSweepPoints = 10000;
inline constexpr std::size_t kMaxFlights = 10000000;

/// The points of the sweeps' Cartesian product; InputError naming --sweep beyond kMaxSweepPoints.
std::vector<SweepPoint> sweep_points(const CampaignSpec& spec);

/// The scalar metrics of one flight (the columns of runs.csv).
struct RunMetrics {
  double position_rmse = 0.0;
  double identification_accuracy = 0.0;  // NaN for an estimator without modes
  double false_alarm_rate = 0.0;         // NaN likewise
  double no_mode_share = 0.0;            // NaN likewise
  double detection_delay = 0.0;          // mean over the onsets detected [s]; NaN if none
  double detected_share = 0.0;           // onsets detected / onsets; NaN without modes
  double brier = 0.0;
  double brier_threshold = 0.0;
  double mean_H = 0.0;                   // the mean of H(k) over the flight's steps
  double time_per_cycle_us = 0.0;        // wall clock; the only entry that varies between runs
  // The predicted health at the longest horizon scored against the realised event (ForecastMetrics;
  // NaN without prediction): its Brier score, those of the current H and of the 0/1 rule as
  // forecasts of the same event, and by how much H_N beats each (baseline minus H_N: > 0 is better).
  double brier_pred = std::numeric_limits<double>::quiet_NaN();
  double brier_pred_current_H = std::numeric_limits<double>::quiet_NaN();
  double brier_pred_threshold = std::numeric_limits<double>::quiet_NaN();
  double brier_pred_gain_current_H = std::numeric_limits<double>::quiet_NaN();
  double brier_pred_gain_threshold = std::numeric_limits<double>::quiet_NaN();
  // The strict interval health against "inside over the whole window" (StrictIntervalMetrics; NaN
  // without it): its Brier score, that of eq. (15)'s mean as the forecast, and the difference.
  double brier_strict = std::numeric_limits<double>::quiet_NaN();
  double brier_interval = std::numeric_limits<double>::quiet_NaN();
  double brier_strict_gain = std::numeric_limits<double>::quiet_NaN();
};

/// Names of RunMetrics' fields, in order, and access by index.
const std::vector<std::string>& run_metric_names();
double run_metric(const RunMetrics& metrics, std::size_t index);
void set_run_metric(RunMetrics& metrics, std::size_t index, double value);
/// The range a metric's values (and so their mean) lie in: [0, 1] for the shares, Brier
/// scores and H, [0, inf) for the RMSE, the delay and the time.
struct MetricRange {
  double lowest = 0.0, highest = 0.0;
};
MetricRange run_metric_range(std::size_t index);
/// The metrics of a flight flown with its truth (metrics present).
RunMetrics run_metrics(const EstimatorFlight& flight);

struct RunResult {
  std::size_t point = 0;
  long run = 0;
  std::uint64_t seed = 0;
  std::string estimator;
  RunMetrics metrics;
};

/// Mean, standard deviation and the 95% confidence interval of the mean of the finite values of
/// one metric: Student's t interval, intersected with the range the mean must lie in (so the
/// interval of a share or a Brier score never leaves [0, 1]; the intersection keeps the
/// interval's coverage, since the true mean lies in the range).
struct Aggregate {
  long count = 0;
  double mean = 0.0, std = 0.0, ci_low = 0.0, ci_high = 0.0;
};
Aggregate aggregate(const std::vector<double>& values, MetricRange range = {-HUGE_VAL, HUGE_VAL});

/// Which flight index `index` of the full ordered list is (point-major, then run, then
/// estimator): its point, run, estimator and seed; metrics left empty.
RunResult campaign_flight(const CampaignSpec& spec, std::size_t index);

/// The flights of `spec` with indices in [first, end) of the full ordered list (point-major,
/// then run, then estimator), on `threads` threads. `progress(done)` is called from one thread
/// at a time as flights finish. Results come back in index order.
std::vector<RunResult> run_campaign(const CampaignSpec& spec, std::size_t first, std::size_t end, int threads,
                                    const std::function<void(std::size_t done)>& progress = {});

/// Number of flights of the campaign: points x runs x estimators.
/// InputError naming --runs beyond kMaxFlights.
std::size_t campaign_size(const CampaignSpec& spec);

}  // namespace copterhealth::evaluation
