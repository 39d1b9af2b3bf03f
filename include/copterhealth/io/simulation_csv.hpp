// The CSV written by `copterhealth simulate` (docs/formats.md): one row per step with the
// columns k,t,mode_true,anomaly, the truth, the applied input, the measurements, the mission
// point and the yaw setpoint, in that order; numbers printed shortest round-trip exact.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "copterhealth/io/text_file.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::io {

/// The leading columns of simulate's CSV (a contract: extend, never rename).
std::vector<std::string> simulation_columns();

/// The columns describing an observer's estimate, shared by simulate's and evaluate's CSVs:
/// est_px..est_wpsi, the position covariance P_px_px,P_px_py,P_px_pz,P_py_py,P_py_pz,P_pz_pz,
/// mu_1..mu_4 and mode_id (0: none recognised). mu_* and mode_id are empty cells for an
/// observer without health statuses.
std::vector<std::string> estimate_columns();
void write_estimate_cells(CsvLine& line, const multicopter::EstimateSnapshot& estimate);

/// Header and rows of simulate's CSV; with `with_estimate` the estimate columns follow.
void write_simulation_header(std::ostream& out, bool with_estimate);
void write_simulation_row(std::ostream& out, const multicopter::StepRecord& step,
                          const multicopter::EstimateSnapshot* estimate);

/// A header line from column names.
void write_header(std::ostream& out, const std::vector<std::string>& columns);

}  // namespace copterhealth::io
