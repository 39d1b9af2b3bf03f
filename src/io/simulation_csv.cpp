#include "copterhealth/io/simulation_csv.hpp"

#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

using namespace multicopter;

std::vector<std::string> simulation_columns() {
  std::vector<std::string> columns = {"k", "t", "mode_true", "anomaly"};
  for (auto name : kStateNames) columns.emplace_back(name);
  for (auto name : kInputNames) columns.emplace_back(name);
  for (auto name : kStateNames) columns.push_back("y_" + std::string(name));
  for (const char* name : {"pM_x", "pM_y", "pM_z", "psi_d"}) columns.emplace_back(name);
  return columns;
}

void write_simulation_header(std::ostream& out) {
  const auto columns = simulation_columns();
  for (std::size_t i = 0; i < columns.size(); ++i) out << (i ? "," : "") << columns[i];
  out << '\n';
}

void write_simulation_row(std::ostream& out, const StepRecord& step) {
  out << step.k << ',' << format_number(step.t) << ',' << static_cast<int>(step.mode_true) << ','
      << anomaly_label(step.anomaly);
  for (int i = 0; i < kStateDim; ++i) out << ',' << format_number(step.truth[i]);
  for (int i = 0; i < kInputDim; ++i) out << ',' << format_number(step.u[i]);
  for (int i = 0; i < kStateDim; ++i) out << ',' << format_number(step.y[i]);
  for (int i = 0; i < 3; ++i) out << ',' << format_number(step.mission->position[i]);
  out << ',' << format_number(step.mission->psi) << '\n';
}

}  // namespace copterhealth::io
