// K cycles of the 4-mode modified IMM (ShsModel, the paper scenario's estimator settings) on the
// recorded seed-1 paper flight, with H(k) when the second argument is 1: a program for
// instruction counts (bench/instruction-count.sh runs it under valgrind's callgrind with two K
// and takes the difference), which, unlike timings, the noise of a shared machine does not touch.
// The flight is recorded with the EKF in the loop (cheap); the cycles replay it in order.
#include <array>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"

using namespace copterhealth;
using namespace copterhealth::multicopter;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CYCLES [WITH_HEALTH: 0 or 1]\n", argv[0]);
    return 2;
  }
  const long cycles = std::atol(argv[1]);
  const bool with_health = argc > 2 && argv[2][0] == '1';
  Scenario scenario = io::load_scenario("paper");
  scenario.estimator.stuck_branch = false;
  std::vector<Input> u;
  std::vector<Measurement> y;
  std::vector<Vector3> mission_point;
  const auto recorder = make_observer("ekf", scenario);
  simulate(scenario, 1, *recorder, [&](const StepRecord& step, const Observer&) {
    u.push_back(step.u);
    y.push_back(step.y);
    mission_point.push_back(step.mission->position);
  });
  const ShsModel model(scenario);
  const StateCovariance P0 = scenario.measurement_std.variances().asDiagonal();
  hybrid::Imm<ShsModel> imm(model, modified_imm_options(scenario), ShsModel::transition_matrix(scenario.estimator),
                            ShsModel::initial_probabilities(scenario.estimator), scenario.initial_state, P0);
  double checksum = 0.0;
  for (long k = 0; k < cycles; ++k) {
    const std::size_t i = static_cast<std::size_t>(k) % u.size();
    imm.step(u[i], y[i]);
    if (with_health) {
      std::array<health::MixtureComponent, ShsModel::kModeCount> components;
      for (int j = 0; j < ShsModel::kModeCount; ++j)
        components[j] = {imm.mode_probabilities()[j], position(imm.mode_mean(j)), position_covariance(imm.mode_covariance(j))};
      checksum += health::mixture_probability(health::Region::ball, components, mission_point[i], scenario.health.eps,
                                              health::kFlightHealthTolerance);
    }
    checksum += imm.mean()[0];
  }
  std::printf("%.17g\n", checksum);
  return 0;
}
