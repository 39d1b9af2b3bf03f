#include "copterhealth/multicopter/scenario.hpp"

#include <cmath>
#include <numbers>

#include "copterhealth/core/error.hpp"

namespace copterhealth::multicopter {

Vector<kStateDim> BlockDeviations::variances() const {
  Vector<kStateDim> v;
  multicopter::position(v).setConstant(position * position);
  multicopter::velocity(v).setConstant(velocity * velocity);
  attitude(v).setConstant(angle * angle);
  rates(v).setConstant(rate * rate);
  return v;
}

std::string_view to_string(MeasurementUnits units) {
  return units == MeasurementUnits::si ? "si" : "cm-deg";
}

std::optional<MeasurementUnits> parse_measurement_units(std::string_view text) {
  if (text == "si") return MeasurementUnits::si;
  if (text == "cm-deg") return MeasurementUnits::centimetre_degree;
  return std::nullopt;
}

Vector<kStateDim> measurement_scale(MeasurementUnits units) {
  Vector<kStateDim> scale = Vector<kStateDim>::Ones();
  if (units == MeasurementUnits::centimetre_degree) {
    const double degrees_per_radian = 180.0 / std::numbers::pi;
    multicopter::position(scale).setConstant(100.0);
    multicopter::velocity(scale).setConstant(100.0);
    attitude(scale).setConstant(degrees_per_radian);
    rates(scale).setConstant(degrees_per_radian);
  }
  return scale;
}

EstimatorSettings::EstimatorSettings() {
  // Pi(0) [choice]: the text says only that q1 is dominant. Healthy moves to each anomaly with
  // 0.01, an anomaly recovers with 0.10 and moves to each other anomaly with 0.01, and each
  // status keeps the rest; with the paper's four statuses the rows are (0.97, 0.01, 0.01, 0.01)
  // and (0.10, 0.88, 0.01, 0.01). mu(0) is Pi(0)'s first row.
  constexpr double kOnset = 0.01, kRecovery = 0.10, kSwitch = 0.01;
  constexpr int S = kHealthStatusCount;
  for (int i = 0; i < S; ++i)
    for (int j = 0; j < S; ++j) {
      if (i == 0) transition(i, j) = j == 0 ? 1.0 - (S - 1) * kOnset : kOnset;
      else if (i == j) transition(i, j) = 1.0 - kRecovery - (S - 2) * kSwitch;
      else transition(i, j) = j == 0 ? kRecovery : kSwitch;
    }
  initial_probabilities = transition.row(0).transpose();
  for (int s = 0; s < kSensorCount; ++s) {
    anomaly_variance[s] = status_info(status_of(kSensors[s])).anomaly_variance;
    drift_rate[s] = status_info(status_of(kSensors[s])).drift_rate;
  }
}

ScenarioOverride parse_override(const std::string& text, const std::string& option) {
  const auto equals = text.find('=');
  if (equals == std::string::npos || equals == 0)
    throw InputError("", 0, option, "expected KEY=VALUE, got '" + text + "'");
  return {text.substr(0, equals), text.substr(equals + 1)};
}

long Scenario::step_count() const { return std::lround(duration / T); }

double Scenario::time_of_step(long k) const {
  const double rate = 1.0 / T;
  const double whole_rate = std::round(rate);
  if (std::abs(rate - whole_rate) < 1e-9 * rate) return static_cast<double>(k) / whole_rate;
  return static_cast<double>(k) * T;
}

const MissionPoint& Scenario::mission_at(double t) const {
  std::size_t i = 0;
  while (i + 1 < mission.size() && mission[i + 1].t <= t) ++i;
  return mission[i];
}

}  // namespace copterhealth::multicopter
