// metrics.json of `run` (docs/formats.md).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "copterhealth/core/step_time.hpp"
#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/evaluation/metrics.hpp"

namespace copterhealth::io {

/// One estimator's metrics as JSON (null where a value does not exist, e.g. accuracy of the EKF).
nlohmann::json to_json(const evaluation::FlightMetrics& metrics);
nlohmann::json to_json(const std::vector<evaluation::Interval>& intervals);

/// The health statuses' names, in table order (the key "status_names"), and the table itself
/// (the key "statuses": id, name, title and colour of each, for the reports' legends).
nlohmann::json status_names_json();
nlohmann::json statuses_json();

/// summary.json of `evaluate` on recorded steps (docs/formats.md): scenario, steps, T, mean_H,
/// recognised_share (none, then each status), the status table, the step costs, and with the
/// truth the metrics `run` gives per estimator ("metrics").
nlohmann::json to_json(const evaluation::FlightEvaluation& evaluation, const multicopter::Scenario& scenario,
                       const StepTimeSummary& step_time);

/// metrics.json of `run` without its "estimators": scenario, eps, region, window, steps, T, the
/// status table and the scenario's intervals (`evaluate` on a flight with truth writes the same).
nlohmann::json run_metrics_header(const multicopter::Scenario& scenario, long steps);
/// One estimator's entry of metrics.json "estimators": its metrics, mean_H and step costs.
nlohmann::json estimator_entry_json(const evaluation::FlightMetrics& metrics, double mean_H,
                                    const StepTimeSummary& step_time);

/// A flight's step costs into `document`: "step_time_us" {p50, p99, p999, max} and
/// "realtime_margin" (the sample period over the 99.9th percentile; docs/formats.md).
void add_step_time(nlohmann::json& document, const StepTimeSummary& step_time);
/// The predictions' costs into `document`: "prediction_time_us" {count, p50, p99, max} and
/// "prediction_margin" (the prediction interval over the largest; docs/health-prediction.md).
void add_prediction_time(nlohmann::json& document, const StepTimeSummary& prediction_time);
/// The line the CLI prints of it: "real-time margin 120x (p99.9 33.1 us, max 80.2 us, step 4 ms)".
std::string step_time_text(const StepTimeSummary& step_time);

/// Write `document` atomically, indented, numbers round-trip exact.
void write_json_file(const std::string& path, const nlohmann::json& document);

}  // namespace copterhealth::io
