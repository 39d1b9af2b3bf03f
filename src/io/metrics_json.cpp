#include "copterhealth/io/metrics_json.hpp"

#include <cmath>
#include <cstdio>

#include "copterhealth/io/text_file.hpp"
#include "copterhealth/multicopter/health_status.hpp"

namespace copterhealth::io {

using nlohmann::json;

namespace {
template <class T>
json optional_json(const std::optional<T>& value) {
  return value ? json(*value) : json(nullptr);
}
}  // namespace

json reliability_json(const std::vector<evaluation::ReliabilityBin>& reliability) {
  json bins = json::array();
  for (const auto& b : reliability)
    bins.push_back({{"bin_low", b.low}, {"bin_high", b.high}, {"count", b.count},
                    {"mean_H", optional_json(b.mean_H)}, {"observed", optional_json(b.observed)}});
  return bins;
}

json to_json(const evaluation::FlightMetrics& m) {
  json j;
  j["steps"] = m.steps;
  j["position_rmse"] = m.position_rmse;
  j["position_rmse_per_interval"] = m.position_rmse_per_interval;
  j["identification_accuracy"] = optional_json(m.identification_accuracy);
  json per_interval = json::array();
  for (const auto& value : m.identification_accuracy_per_interval) per_interval.push_back(optional_json(value));
  j["identification_accuracy_per_interval"] = per_interval;
  if (m.has_modes) {
    json columns = {"none"};
    json rows = json::array();
    for (std::size_t s = 1; s <= m.confusion.size(); ++s) {
      columns.push_back("q" + std::to_string(s));
      rows.push_back("q" + std::to_string(s));
    }
    j["confusion_matrix"] = {{"rows", rows}, {"columns", columns}, {"counts", m.confusion}};
  } else {
    j["confusion_matrix"] = nullptr;
  }
  json delays = json::array();
  for (const auto& d : m.detection_delays)
    delays.push_back({{"onset", d.onset}, {"status", d.status}, {"label", d.label}, {"delay", optional_json(d.delay)}});
  j["detection_delay"] = delays;
  j["false_alarm_rate"] = optional_json(m.false_alarm_rate);
  j["no_mode_share"] = optional_json(m.no_mode_share);
  j["brier"] = m.brier;
  j["brier_threshold"] = m.brier_threshold;
  j["reliability"] = reliability_json(m.reliability);
  j["mean_H_per_interval"] = m.mean_H_per_interval;
  json forecasts = json::array();
  for (const auto& f : m.forecasts)
    forecasts.push_back({{"horizon", f.horizon},
                         {"column", "H_pred_" + format_number(f.horizon) + "s"},
                         {"forecasts", f.forecasts},
                         {"event_rate", f.event_rate},
                         {"brier", f.brier},
                         {"brier_current_H", f.brier_current_H},
                         {"brier_threshold", f.brier_threshold},
                         {"reliability", reliability_json(f.reliability)}});
  j["prediction"] = forecasts;
  if (m.strict_interval)
    j["strict_interval"] = {{"windows", m.strict_interval->windows},
                            {"event_rate", m.strict_interval->event_rate},
                            {"brier_strict", m.strict_interval->brier_strict},
                            {"brier_mean", m.strict_interval->brier_mean}};
  else
    j["strict_interval"] = nullptr;
  return j;
}

json to_json(const std::vector<evaluation::Interval>& intervals) {
  json list = json::array();
  for (const auto& i : intervals)
    list.push_back({{"start", i.start}, {"end", i.end}, {"status", i.status}, {"label", i.label}});
  return list;
}

json status_names_json() {
  json names = json::array();
  for (const auto& info : multicopter::kStatusTable) names.push_back(std::string(info.name));
  return names;
}

json statuses_json() {
  json statuses = json::array();
  for (const auto& info : multicopter::kStatusTable)
    statuses.push_back({{"id", static_cast<int>(info.status)}, {"name", std::string(info.name)},
                        {"title", std::string(info.title)}, {"colour", std::string(info.colour)}});
  return statuses;
}

json to_json(const evaluation::FlightEvaluation& evaluation, const multicopter::Scenario& scenario,
             const StepTimeSummary& step_time) {
  json shares = json::array();
  for (double share : evaluation.summary.recognised_share) shares.push_back(share);
  json summary = {{"scenario", scenario.name},        {"steps", evaluation.summary.steps},
                  {"T", scenario.T},                  {"mean_H", evaluation.summary.mean_H},
                  {"recognised_share", shares},       {"status_names", status_names_json()},
                  {"statuses", statuses_json()}};
  if (evaluation.metrics) summary["metrics"] = to_json(*evaluation.metrics);
  add_step_time(summary, step_time);
  return summary;
}

json run_metrics_header(const multicopter::Scenario& scenario, long steps) {
  json header = {{"scenario", scenario.name},
                 {"eps", scenario.health.set.eps},
                 {"region", std::string(health::to_string(scenario.health.set.region))},
                 {"window", scenario.health.window},
                 {"steps", steps},
                 {"T", scenario.T},
                 {"status_names", status_names_json()},
                 {"statuses", statuses_json()}};
  header["intervals"] = to_json(evaluation::status_intervals(scenario));
  return header;
}

json estimator_entry_json(const evaluation::FlightMetrics& metrics, double mean_H, const StepTimeSummary& step_time) {
  json entry = to_json(metrics);
  entry["mean_H"] = mean_H;
  add_step_time(entry, step_time);
  return entry;
}

void add_step_time(json& document, const StepTimeSummary& step_time) {
  // To the nanosecond: the clock's differences carry rounding noise below it.
  const auto ns = [](double us) { return std::round(us * 1e3) / 1e3; };
  document["step_time_us"] = {{"p50", ns(step_time.p50)},
                              {"p99", ns(step_time.p99)},
                              {"p999", ns(step_time.p999)},
                              {"max", ns(step_time.max)}};
  document["realtime_margin"] = step_time.realtime_margin;
}

void add_prediction_time(json& document, const StepTimeSummary& prediction_time) {
  if (prediction_time.steps == 0) return;
  const auto ns = [](double us) { return std::round(us * 1e3) / 1e3; };
  document["prediction_time_us"] = {{"count", prediction_time.steps},
                                    {"p50", ns(prediction_time.p50)},
                                    {"p99", ns(prediction_time.p99)},
                                    {"max", ns(prediction_time.max)}};
  document["prediction_margin"] =
      prediction_time.max > 0.0 ? prediction_time.sample_period * 1e6 / prediction_time.max : 0.0;
}

std::string step_time_text(const StepTimeSummary& step_time) {
  char text[160];
  std::snprintf(text, sizeof text, "real-time margin %.0fx (p99.9 %.1f us, max %.1f us, step %.3g ms)",
                step_time.realtime_margin, step_time.p999, step_time.max, step_time.sample_period * 1e3);
  return text;
}

void write_json_file(const std::string& path, const json& document) {
  AtomicOutputFile out(path);
  out.stream() << document.dump(2) << '\n';
  out.commit();
}

}  // namespace copterhealth::io
