#include "copterhealth/multicopter/scenario.hpp"

#include <cmath>
#include <numbers>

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
  // Pi(0) of paper-notes.md section 3 [choice]: the text says only that q1 is dominant.
  transition << 0.97, 0.01, 0.01, 0.01,  //
      0.10, 0.88, 0.01, 0.01,            //
      0.10, 0.01, 0.88, 0.01,            //
      0.10, 0.01, 0.01, 0.88;
  initial_probabilities << 0.97, 0.01, 0.01, 0.01;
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
