// K cycles of the 4-mode modified (or classic) IMM (ShsModel, the paper scenario's settings) on the
// recorded seed-1 paper flight, with H(k) when the second argument is 1: a program for
// instruction counts (bench/instruction-count.sh runs it under valgrind's callgrind with two K
// and takes the difference), which, unlike timings, the noise of a shared machine does not touch.
// The flight is recorded with the EKF in the loop (cheap); the cycles replay it in order.
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "copterhealth/io/scenario_file.hpp"
#include "paper_flight.hpp"

using namespace copterhealth;
using namespace copterhealth::multicopter;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s CYCLES [WITH_HEALTH: 0 or 1] [IMM: modified (default) or classic]\n", argv[0]);
    return 2;
  }
  const long cycles = std::atol(argv[1]);
  const bool with_health = argc > 2 && argv[2][0] == '1';
  const bool classic = argc > 3 && std::string_view(argv[3]) == "classic";
  Scenario scenario = io::load_scenario("paper");
  scenario.estimator.stuck_branch = false;
  const bench::PaperFlight flight = bench::record_flight(scenario, "ekf");
  hybrid::Imm<ShsModel> imm =
      bench::make_imm<ShsModel>(scenario, classic ? classic_imm_options(scenario) : modified_imm_options(scenario));
  double checksum = 0.0;
  for (long k = 0; k < cycles; ++k) {
    const std::size_t i = static_cast<std::size_t>(k) % flight.u.size();
    imm.step(flight.u[i], flight.y[i]);
    if (with_health) checksum += bench::health_degree(bench::position_mixture(imm), flight, i);
    checksum += imm.mean()[0];
  }
  std::printf("%.17g\n", checksum);
  return 0;
}
