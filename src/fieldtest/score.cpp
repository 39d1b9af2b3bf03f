#include "copterhealth/fieldtest/score.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "copterhealth/core/error.hpp"

namespace copterhealth::fieldtest {
namespace {

constexpr int kHealthy = static_cast<int>(multicopter::HealthStatus::healthy);

/// A sensor blamed (out of envelope blames none).
bool is_alarm(int mode) { return mode > kHealthy && mode <= kStatusCount; }

/// How long each row holds: to the next row; the last row as long as the one before it.
std::vector<double> row_durations(const std::vector<double>& t) {
  std::vector<double> w(t.size(), 0.0);
  for (std::size_t i = 0; i + 1 < t.size(); ++i) w[i] = t[i + 1] - t[i];
  if (t.size() >= 2) w.back() = w[t.size() - 2];
  return w;
}

/// Whether t is in one of the intervals; no intervals at all: the whole flight counts.
bool inside(const std::vector<std::pair<double, double>>& intervals, double t) {
  return intervals.empty() || std::any_of(intervals.begin(), intervals.end(), [t](const auto& i) { return t >= i.first && t < i.second; });
}

/// A maximal run of rows [first, last] that satisfy a predicate, and the time it spans.
struct Run {
  std::size_t first = 0, last = 0;
  double start = 0.0, end = 0.0;
  double duration() const { return end - start; }
};

template <class Predicate>
std::vector<Run> runs(const DetectorTrace& trace, const std::vector<double>& w, Predicate holds) {
  std::vector<Run> out;
  for (std::size_t i = 0; i < trace.t.size(); ++i) {
    if (!holds(i)) continue;
    if (!out.empty() && out.back().last + 1 == i) {
      out.back().last = i;
    } else {
      out.push_back({i, i, trace.t[i], 0.0});
    }
    out.back().end = trace.t[i] + w[i];
  }
  return out;
}

FaultScore score_fault(const FaultLabel& fault, const DetectorTrace& trace, const std::vector<double>& w,
                       const ScoreOptions& options) {
  FaultScore score;
  score.expected_mode = fault.expected_mode;
  const double start = fault.start_boot_s, end = fault.end_boot_s;
  auto starts_inside = [&](const Run& r) { return r.start >= start && r.start < end && r.duration() >= options.dwell_s; };

  const std::vector<Run> expected =
      runs(trace, w, [&](std::size_t i) { return trace.mode_id[i] == score.expected_mode; });
  for (const Run& r : expected)
    if (starts_inside(r)) {
      score.detected = true;
      score.delay_s = r.start - start;
      break;
    }
  for (const Run& r : runs(trace, w, [&](std::size_t i) { return is_alarm(trace.mode_id[i]); })) {
    if (!starts_inside(r)) continue;
    // The alarm's status is the one it opens with, held for the dwell.
    const Run first = runs(trace, w, [&](std::size_t i) {
                        return i >= r.first && i <= r.last && trace.mode_id[i] == trace.mode_id[r.first];
                      }).front();
    if (first.duration() < options.dwell_s) continue;  // a flicker into the alarm: look at the next one
    score.first_alarm_correct = trace.mode_id[r.first] == score.expected_mode;
    break;
  }
  if (score.detected && trace.t.back() >= end) {
    score.release_s = 0.0;
    for (const Run& r : expected)
      if (r.start <= end && r.end > end) score.release_s = r.end - end;
  }
  std::map<int, double> time_in;
  double window = 0.0;
  for (std::size_t i = 0; i < trace.t.size(); ++i)
    if (trace.t[i] >= start && trace.t[i] < end) {
      time_in[trace.mode_id[i]] += w[i];
      window += w[i];
    }
  if (window > 0) {
    score.dominant_mode = std::max_element(time_in.begin(), time_in.end(), [](const auto& a, const auto& b) {
                            return a.second < b.second;
                          })->first;
    score.expected_share = time_in[score.expected_mode] / window;
  }
  return score;
}

/// The true status at time t: the expected status of the first fault whose window holds t.
int true_status(const FaultLabels& labels, double t) {
  for (const auto& fault : labels.faults)
    if (t >= fault.start_boot_s && t < fault.end_boot_s) return fault.expected_mode;
  return kHealthy;
}

Vector3 reference_at(const ReferenceTrack& reference, double t) {
  const auto it = std::upper_bound(reference.t.begin(), reference.t.end(), t);
  if (it == reference.t.begin()) return reference.position.front();
  if (it == reference.t.end()) return reference.position.back();
  const std::size_t j = std::size_t(it - reference.t.begin());
  const double a = (t - reference.t[j - 1]) / (reference.t[j] - reference.t[j - 1]);
  return (1 - a) * reference.position[j - 1] + a * reference.position[j];
}

std::optional<double> ratio(double numerator, double denominator) {
  return denominator > 0 ? std::optional<double>(numerator / denominator) : std::nullopt;
}

/// The nearest-rank p-quantile of `values` (sorted in place); nullopt when empty.
std::optional<double> quantile(std::vector<double>& values, double p) {
  if (values.empty()) return std::nullopt;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * double(values.size())));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

}  // namespace

CaseScore score_case(const std::string& name, const FaultLabels& labels, const DetectorTrace& trace,
                     const ReferenceTrack* reference, const ScoreOptions& options) {
  if (trace.t.empty()) throw InputError(name, 0, "t", "the detector's output has no rows");
  for (std::size_t i = 1; i < trace.t.size(); ++i)
    if (!(trace.t[i] > trace.t[i - 1]))
      throw InputError(name, long(i) + 2, "t", "time does not increase (row " + std::to_string(i + 1) + ")");
  CaseScore score;
  score.name = name;
  score.positive = !labels.faults.empty();
  const std::vector<double> w = row_durations(trace.t);
  const auto& airborne = labels.airborne_boot_s;
  const double onset = score.positive ? labels.faults.front().start_boot_s : INFINITY;

  for (const auto& fault : labels.faults) score.faults.push_back(score_fault(fault, trace, w, options));
  if (score.positive) {
    const FaultScore& first = score.faults.front();
    score.detected = std::all_of(score.faults.begin(), score.faults.end(), [](const FaultScore& f) { return f.detected; });
    score.first_alarm_correct = first.first_alarm_correct;
    score.dominant_mode = first.dominant_mode;
    score.delay_s = first.delay_s;
    score.release_s = first.release_s;
  }

  // False alarms before the onset, while airborne.
  for (std::size_t i = 0; i < trace.t.size(); ++i)
    if (trace.t[i] < onset && inside(airborne, trace.t[i])) {
      score.pre_onset_airborne_s += w[i];
      if (is_alarm(trace.mode_id[i])) score.pre_onset_alarm_s += w[i];
    }
  score.false_alarm_episodes = runs(trace, w, [&](std::size_t i) {
                                 return is_alarm(trace.mode_id[i]) && trace.t[i] < onset && inside(airborne, trace.t[i]);
                               }).size();
  score.pre_onset_false_alarm_share = ratio(score.pre_onset_alarm_s, score.pre_onset_airborne_s);
  score.false_alarm_episodes_per_min = ratio(double(score.false_alarm_episodes), score.pre_onset_airborne_s / 60.0);
  if (!score.positive) {
    const auto held = runs(trace, w, [&](std::size_t i) { return is_alarm(trace.mode_id[i]) && inside(airborne, trace.t[i]); });
    score.clean = std::none_of(held.begin(), held.end(), [&](const Run& r) { return r.duration() >= options.dwell_s; });
  }

  // Confusion and Brier score over the airborne rows.
  double brier_sum = 0.0, brier_time = 0.0;
  for (std::size_t i = 0; i < trace.t.size(); ++i) {
    if (!inside(airborne, trace.t[i])) continue;
    const int truth = true_status(labels, trace.t[i]);
    const int mode = trace.mode_id[i];
    if (mode >= 0 && mode < kVerdictCount) score.confusion_s[std::size_t(truth - 1)][std::size_t(mode)] += w[i];
    double sum = 0.0;
    bool known = true;
    for (int j = 0; j < kStatusCount; ++j) {
      const double mu = trace.mu[i][std::size_t(j)];
      known = known && std::isfinite(mu);
      sum += (mu - (j + 1 == truth ? 1.0 : 0.0)) * (mu - (j + 1 == truth ? 1.0 : 0.0));
    }
    if (!known) continue;
    brier_sum += w[i] * sum;
    brier_time += w[i];
  }
  score.brier = ratio(brier_sum, brier_time);

  if (reference != nullptr && score.positive) {
    if (trace.position.size() != trace.t.size())
      throw InputError(name, 0, "est_px", "a reference is given but the detector's output has no position estimate");
    if (reference->t.empty()) throw InputError(name, 0, "px4_x", "the reference has no autopilot position");
    auto in_window = [&](std::size_t i, double from) {
      return trace.t[i] >= from && trace.t[i] < from + options.error_window_s && inside(airborne, trace.t[i]) &&
             trace.position[i].allFinite();
    };
    Vector3 offset = Vector3::Zero();
    double before = 0.0;
    for (std::size_t i = 0; i < trace.t.size(); ++i)
      if (in_window(i, onset - options.error_window_s)) {
        offset += trace.position[i] - reference_at(*reference, trace.t[i]);
        before += 1.0;
      }
    std::vector<double> errors, aligned;
    for (std::size_t i = 0; i < trace.t.size(); ++i)
      if (in_window(i, onset)) {
        const Vector3 error = trace.position[i] - reference_at(*reference, trace.t[i]);
        errors.push_back(error.norm());
        if (before > 0) aligned.push_back((error - offset / before).norm());
      }
    score.position_error_p95_m = quantile(errors, 0.95);
    score.position_error_p95_aligned_m = quantile(aligned, 0.95);
  }
  return score;
}

ScoreTotals score_totals(std::span<const CaseScore> cases) {
  ScoreTotals totals;
  std::vector<double> delays, releases, p95, p95_aligned;
  double alarm = 0.0, airborne = 0.0, brier = 0.0;
  std::size_t episodes = 0, briers = 0;
  for (const CaseScore& c : cases) {
    ++totals.cases;
    (c.positive ? totals.positives : totals.negatives)++;
    if (c.detected.value_or(false)) ++totals.detected;
    if (c.first_alarm_correct.value_or(false)) ++totals.first_alarm_correct;
    if (c.clean.value_or(false)) ++totals.negatives_clean;
    if (c.delay_s) delays.push_back(*c.delay_s);
    if (c.release_s) releases.push_back(*c.release_s);
    if (c.position_error_p95_m) p95.push_back(*c.position_error_p95_m);
    if (c.position_error_p95_aligned_m) p95_aligned.push_back(*c.position_error_p95_aligned_m);
    alarm += c.pre_onset_alarm_s;
    airborne += c.pre_onset_airborne_s;
    episodes += c.false_alarm_episodes;
    if (c.brier) {
      brier += *c.brier;
      ++briers;
    }
    for (int i = 0; i < kStatusCount; ++i)
      for (int j = 0; j < kVerdictCount; ++j) totals.confusion_s[std::size_t(i)][std::size_t(j)] += c.confusion_s[std::size_t(i)][std::size_t(j)];
  }
  if (!delays.empty()) totals.delay_max_s = *std::max_element(delays.begin(), delays.end());
  totals.delay_median_s = quantile(delays, 0.5);
  if (!releases.empty()) totals.release_max_s = *std::max_element(releases.begin(), releases.end());
  totals.release_median_s = quantile(releases, 0.5);
  totals.pre_onset_false_alarm_share = ratio(alarm, airborne);
  totals.false_alarm_episodes_per_min = ratio(double(episodes), airborne / 60.0);
  totals.brier_mean = ratio(brier, double(briers));
  auto mean = [](const std::vector<double>& values) {
    double sum = 0.0;
    for (double v : values) sum += v;
    return ratio(sum, double(values.size()));
  };
  totals.position_error_p95_mean_m = mean(p95);
  totals.position_error_p95_aligned_mean_m = mean(p95_aligned);
  return totals;
}

}  // namespace copterhealth::fieldtest
