#include "copterhealth/io/recorded_flight_csv.hpp"

#include <cmath>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {

using namespace multicopter;

RecordedFlightCsv::RecordedFlightCsv(std::istream& in, std::string source, const Scenario& scenario)
    : reader_(in, std::move(source), {"anomaly"}), scenario_(scenario) {
  k_ = reader_.find("k");
  t_ = reader_.require("t");
  for (int i = 0; i < kInputDim; ++i) u_[i] = reader_.require(kInputNames[i]);
  for (int i = 0; i < kStateDim; ++i) y_[i] = reader_.require("y_" + std::string(kStateNames[i]));
  mode_true_ = reader_.find("mode_true");
  has_truth_ = mode_true_.has_value();
  for (int i = 0; i < kStateDim && has_truth_; ++i) {
    const auto column = reader_.find(kStateNames[i]);
    if (!column) has_truth_ = false;
    else truth_[i] = *column;
  }
  const auto x = reader_.find("pM_x"), y = reader_.find("pM_y"), z = reader_.find("pM_z");
  if (x && y && z) mission_ = std::array<int, 3>{*x, *y, *z};
}

bool RecordedFlightCsv::next(StepRecord& step) {
  if (!reader_.next()) return false;
  step.t = reader_.number(t_);
  if (std::isnan(step.t)) reader_.fail(t_, "time is missing");
  if (!(step.t > last_t_)) reader_.fail(t_, "time does not increase (previous row: " + std::to_string(last_t_) + ")");
  last_t_ = step.t;
  step.k = reader_.rows_read();
  if (k_) {
    const double k = reader_.number(*k_);
    // |k| < 2^53: an integer a double holds exactly, and far inside long (no overflowing cast).
    if (std::isnan(k) || k != std::floor(k) || std::abs(k) >= 0x1p53)
      reader_.fail(*k_, "expected an integer step index");
    step.k = static_cast<long>(k);
  }
  for (int i = 0; i < kInputDim; ++i) {
    step.u[i] = reader_.number(u_[i]);
    if (std::isnan(step.u[i])) reader_.fail(u_[i], "the applied input is missing (the model needs it every step)");
  }
  for (int i = 0; i < kStateDim; ++i) step.y[i] = reader_.number(y_[i]);
  step.anomaly = nullptr;
  step.mode_true = HealthStatus::healthy;
  if (has_truth_) {
    const double mode = reader_.number(*mode_true_);
    if (!(mode == 1 || mode == 2 || mode == 3 || mode == 4)) reader_.fail(*mode_true_, "expected 1, 2, 3 or 4");
    step.mode_true = static_cast<HealthStatus>(static_cast<int>(mode));
    for (int i = 0; i < kStateDim; ++i) {
      step.truth[i] = reader_.number(truth_[i]);
      if (std::isnan(step.truth[i])) reader_.fail(truth_[i], "the true state is missing");
    }
  } else {
    step.truth.setConstant(std::nan(""));
  }
  mission_point_ = scenario_.mission_at(step.t);
  if (mission_) {
    for (int i = 0; i < 3; ++i) {
      mission_point_.position[i] = reader_.number((*mission_)[i]);
      if (std::isnan(mission_point_.position[i])) reader_.fail((*mission_)[i], "the mission point is missing");
    }
  }
  step.mission = &mission_point_;
  return true;
}

}  // namespace copterhealth::io
