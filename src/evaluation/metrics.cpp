#include "copterhealth/evaluation/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace copterhealth::evaluation {
namespace {

constexpr int kHealthy = 1;

std::optional<double> ratio(long numerator, long denominator) {
  if (denominator == 0) return std::nullopt;
  return static_cast<double>(numerator) / static_cast<double>(denominator);
}

}  // namespace

MetricsAccumulator::MetricsAccumulator(std::vector<Interval> intervals, int status_count, double T, double hold)
    : intervals_(std::move(intervals)),
      status_count_(status_count),
      T_(T),
      hold_steps_(std::max(1L, std::lround(hold / T))),
      per_interval_(intervals_.size()),
      confusion_(static_cast<std::size_t>(status_count), std::vector<long>(static_cast<std::size_t>(status_count) + 1, 0)) {
  if (intervals_.empty()) throw std::invalid_argument("metrics: no interval");
}

std::size_t MetricsAccumulator::interval_of(double t) {
  // Half a step of slack: times are multiples of T up to rounding.
  while (cursor_ + 1 < intervals_.size() && t > intervals_[cursor_].end + 0.5 * T_) ++cursor_;
  return cursor_;
}

void MetricsAccumulator::add(const StepOutcome& step) {
  const std::size_t i = interval_of(step.t);
  PerInterval& interval = per_interval_[i];
  ++steps_;
  ++interval.steps;
  const double squared_error = (step.position_estimate - step.position_true).squaredNorm();
  squared_error_ += squared_error;
  interval.squared_error += squared_error;
  interval.sum_H += step.H;

  const double event = step.healthy_event ? 1.0 : 0.0;
  brier_sum_ += (step.H - event) * (step.H - event);
  brier_threshold_sum_ += (step.H_threshold - event) * (step.H_threshold - event);
  reliability_.add(step.H, step.healthy_event);

  if (!step.status_recognised) return;
  has_modes_ = true;
  const int recognised = *step.status_recognised;
  ++confusion_[static_cast<std::size_t>(step.status_true - 1)][static_cast<std::size_t>(recognised)];
  const bool correct = recognised == step.status_true;
  correct_ += correct;
  interval.correct += correct;
  no_mode_ += recognised == 0;
  if (step.status_true == kHealthy) {
    ++healthy_steps_;
    false_alarms_ += recognised != 0 && recognised != kHealthy;
  }
  // Detection delay: the first run of correct recognitions that holds for `hold` (or until the
  // interval ends, when the interval is shorter than that).
  if (correct) {
    if (interval.run_length++ == 0) interval.run_start = step.t;
    const long interval_steps = std::lround((intervals_[i].end - intervals_[i].start) / T_);
    if (!interval.detected_at && interval.run_length >= std::min(hold_steps_, interval_steps))
      interval.detected_at = interval.run_start;
  } else {
    interval.run_length = 0;
  }
}

FlightMetrics MetricsAccumulator::finish() const {
  FlightMetrics metrics;
  metrics.steps = steps_;
  metrics.position_rmse = steps_ ? std::sqrt(squared_error_ / steps_) : 0.0;
  metrics.has_modes = has_modes_;
  for (std::size_t i = 0; i < intervals_.size(); ++i) {
    const PerInterval& interval = per_interval_[i];
    metrics.position_rmse_per_interval.push_back(interval.steps ? std::sqrt(interval.squared_error / interval.steps) : 0.0);
    metrics.mean_H_per_interval.push_back(interval.steps ? interval.sum_H / interval.steps : 0.0);
    if (has_modes_) metrics.identification_accuracy_per_interval.push_back(ratio(interval.correct, interval.steps));
    if (has_modes_ && intervals_[i].status != kHealthy) {
      DetectionDelay delay{intervals_[i].start, intervals_[i].status, intervals_[i].label, std::nullopt};
      // The first step of the interval ends at start + T, so the smallest delay is T.
      if (interval.detected_at) delay.delay = *interval.detected_at - intervals_[i].start;
      metrics.detection_delays.push_back(delay);
    }
  }
  if (has_modes_) {
    metrics.identification_accuracy = ratio(correct_, steps_);
    metrics.confusion = confusion_;
    metrics.false_alarm_rate = ratio(false_alarms_, healthy_steps_);
    metrics.no_mode_share = ratio(no_mode_, steps_);
  }
  metrics.brier = steps_ ? brier_sum_ / steps_ : 0.0;
  metrics.brier_threshold = steps_ ? brier_threshold_sum_ / steps_ : 0.0;
  metrics.reliability = reliability_.bins();
  return metrics;
}

void ReliabilityTable::add(double forecast, bool event) {
  const int bin = std::clamp(static_cast<int>(forecast * kBins), 0, kBins - 1);
  ++count_[bin];
  sum_forecast_[bin] += forecast;
  events_[bin] += event ? 1.0 : 0.0;
}

std::vector<ReliabilityBin> ReliabilityTable::bins() const {
  std::vector<ReliabilityBin> bins;
  for (int b = 0; b < kBins; ++b) {
    ReliabilityBin bin{static_cast<double>(b) / kBins, static_cast<double>(b + 1) / kBins, count_[b], std::nullopt,
                       std::nullopt};
    if (bin.count > 0) {
      bin.mean_H = sum_forecast_[b] / bin.count;
      bin.observed = events_[b] / bin.count;
    }
    bins.push_back(bin);
  }
  return bins;
}

void WindowScore::add(double strict, double mean, bool event) {
  const double e = event ? 1.0 : 0.0;
  ++sums_.windows;
  sums_.event_rate += e;
  sums_.brier_strict += (strict - e) * (strict - e);
  sums_.brier_mean += (mean - e) * (mean - e);
}

StrictIntervalMetrics WindowScore::result() const {
  StrictIntervalMetrics m = sums_;
  if (m.windows > 0) {
    const double n = static_cast<double>(m.windows);
    m.event_rate /= n;
    m.brier_strict /= n;
    m.brier_mean /= n;
  }
  return m;
}

ForecastScore::ForecastScore(std::span<const double> horizons, std::span<const long> horizon_steps) {
  if (horizons.size() != horizon_steps.size()) throw std::invalid_argument("ForecastScore: horizons and steps differ");
  for (std::size_t h = 0; h < horizons.size(); ++h) {
    if (horizon_steps[h] < 1 || (h > 0 && horizon_steps[h] <= horizon_steps[h - 1]))
      throw std::invalid_argument("ForecastScore: horizon steps must be >= 1 and increase");
    PerHorizon horizon;
    horizon.horizon = horizons[h];
    horizon.steps = horizon_steps[h];
    horizons_.push_back(horizon);
  }
}

void ForecastScore::add(bool inside, const health::Forecast* made, double H, double H_threshold) {
  ++step_;
  if (!inside) last_outside_ = step_;
  // A forecast made at step s is resolved for horizon N at step s + N: its event is that the
  // truth was inside at every step s+1..s+N.
  for (const Pending& pending : pending_) {
    for (std::size_t h = 0; h < horizons_.size(); ++h) {
      PerHorizon& horizon = horizons_[h];
      if (pending.step + horizon.steps != step_) continue;
      const bool event = last_outside_ <= pending.step;
      const double e = event ? 1.0 : 0.0, forecast = pending.forecast.H[h];
      ++horizon.forecasts;
      horizon.events += event;
      horizon.brier += (forecast - e) * (forecast - e);
      horizon.brier_current_H += (pending.H - e) * (pending.H - e);
      horizon.brier_threshold += (pending.H_threshold - e) * (pending.H_threshold - e);
      horizon.reliability.add(forecast, event);
    }
  }
  while (!pending_.empty() && pending_.front().step + horizons_.back().steps <= step_) pending_.pop_front();
  if (made && !horizons_.empty()) pending_.push_back({step_, *made, H, H_threshold});
}

std::vector<ForecastMetrics> ForecastScore::finish() const {
  std::vector<ForecastMetrics> metrics;
  for (const PerHorizon& horizon : horizons_) {
    ForecastMetrics m;
    m.horizon = horizon.horizon;
    m.forecasts = horizon.forecasts;
    if (horizon.forecasts > 0) {
      const double n = static_cast<double>(horizon.forecasts);
      m.event_rate = horizon.events / n;
      m.brier = horizon.brier / n;
      m.brier_current_H = horizon.brier_current_H / n;
      m.brier_threshold = horizon.brier_threshold / n;
    }
    m.reliability = horizon.reliability.bins();
    metrics.push_back(m);
  }
  return metrics;
}

}  // namespace copterhealth::evaluation
