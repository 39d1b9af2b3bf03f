#include "copterhealth/io/flight_csv.hpp"

#include "copterhealth/io/simulation_csv.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

using namespace multicopter;

std::vector<std::string> prediction_columns(std::span<const double> horizons) {
  std::vector<std::string> columns;
  for (double horizon : horizons) columns.push_back("H_pred_" + format_number(horizon) + "s");
  return columns;
}

void write_prediction_cells(CsvLine& line, const health::Forecast& forecast, std::size_t horizons) {
  for (std::size_t h = 0; h < horizons; ++h) {
    line << ',';
    if (static_cast<int>(h) < forecast.count) line << forecast.H[h];
  }
}

std::vector<std::string> flight_columns(std::span<const double> horizons) {
  std::vector<std::string> columns = {"k", "t", "mode_true", "anomaly", "px", "py", "pz", "y_px", "y_py", "y_pz"};
  for (auto& column : estimate_columns()) columns.push_back(column);
  for (const char* column : {"H", "H_threshold", "pM_x", "pM_y", "pM_z"}) columns.emplace_back(column);
  for (auto& column : prediction_columns(horizons)) columns.push_back(column);
  return columns;
}

void write_flight_header(std::ostream& out, std::span<const double> horizons) {
  write_header(out, flight_columns(horizons));
}

void write_flight_row(std::ostream& out, const StepRecord& step, const EstimateSnapshot& estimate,
                      const evaluation::HealthOfStep& health, bool with_truth, std::size_t horizons) {
  CsvLine line(out);
  line << step.k << ',' << step.t << ',';
  if (with_truth) {
    line << static_cast<int>(step.mode_true) << ',' << anomaly_label(step.anomaly);
    for (int i = 0; i < 3; ++i) line << ',' << step.truth[kPx + i];
  } else {
    line << ",,,,";
  }
  for (int i = 0; i < 3; ++i) (line << ',').value_or_empty(step.y[kPx + i]);
  write_estimate_cells(line, estimate);
  line << ',' << health.H << ',' << health.H_threshold;
  for (int i = 0; i < 3; ++i) line << ',' << step.mission->position[i];
  write_prediction_cells(line, health.H_pred, horizons);
  line << '\n';
}

void write_interval_health_csv(const std::string& path, const std::vector<health::IntervalHealth>& windows) {
  AtomicOutputFile out(path);
  out.stream() << "t_start,t_end,H_interval,H_strict\n";
  for (const auto& w : windows)
    out.stream() << format_number(w.t_start) << ',' << format_number(w.t_end) << ',' << format_number(w.health) << ','
                 << (w.strict ? format_number(*w.strict) : "") << '\n';
  out.commit();
}

}  // namespace copterhealth::io
