// `copterhealth simulate`: one closed-loop flight, one CSV row per step.
#include <iostream>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/estimators.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/io/simulation_csv.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::cli {
namespace {

struct SimulateOptions {
  std::vector<std::string> sets;  // --set KEY=VALUE scenario overrides
  std::string scenario = "paper";
  std::optional<std::uint64_t> seed;
  std::string observer = "ideal";
  std::string out;
};

int run_simulate(const SimulateOptions& options) {
  const multicopter::Scenario scenario = io::load_scenario(options.scenario, overrides_of(options.sets));
  const auto observer = evaluation::observer_for(options.observer, scenario);
  io::AtomicOutputFile out(options.out);
  // The reference observers' estimates are the truth or the raw readings: nothing to add.
  const bool with_estimate = options.observer != "ideal" && options.observer != "measured";
  io::write_simulation_header(out.stream(), with_estimate);
  multicopter::EstimateSnapshot estimate;
  multicopter::simulate(scenario, options.seed.value_or(scenario.seed), *observer,
                        [&](const multicopter::StepRecord& step, const multicopter::Observer& observer) {
                          if (with_estimate) observer.snapshot(estimate);
                          io::write_simulation_row(out.stream(), step, with_estimate ? &estimate : nullptr);
                          out.check();
                        });
  out.commit();
  return kExitOk;
}

}  // namespace

void add_simulate_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* simulate = app.add_subcommand("simulate", "Simulate one closed-loop flight and write it as CSV");
  simulate->add_option("--scenario", options->scenario, "Built-in scenario name or YAML file")
      ->capture_default_str();
  simulate->add_option("--set", options->sets, "Scenario override KEY=VALUE, e.g. estimator.policy=drop (repeatable)");
  simulate->add_option("--seed", options->seed, "Random seed (default: the scenario's)")
      ->check(non_negative_integer());
  simulate->add_option("--observer", options->observer,
                       "Observer in the loop: " + [] {
                         std::string names;
                         for (const auto& n : multicopter::observer_names()) names += (names.empty() ? "" : ", ") + n;
                         return names;
                       }())
      ->transform(estimator_spelling())
      ->capture_default_str();
  simulate->add_option("--out", options->out, "Output CSV file")->required();
  simulate->callback([&action, options] { action = [options] { return run_simulate(*options); }; });
}

}  // namespace copterhealth::cli
