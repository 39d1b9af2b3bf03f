// flight.csv of `evaluate` and `run` (docs/formats.md): per step the true status and position
// when known, the readings of position, the estimate (simulation_csv.hpp's estimate columns),
// the health degree, the 0/1 rule and the mission point.
#pragma once

#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/health/interval_health.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

/// The columns of the predicted health H_N, one per horizon: H_pred_<N>s ("H_pred_5s").
std::vector<std::string> prediction_columns(std::span<const double> horizons);
/// The cells of those columns: H_N of `forecast`, empty where it has none.
void write_prediction_cells(CsvLine& line, const health::Forecast& forecast, std::size_t horizons);

/// The columns of flight.csv (a contract: extend, never rename):
/// k,t,mode_true,anomaly,px,py,pz,y_px,y_py,y_pz, the estimate columns, H,H_threshold,pM_x,pM_y,pM_z,
/// then H_pred_<N>s for each of the scenario's horizons.
std::vector<std::string> flight_columns(std::span<const double> horizons = {});

void write_flight_header(std::ostream& out, std::span<const double> horizons = {});
/// One row; with `with_truth` false the truth cells (mode_true, anomaly, px, py, pz) are empty.
/// `horizons`: the number of H_pred columns of the header.
void write_flight_row(std::ostream& out, const multicopter::StepRecord& step,
                      const multicopter::EstimateSnapshot& estimate, const evaluation::HealthOfStep& health,
                      bool with_truth, std::size_t horizons = 0);

/// interval_health.csv: t_start,t_end,H_interval,H_strict (empty: not forecast), written atomically.
void write_interval_health_csv(const std::string& path, const std::vector<health::IntervalHealth>& windows);

}  // namespace copterhealth::io
