// The CSV written by `copterhealth simulate` (docs/formats.md): one row per step with the
// columns k,t,mode_true,anomaly, the truth, the applied input, the measurements, the mission
// point and the yaw setpoint, in that order; numbers printed shortest round-trip exact.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::io {

/// The leading columns of simulate's CSV (a contract: extend, never rename).
std::vector<std::string> simulation_columns();

void write_simulation_header(std::ostream& out);
void write_simulation_row(std::ostream& out, const multicopter::StepRecord& step);

}  // namespace copterhealth::io
