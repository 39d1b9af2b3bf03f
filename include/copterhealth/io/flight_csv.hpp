// flight.csv of `evaluate` and `run` (docs/formats.md): per step the true status and position
// when known, the readings of position, the estimate (simulation_csv.hpp's estimate columns),
// the health degree, the 0/1 rule and the mission point.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/health/interval_health.hpp"

namespace copterhealth::io {

/// The columns of flight.csv (a contract: extend, never rename):
/// k,t,mode_true,anomaly,px,py,pz,y_px,y_py,y_pz, the estimate columns, H,H_threshold,pM_x,pM_y,pM_z.
std::vector<std::string> flight_columns();

void write_flight_header(std::ostream& out);
/// One row; with `with_truth` false the truth cells (mode_true, anomaly, px, py, pz) are empty.
void write_flight_row(std::ostream& out, const multicopter::StepRecord& step,
                      const multicopter::EstimateSnapshot& estimate, const evaluation::HealthOfStep& health,
                      bool with_truth);

/// interval_health.csv: t_start,t_end,H_interval, written atomically.
void write_interval_health_csv(const std::string& path, const std::vector<health::IntervalHealth>& windows);

}  // namespace copterhealth::io
