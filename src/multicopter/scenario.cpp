#include "copterhealth/multicopter/scenario.hpp"

#include <cmath>

namespace copterhealth::multicopter {

Vector<kStateDim> BlockDeviations::variances() const {
  Vector<kStateDim> v;
  multicopter::position(v).setConstant(position * position);
  multicopter::velocity(v).setConstant(velocity * velocity);
  attitude(v).setConstant(angle * angle);
  rates(v).setConstant(rate * rate);
  return v;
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
