// Outputs of `copterhealth evaluate --input FLIGHT.ulg` (docs/formats.md, "flight.csv of a
// real flight log"): flight.csv one row per IMU step, summary.json, and the --set keys of the
// log evaluation's settings.
#pragma once

#include <ostream>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "copterhealth/evaluation/log_evaluation.hpp"

namespace copterhealth::io {

/// The columns of a log's flight.csv (a contract: extend, never rename), ending with
/// H_pred_<N>s for each of `horizons` (flight_csv.hpp's prediction columns).
std::vector<std::string> log_flight_columns(std::span<const double> horizons = {});
void write_log_flight_header(std::ostream& out, std::span<const double> horizons = {});
/// One row; `horizons`: the number of H_pred columns of the header.
void write_log_flight_row(std::ostream& out, const evaluation::LogStep& step, std::size_t horizons = 0);

nlohmann::json to_json(const evaluation::LogSummary& summary, const evaluation::LogEvaluationSettings& settings);

/// Applies one `KEY=VALUE` override to the settings (keys: log_setting_keys()); InputError
/// naming the field on an unknown key or a bad value.
void apply_log_setting(evaluation::LogEvaluationSettings& settings, const std::string& assignment);
void apply_log_setting(evaluation::LogEvaluationSettings& settings, const std::string& key, const std::string& value);
std::vector<std::string> log_setting_keys();

}  // namespace copterhealth::io
