// `copterhealth run`: the main job. The case study of the paper, flown once per estimator in
// its own closed loop with the same random numbers, evaluated against the truth, written as
// CSV, JSON, figures and one HTML report.
#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/flight_csv.hpp"
#include "copterhealth/io/metrics_json.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/io/text_file.hpp"
#include "report_script.hpp"

namespace copterhealth::cli {
namespace {

struct RunOptions {
  std::vector<std::string> sets;  // --set KEY=VALUE scenario overrides
  std::string out = "copterhealth-out";
  std::string scenario = "paper";
  std::optional<std::uint64_t> seed;
  std::vector<std::string> beside;  // --beside "SCENARIO [KEY=VALUE ...]"
  bool figures = true;
};

std::string cell(const std::optional<double>& value, double scale = 1.0, int precision = 3) {
  if (!value) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", precision, *value * scale);
  return text;
}

void print_summary(const std::vector<evaluation::EstimatorFlight>& flights) {
  std::printf("\n%-14s %9s %9s %9s %9s %9s %9s %9s %10s %10s\n", "estimator", "RMSE [m]", "accuracy", "false al.",
              "no mode", "Brier H", "Brier 0/1", "mean H", "us/cycle", "RT margin");
  for (const auto& flight : flights) {
    const auto& m = *flight.metrics;
    std::printf("%-14s %9.3f %9s %9s %9s %9.4f %9.4f %9s %10.1f %9.0fx\n", flight.estimator.c_str(), m.position_rmse,
                cell(m.identification_accuracy).c_str(), cell(m.false_alarm_rate).c_str(),
                cell(m.no_mode_share).c_str(), m.brier, m.brier_threshold,
                cell(flight.summary.mean_H).c_str(),
                flight.seconds_per_cycle * 1e6, flight.step_time.realtime_margin);
  }
}

/// A scenario flown beside the main one (--beside "SCENARIO [KEY=VALUE ...]"): its name or YAML
/// file, its overrides, and the folder under OUT/beside/ it is written to.
struct BesideRun {
  std::string spec;
  std::string scenario;
  std::vector<std::string> sets;
  std::string folder;
};

BesideRun parse_beside(const std::string& spec) {
  BesideRun beside{spec, {}, {}, {}};
  std::istringstream words(spec);
  std::string word;
  while (words >> word) (beside.scenario.empty() ? beside.scenario : beside.sets.emplace_back()) = word;
  if (beside.scenario.empty()) throw InputError("--beside: empty; give a scenario name or YAML file");
  for (char c : spec) beside.folder += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '=' || c == '-')
                                           ? c : '_';
  return beside;
}

/// Flies `scenario` (read from `scenario_name` with the overrides `sets`, whose text goes to
/// scenario.yaml) once per case-study estimator into `out` (flight.csv and interval_health.csv per
/// estimator, scenario.yaml) and prints the summary table; returns the metrics.json document.
nlohmann::json fly_case_study(const multicopter::Scenario& scenario, const std::string& scenario_name,
                              const std::vector<std::string>& sets, std::optional<std::uint64_t> seed_option,
                              const std::filesystem::path& out) {
  const std::uint64_t seed = seed_option.value_or(scenario.seed);
  std::fprintf(stderr, "copterhealth run: scenario %s, seed %llu, %ld steps, output in %s\n", scenario.name.c_str(),
               static_cast<unsigned long long>(seed), scenario.step_count(), out.string().c_str());
  nlohmann::json metrics = io::run_metrics_header(scenario, scenario.step_count());
  metrics["seed"] = seed;
  std::vector<evaluation::EstimatorFlight> flights;
  const auto& estimators = evaluation::case_study_estimators();
  for (std::size_t e = 0; e < estimators.size(); ++e) {
    const std::string& name = estimators[e];
    const auto started = std::chrono::steady_clock::now();
    std::fprintf(stderr, "[%zu/%zu] %-13s flying and evaluating ...", e + 1, estimators.size(), estimators[e].c_str());
    std::filesystem::create_directories(out / name);
    io::AtomicOutputFile flight_csv(out / name / "flight.csv");
    const auto& horizons = scenario.health.forecast.horizons;
    io::write_flight_header(flight_csv.stream(), horizons);
    auto flight = evaluation::fly_and_evaluate(
        scenario, seed, estimators[e],
        [&](const multicopter::StepRecord& step, const multicopter::EstimateSnapshot& estimate,
            const evaluation::HealthOfStep& health) {
          io::write_flight_row(flight_csv.stream(), step, estimate, health, /*with_truth=*/true, horizons.size());
          flight_csv.check();
        });
    flight_csv.commit();
    io::write_interval_health_csv((out / name / "interval_health.csv").string(), flight.interval_health);
    nlohmann::json entry = io::estimator_entry_json(*flight.metrics, flight.summary.mean_H, flight.step_time);
    entry["time_per_cycle_us"] = flight.seconds_per_cycle * 1e6;
    io::add_prediction_time(entry, flight.prediction_time);
    metrics["estimators"][name] = entry;
    std::fprintf(stderr, " done in %.2f s\n",
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
    flights.push_back(std::move(flight));
  }
  {
    io::AtomicOutputFile yaml(out / "scenario.yaml");
    yaml.stream() << io::scenario_text(scenario_name, overrides_of(sets));
    yaml.commit();
  }
  print_summary(flights);
  return metrics;
}

int run(const RunOptions& options) {
  std::vector<BesideRun> beside;
  for (const std::string& spec : options.beside) {
    beside.push_back(parse_beside(spec));
    for (std::size_t i = 0; i + 1 < beside.size(); ++i)
      if (beside[i].folder == beside.back().folder)
        throw InputError("--beside: '" + spec + "' would be written where '" + beside[i].spec + "' is (beside/" +
                         beside.back().folder + "); give each scenario once");
  }
  // Every scenario is read before anything is flown, so that a bad one stops the run at once.
  const multicopter::Scenario scenario = io::load_scenario(options.scenario, overrides_of(options.sets));
  std::vector<multicopter::Scenario> beside_scenarios;
  for (const BesideRun& b : beside) beside_scenarios.push_back(io::load_scenario(b.scenario, overrides_of(b.sets)));

  // Written into a directory of its own, put in place of --out when complete (docs/robustness.md).
  io::OutputDirectory output(options.out);
  const std::filesystem::path& out = output.path();
  nlohmann::json metrics = fly_case_study(scenario, options.scenario, options.sets, options.seed, out);
  bool report = false;
  for (std::size_t i = 0; i < beside.size(); ++i) {
    const BesideRun& b = beside[i];
    const std::filesystem::path folder = std::filesystem::path("beside") / b.folder;
    std::printf("\nbeside: %s\n", b.spec.c_str());
    io::write_json_file((out / folder / "metrics.json").string(),
                        fly_case_study(beside_scenarios[i], b.scenario, b.sets, std::nullopt, out / folder));
    metrics["beside"].push_back({{"spec", b.spec}, {"scenario", b.scenario}, {"set", b.sets},
                                 {"folder", folder.generic_string()}});
    if (options.figures) make_figures_and_report((out / folder).string());
  }
  io::write_json_file((out / "metrics.json").string(), metrics);
  if (options.figures) {
    std::fprintf(stderr, "copterhealth run: drawing figures and report.html ...\n");
    report = make_figures_and_report(out.string());
  }
  output.commit();
  if (report) std::printf("\nreport: %s\n", (std::filesystem::path(options.out) / "report.html").string().c_str());
  return kExitOk;
}

}  // namespace

void add_run_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<RunOptions>();
  CLI::App* run_command = app.add_subcommand(
      "run", "The main job: the paper's case study with every estimator, metrics, figures and report.html");
  run_command->add_option("--out", options->out, "Output directory")->capture_default_str();
  run_command->add_option("--scenario", options->scenario, "Built-in scenario name or YAML file")
      ->capture_default_str();
  run_command->add_option("--set", options->sets, "Scenario override KEY=VALUE, e.g. estimator.policy=drop (repeatable)");
  run_command->add_option("--seed", options->seed, "Random seed (default: the scenario's)")
      ->check(non_negative_integer());
  run_command->add_option("--beside", options->beside,
                          "Also fly this scenario (name or YAML, then KEY=VALUE overrides, space-separated) "
                          "into OUT/beside/ and compare it in the report (repeatable)");
  run_command->add_flag("!--no-figures", options->figures, "Write CSV and JSON only");
  run_command->callback([&action, options] { action = [options] { return run(*options); }; });
}

}  // namespace copterhealth::cli
