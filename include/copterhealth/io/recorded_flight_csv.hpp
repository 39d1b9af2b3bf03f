// Recorded flights as CSV, the input of `copterhealth evaluate` (docs/formats.md): simulate's
// CSV, or any CSV with the same column names. Required: t, the applied input uz,uphi,utheta,upsi
// and the readings y_px..y_wpsi (a cell may be empty or `nan`: no reading that step). Optional:
// k, mode_true and the truth px..wpsi (then the ground-truth metrics are computed), and the
// mission point pM_x,pM_y,pM_z (else the scenario's mission is used).
#pragma once

#include <istream>
#include <string>

#include "copterhealth/evaluation/recorded_steps.hpp"
#include "copterhealth/io/csv_reader.hpp"
#include "copterhealth/multicopter/scenario.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::io {

class RecordedFlightCsv {
 public:
  RecordedFlightCsv(std::istream& in, std::string source, const multicopter::Scenario& scenario);

  /// Reads the next step into `step` (its mission pointer stays valid until the next call).
  /// False at the end; InputError for a malformed row, time not increasing, a missing input.
  bool next(multicopter::StepRecord& step);

  /// The file has the true status and state, so the flight can be scored.
  bool has_truth() const { return has_truth_; }
  long rows_read() const { return reader_.rows_read(); }
  /// 1-based line of the last step read.
  long line() const { return reader_.line(); }
  const std::string& source() const { return reader_.source(); }

 private:
  CsvReader reader_;
  const multicopter::Scenario& scenario_;
  std::optional<int> k_, mode_true_;
  int t_;
  std::array<int, multicopter::kInputDim> u_{};
  std::array<int, multicopter::kStateDim> y_{}, truth_{};
  std::optional<std::array<int, 3>> mission_;
  bool has_truth_ = false;
  multicopter::MissionPoint mission_point_;
  evaluation::RecordedStepRules rules_;
};

}  // namespace copterhealth::io
