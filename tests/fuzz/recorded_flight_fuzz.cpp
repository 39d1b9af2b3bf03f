// libFuzzer target: recorded flights as CSV, the input of `evaluate` (io/recorded_flight_csv.hpp),
// read with the built-in paper scenario like the CLI's default.
#include <cmath>
#include <sstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/recorded_flight_csv.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "fuzz_support.hpp"

void copterhealth::fuzz::recorded_flight(std::string_view text) {
  static const multicopter::Scenario scenario = io::load_scenario("paper");
  try {
    std::istringstream in{std::string(text)};
    io::RecordedFlightCsv flight(in, "fuzz-flight.csv", scenario);
    multicopter::StepRecord step;
    double last_t = -1e300;
    while (flight.next(step)) {
      // What the reader promises: time finite and strictly increasing, inputs present.
      check(std::isfinite(step.t) && step.t > last_t, "time not finite or not increasing");
      check(step.u.allFinite(), "an applied input is not finite");
      check(step.mission != nullptr && step.mission->position.allFinite(), "no finite mission point");
      last_t = step.t;
    }
  } catch (const InputError&) {
  }
}

COPTERHEALTH_FUZZ_ENTRY(copterhealth::fuzz::recorded_flight)
