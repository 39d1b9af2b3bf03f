#include "copterhealth/evaluation/campaign.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <boost/math/distributions/students_t.hpp>

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/interrupt.hpp"
#include "copterhealth/core/random.hpp"
#include "copterhealth/evaluation/case_study.hpp"

namespace copterhealth::evaluation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

Sweep parse_sweep(const std::string& text) {
  const multicopter::ScenarioOverride pair = multicopter::parse_override(text, "--sweep");
  Sweep sweep{pair.key, {}};
  int depth = 0;
  std::string value;
  for (char c : pair.value) {
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (c == ',' && depth == 0) {
      sweep.values.push_back(value);
      value.clear();
    } else {
      value += c;
    }
  }
  sweep.values.push_back(value);
  for (const auto& v : sweep.values)
    if (v.empty()) throw InputError("", 0, "--sweep", "empty value in '" + text + "'");
  return sweep;
}

std::string SweepPoint::label() const {
  if (assignments.empty()) return "base";
  std::string text;
  for (const auto& a : assignments) text += (text.empty() ? "" : " ") + a.key + "=" + a.value;
  return text;
}

std::vector<SweepPoint> sweep_points(const CampaignSpec& spec) {
  std::size_t count = 1;  // the product, checked before any point is made
  for (const Sweep& sweep : spec.sweeps) {
    count *= std::max<std::size_t>(sweep.values.size(), 1);
    if (count > kMaxSweepPoints)
      throw InputError("", 0, "--sweep", "more than " + std::to_string(kMaxSweepPoints) + " sweep points, the limit");
  }
  std::vector<SweepPoint> points(1);
  for (const Sweep& sweep : spec.sweeps) {
    std::vector<SweepPoint> next;
    for (const SweepPoint& point : points)
      for (const std::string& value : sweep.values) {
        SweepPoint extended = point;
        extended.assignments.push_back({sweep.key, value});
        next.push_back(extended);
      }
    points = std::move(next);
  }
  return points;
}

const std::vector<std::string>& run_metric_names() {
  static const std::vector<std::string> names = {
      "position_rmse", "identification_accuracy", "false_alarm_rate", "no_mode_share", "detection_delay",
      "detected_share", "brier", "brier_threshold", "mean_H", "time_per_cycle_us",
      "brier_pred", "brier_pred_current_H", "brier_pred_threshold", "brier_pred_gain_current_H",
      "brier_pred_gain_threshold", "brier_strict", "brier_interval", "brier_strict_gain"};
  return names;
}

double run_metric(const RunMetrics& m, std::size_t index) {
  const double values[] = {m.position_rmse, m.identification_accuracy, m.false_alarm_rate, m.no_mode_share,
                           m.detection_delay, m.detected_share, m.brier, m.brier_threshold, m.mean_H,
                           m.time_per_cycle_us, m.brier_pred, m.brier_pred_current_H, m.brier_pred_threshold,
                           m.brier_pred_gain_current_H, m.brier_pred_gain_threshold, m.brier_strict,
                           m.brier_interval, m.brier_strict_gain};
  return values[index];
}

void set_run_metric(RunMetrics& m, std::size_t index, double value) {
  double* fields[] = {&m.position_rmse, &m.identification_accuracy, &m.false_alarm_rate, &m.no_mode_share,
                      &m.detection_delay, &m.detected_share, &m.brier, &m.brier_threshold, &m.mean_H,
                      &m.time_per_cycle_us, &m.brier_pred, &m.brier_pred_current_H, &m.brier_pred_threshold,
                      &m.brier_pred_gain_current_H, &m.brier_pred_gain_threshold, &m.brier_strict,
                      &m.brier_interval, &m.brier_strict_gain};
  *fields[index] = value;
}

MetricRange run_metric_range(std::size_t index) {
  const std::string& name = run_metric_names()[index];
  const bool unbounded = name == "position_rmse" || name == "detection_delay" || name == "time_per_cycle_us";
  if (name.ends_with("_gain") || name.find("_gain_") != std::string::npos) return {-1.0, 1.0};
  return {0.0, unbounded ? HUGE_VAL : 1.0};
}

RunMetrics run_metrics(const EstimatorFlight& flight) {
  const FlightMetrics& metrics = *flight.metrics;
  RunMetrics m;
  m.position_rmse = metrics.position_rmse;
  m.identification_accuracy = metrics.identification_accuracy.value_or(kNaN);
  m.false_alarm_rate = metrics.false_alarm_rate.value_or(kNaN);
  m.no_mode_share = metrics.no_mode_share.value_or(kNaN);
  double delay_sum = 0.0;
  long detected = 0;
  for (const auto& d : metrics.detection_delays)
    if (d.delay) {
      delay_sum += *d.delay;
      ++detected;
    }
  m.detection_delay = detected ? delay_sum / static_cast<double>(detected) : kNaN;
  m.detected_share = metrics.detection_delays.empty()
                         ? kNaN
                         : static_cast<double>(detected) / static_cast<double>(metrics.detection_delays.size());
  m.brier = metrics.brier;
  m.brier_threshold = metrics.brier_threshold;
  m.mean_H = flight.summary.steps > 0 ? flight.summary.mean_H : kNaN;
  m.time_per_cycle_us = flight.seconds_per_cycle * 1e6;
  if (!metrics.forecasts.empty() && metrics.forecasts.back().forecasts > 0) {
    const ForecastMetrics& longest = metrics.forecasts.back();
    m.brier_pred = longest.brier;
    m.brier_pred_current_H = longest.brier_current_H;
    m.brier_pred_threshold = longest.brier_threshold;
    m.brier_pred_gain_current_H = longest.brier_current_H - longest.brier;
    m.brier_pred_gain_threshold = longest.brier_threshold - longest.brier;
  }
  if (metrics.strict_interval) {
    m.brier_strict = metrics.strict_interval->brier_strict;
    m.brier_interval = metrics.strict_interval->brier_mean;
    m.brier_strict_gain = m.brier_interval - m.brier_strict;
  }
  return m;
}

Aggregate aggregate(const std::vector<double>& values, MetricRange range) {
  Aggregate a;
  double sum = 0.0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++a.count;
    }
  if (a.count == 0) {
    a.mean = a.std = a.ci_low = a.ci_high = kNaN;
    return a;
  }
  a.mean = sum / static_cast<double>(a.count);
  double squares = 0.0;
  for (double v : values)
    if (std::isfinite(v)) squares += (v - a.mean) * (v - a.mean);
  if (a.count < 2) {
    a.std = 0.0;
    a.ci_low = a.ci_high = a.mean;
    return a;
  }
  a.std = std::sqrt(squares / static_cast<double>(a.count - 1));
  const boost::math::students_t t(static_cast<double>(a.count - 1));
  const double half_width = boost::math::quantile(t, 0.975) * a.std / std::sqrt(static_cast<double>(a.count));
  a.ci_low = std::max(a.mean - half_width, range.lowest);
  a.ci_high = std::min(a.mean + half_width, range.highest);
  return a;
}

std::size_t campaign_size(const CampaignSpec& spec) {
  const std::size_t flights = sweep_points(spec).size() * static_cast<std::size_t>(spec.runs) * spec.estimators.size();
  if (flights > kMaxFlights)
    throw InputError("", 0, "--runs", std::to_string(flights) + " flights (points x runs x estimators), more than the limit of " +
                                          std::to_string(kMaxFlights));
  return flights;
}

RunResult campaign_flight(const CampaignSpec& spec, std::size_t index) {
  const std::size_t per_point = static_cast<std::size_t>(spec.runs) * spec.estimators.size();
  RunResult result;
  result.point = index / per_point;
  result.run = static_cast<long>((index % per_point) / spec.estimators.size());
  result.estimator = spec.estimators[index % spec.estimators.size()];
  result.seed = Random::derive_seed(spec.seed, static_cast<std::uint64_t>(result.run));
  return result;
}

std::vector<RunResult> run_campaign(const CampaignSpec& spec, std::size_t first, std::size_t end, int threads,
                                    const std::function<void(std::size_t)>& progress) {
  if (!spec.make_scenario) throw std::invalid_argument("run_campaign: the spec has no scenario factory");
  const std::vector<SweepPoint> points = sweep_points(spec);
  // Each point's scenario once (validated before any flight starts: a bad key fails at once).
  std::vector<multicopter::Scenario> scenarios;
  for (const SweepPoint& point : points) {
    auto overrides = spec.overrides;
    overrides.insert(overrides.end(), point.assignments.begin(), point.assignments.end());
    scenarios.push_back(spec.make_scenario(overrides));
  }
  std::vector<RunResult> results(end - first);
  std::atomic<std::size_t> next{first};
  std::size_t done = 0;  // flights finished, under progress_mutex
  std::mutex progress_mutex, error_mutex;
  std::exception_ptr error;
  auto worker = [&] {
    for (std::size_t index; (index = next++) < end;) {
      try {
        throw_if_interrupted();
        RunResult& result = results[index - first];
        result = campaign_flight(spec, index);
        const EstimatorFlight flight = fly_and_evaluate(scenarios[result.point], result.seed, result.estimator);
        result.metrics = run_metrics(flight);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        next = end;  // stop the other workers too
      }
      if (progress) {
        std::lock_guard lock(progress_mutex);  // counted under the lock: reported in order
        progress(++done);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    try {
      pool.emplace_back(worker);
    } catch (const std::system_error& e) {  // no thread to be had (memory, a process limit)
      next = end;
      for (auto& thread : pool) thread.join();
      throw InputError("", 0, "--threads",
                       "cannot start thread " + std::to_string(t + 1) + " of " + std::to_string(threads) + ": " +
                           e.what() + "; ask for fewer");
    }
  }
  worker();
  for (auto& thread : pool) thread.join();
  if (error) std::rethrow_exception(error);
  return results;
}

}  // namespace copterhealth::evaluation
