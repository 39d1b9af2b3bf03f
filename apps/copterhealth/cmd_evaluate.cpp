// `copterhealth evaluate`: run an estimator offline on a recorded flight.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/flight_csv.hpp"
#include "copterhealth/io/recorded_flight_csv.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::cli {
namespace {

struct EvaluateOptions {
  std::vector<std::string> sets;  // --set KEY=VALUE scenario overrides
  std::string input;
  std::string estimator = "modified-imm";
  std::string scenario = "paper";
  std::string out = "copterhealth-evaluate";
};

int evaluate(const EvaluateOptions& options) {
  const multicopter::Scenario scenario = io::load_scenario(options.scenario, overrides_of(options.sets));
  auto observer = multicopter::make_observer(options.estimator, scenario);
  if (!observer || options.estimator == "ideal")
    throw InputError("", 0, "--estimator", "unknown estimator '" + options.estimator + "'");
  std::ifstream file;
  if (options.input != "-") {
    std::error_code error;
    if (!std::filesystem::is_regular_file(options.input, error))
      throw InputError(options.input, 0, "--input", "no such file");
    file.open(options.input, std::ios::binary);
    if (!file) throw InputError(options.input, 0, "--input", "cannot open file for reading");
  }
  std::istream& in = options.input == "-" ? std::cin : file;
  io::RecordedFlightCsv flight(in, options.input == "-" ? "<stdin>" : options.input, scenario);

  // Streaming (--out -): flight.csv rows on stdout as they come, for online use.
  const bool streaming = options.out == "-";
  // A refused run leaves no output directory behind when it made it (flight.csv itself is
  // atomic); the guard is declared first so it runs after flight_csv has removed its temporary.
  std::optional<io::CreatedDirectoryGuard> created;
  std::optional<io::AtomicOutputFile> flight_csv;
  if (!streaming) {
    created.emplace(options.out);
    flight_csv.emplace(std::filesystem::path(options.out) / "flight.csv");
  }
  std::ostream& out = streaming ? std::cout : flight_csv->stream();
  io::write_flight_header(out);

  evaluation::FlightEvaluator evaluator(scenario, flight.has_truth());
  health::IntervalHealthAccumulator windows(scenario.health.window);
  std::vector<health::IntervalHealth> interval_health;
  multicopter::EstimateSnapshot estimate;
  multicopter::StepRecord step;
  bool first = true;
  while (flight.next(step)) {
    if (first) {
      // The first reading starts the filter, with P(0) = R (design.md "defaults").
      multicopter::State start = step.y;
      for (int i = 0; i < multicopter::kStateDim; ++i)
        if (std::isnan(start[i])) start[i] = scenario.initial_state[i];
      observer->reset(start, scenario.measurement_std.variances().asDiagonal().toDenseMatrix());
      first = false;
    }
    observer->step({step.u, step.y, step.truth});
    observer->snapshot(estimate);
    const auto health = evaluator.add(step, estimate);
    if (auto window = windows.add(step.t, health.H)) interval_health.push_back(*window);
    io::write_flight_row(out, step, estimate, health, flight.has_truth());
    if (streaming) out.flush();
  }
  if (flight.rows_read() == 0) throw InputError(options.input, 2, "", "no data rows after the header");
  if (streaming) return kExitOk;
  flight_csv->commit();
  if (auto window = windows.finish()) interval_health.push_back(*window);
  io::write_interval_health_csv((std::filesystem::path(options.out) / "interval_health.csv").string(), interval_health);
  created->keep();
  std::fprintf(stderr, "copterhealth evaluate: %ld steps with %s -> %s\n", flight.rows_read(),
               options.estimator.c_str(), options.out.c_str());
  return kExitOk;
}

}  // namespace

void add_evaluate_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<EvaluateOptions>();
  CLI::App* command = app.add_subcommand("evaluate", "Run an estimator offline on a recorded flight (CSV)");
  command->add_option("--input", options->input, "Recorded flight CSV (simulate's format), or - for stdin")
      ->required();
  command->add_option("--estimator", options->estimator, "ekf, classic-imm or modified-imm")->capture_default_str();
  command->add_option("--scenario", options->scenario,
                      "Scenario whose vehicle, noises and estimator settings the model uses")
      ->capture_default_str();
  command->add_option("--set", options->sets, "Scenario override KEY=VALUE, e.g. estimator.policy=drop (repeatable)");
  command->add_option("--out", options->out, "Output directory, or - to stream flight.csv rows to stdout")
      ->capture_default_str();
  command->callback([&action, options] { action = [options] { return evaluate(*options); }; });
}

}  // namespace copterhealth::cli
