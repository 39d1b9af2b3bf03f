// `copterhealth evaluate`: run an estimator offline on a recorded flight, opened by
// io::open_recorded_flight: a CSV in simulate's format, a PX4 ULog or an ArduPilot DataFlash log.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/estimators.hpp"
#include "copterhealth/evaluation/log_evaluation.hpp"
#include "copterhealth/evaluation/recorded_steps.hpp"
#include "copterhealth/io/flight_csv.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "copterhealth/io/flight_file.hpp"
#include "copterhealth/io/log_flight_csv.hpp"
#include "copterhealth/io/metrics_json.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/io/text_file.hpp"
#include "report_script.hpp"

namespace copterhealth::cli {
namespace {

struct EvaluateOptions {
  std::vector<std::string> sets;  // --set KEY=VALUE scenario overrides
  std::string input;
  std::string estimator = "modified_imm";
  std::string scenario = "paper";
  std::string out = "copterhealth-evaluate";
  bool figures = true;
  bool scenario_given = false;
  std::string compass = "MAG";  // ArduPilot logs: which compass message
  std::string labels;           // a log's fault labels (inject's OUT.labels.json), for the report
};

/// `evaluate --input FLIGHT.ulg` (or an ArduPilot FLIGHT.bin): the IMU-driven IMM on a real
/// flight (docs/real-flights.md).
int evaluate_log(const EvaluateOptions& options) {
  if (options.scenario_given)
    throw InputError("", 0, "--scenario", "a ULog is evaluated with the log model; use --set for its settings");
  if (options.out == "-") throw InputError("", 0, "--out", "a ULog evaluation writes a directory (--out - is for CSV input)");
  evaluation::LogEvaluationSettings settings;
  settings.imm = evaluation::log_estimator_options(options.estimator);
  for (const auto& assignment : options.sets) io::apply_log_setting(settings, assignment);
  // The labels are read (and refused) before anything is written; the report shades their windows.
  std::string labels_text;
  if (!options.labels.empty()) {
    io::read_labels(options.labels);
    labels_text = io::read_text_file(options.labels);
  }

  // The output directory first: a directory of its own, put in place of --out when complete.
  io::OutputDirectory output(options.out);
  const std::filesystem::path& out = output.path();
  std::fprintf(stderr, "copterhealth evaluate: reading %s ...\n", options.input.c_str());
  const io::OpenedFlight opened = io::open_recorded_flight(options.input, {options.compass});
  const multicopter::RecordedFlight& flight = opened.log();
  for (const auto& note : opened.notes()) std::fprintf(stderr, "  %s\n", note.c_str());

  io::AtomicOutputFile flight_csv(out / "flight.csv");
  const auto& horizons = settings.forecast.horizons;
  io::write_log_flight_header(flight_csv.stream(), horizons);
  const std::size_t total = flight.imu.size();
  std::size_t next_report = total / 10;
  const auto evaluation = evaluation::evaluate_recorded_flight(flight, settings, [&](const evaluation::LogStep& step) {
    io::write_log_flight_row(flight_csv.stream(), step, horizons.size());
    flight_csv.check();
    if (static_cast<std::size_t>(step.k) >= next_report && total >= 1000) {
      std::fprintf(stderr, "copterhealth evaluate: %3.0f%% (t = %.1f s)\n", 100.0 * step.k / total, step.t);
      next_report += total / 10;
    }
  });
  flight_csv.commit();
  const auto& summary = evaluation.summary;
  io::write_interval_health_csv((out / "interval_health.csv").string(), evaluation.interval_health);
  nlohmann::json document = io::to_json(summary, settings);
  document["input"] = std::filesystem::path(options.input).filename().string();
  document["estimator"] = options.estimator;
  io::write_json_file((out / "summary.json").string(), document);
  if (!labels_text.empty()) {
    io::AtomicOutputFile labels(out / "labels.json");
    labels.stream() << labels_text;
    labels.commit();
  }
  std::string recognised;
  for (int verdict = 1; verdict < multicopter::kVerdictCount; ++verdict) {
    const auto& info = multicopter::verdict_info(verdict);
    char share[64];
    std::snprintf(share, sizeof share, "%s %.1f%%, ", std::string(info.name).c_str(),
                  100 * summary.time_fraction_recognised[static_cast<std::size_t>(verdict)]);
    recognised += share;
  }
  std::fprintf(stderr,
               "copterhealth evaluate: %ld steps, t = %.1f .. %.1f s -> %s\n"
               "  recognised: %snone %.1f%%; mean H %.3f\n  %s\n",
               summary.steps, summary.t_start, summary.t_end, options.out.c_str(), recognised.c_str(),
               100 * summary.time_fraction_recognised[0], summary.mean_H, io::step_time_text(summary.step_time).c_str());
  bool report = false;
  if (options.figures) {
    std::fprintf(stderr, "copterhealth evaluate: drawing figures and report.html ...\n");
    report = make_figures_and_report(out.string(), "log_report.py");
  }
  output.commit();
  if (report) std::printf("report: %s\n", (std::filesystem::path(options.out) / "report.html").string().c_str());
  return kExitOk;
}

/// `evaluate --input FLIGHT.csv`: an estimator of the paper's model on recorded steps.
int evaluate_steps(const EvaluateOptions& options) {
  if (!options.labels.empty())
    throw InputError("", 0, "--labels", "fault labels go with a log (.ulg or .bin), not a CSV");
  const multicopter::Scenario scenario = io::load_scenario(options.scenario, overrides_of(options.sets));
  // Refuses an unknown estimator before the file is read.
  std::optional<evaluation::RecordedStepEstimator> estimator;
  estimator.emplace(scenario, options.estimator, false);
  io::OpenedFlight opened = io::open_recorded_flight(options.input);
  io::RecordedFlightCsv& flight = opened.steps(scenario);

  // Streaming (--out -): flight.csv rows on stdout as they come, for online use.
  const bool streaming = options.out == "-";
  // A directory of its own, put in place of --out when complete; declared first, so that it is
  // removed after flight_csv has removed its temporary file.
  std::optional<io::OutputDirectory> output;
  std::optional<io::AtomicOutputFile> flight_csv;
  if (!streaming) {
    output.emplace(options.out);
    flight_csv.emplace(output->path() / "flight.csv");
  }
  std::ostream& out = streaming ? std::cout : flight_csv->stream();
  const auto& horizons = scenario.health.forecast.horizons;
  io::write_flight_header(out, horizons);

  if (flight.has_truth()) estimator.emplace(scenario, options.estimator, true);
  multicopter::StepRecord step;
  while (flight.next(step)) {
    evaluation::HealthOfStep health;
    try {
      health = estimator->add(step);
    } catch (const NumericalError& e) {  // readings the model cannot take (1e300, say): the input's
      throw InputError(flight.source(), flight.line(), "", std::string("the estimator cannot take this row: ") + e.what());
    }
    io::write_flight_row(out, step, estimator->estimate(), health, flight.has_truth(), horizons.size());
    if (flight_csv) flight_csv->check();
    if (streaming) out.flush();
  }
  if (flight.rows_read() == 0) throw InputError(options.input, 2, "", "no data rows after the header");
  if (streaming) return kExitOk;
  flight_csv->commit();
  const evaluation::FlightEvaluation evaluation = estimator->evaluation();
  io::write_interval_health_csv((output->path() / "interval_health.csv").string(), evaluation.interval_health);
  nlohmann::json summary = io::to_json(evaluation, scenario, estimator->step_time());
  summary["input"] = std::filesystem::path(options.input).filename().string();
  summary["estimator"] = options.estimator;
  io::write_json_file((output->path() / "summary.json").string(), summary);
  std::fprintf(stderr, "copterhealth evaluate: %ld steps with %s -> %s\n  %s\n", flight.rows_read(),
               options.estimator.c_str(), options.out.c_str(), io::step_time_text(estimator->step_time()).c_str());
  // With the truth: run's metrics.json, scenario.yaml and report for this one estimator (its
  // files at the top of --out, as "files" says).
  bool report = false;
  if (evaluation.metrics) {
    nlohmann::json metrics = io::run_metrics_header(scenario, evaluation.summary.steps);
    metrics["input"] = summary["input"];
    const std::string& name = options.estimator;
    metrics["estimators"][name] = io::estimator_entry_json(*evaluation.metrics, evaluation.summary.mean_H,
                                                           estimator->step_time());
    metrics["files"][name] = {{"flight", "flight.csv"}, {"interval_health", "interval_health.csv"}};
    io::write_json_file((output->path() / "metrics.json").string(), metrics);
    io::AtomicOutputFile yaml(output->path() / "scenario.yaml");
    yaml.stream() << io::scenario_text(options.scenario, overrides_of(options.sets));
    yaml.commit();
    if (options.figures) {
      std::fprintf(stderr, "copterhealth evaluate: drawing figures and report.html ...\n");
      report = make_figures_and_report(output->path().string());
    }
  }
  output->commit();
  if (report) std::printf("report: %s\n", (std::filesystem::path(options.out) / "report.html").string().c_str());
  return kExitOk;
}

int evaluate(const EvaluateOptions& options) {
  return io::flight_format(options.input) == io::FlightFormat::csv ? evaluate_steps(options) : evaluate_log(options);
}

}  // namespace

void add_evaluate_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<EvaluateOptions>();
  CLI::App* command = app.add_subcommand("evaluate", "Run an estimator offline on a recorded flight (CSV)");
  command->add_option("--input", options->input,
                      "Recorded flight: CSV (simulate's format), - for stdin, or a PX4 ULog (.ulg)")
      ->required();
  command->add_option("--estimator", options->estimator, "ekf, classic_imm or modified_imm (a ULog: the IMMs)")
      ->transform(estimator_spelling())
      ->capture_default_str();
  command->add_option("--scenario", options->scenario,
                      "Scenario whose vehicle, noises and estimator settings the model uses (CSV input)")
      ->capture_default_str();
  command->add_flag("!--no-figures", options->figures,
                    "Write CSV and JSON only (a ULog, or a CSV with truth columns, otherwise gets figures "
                    "and report.html)");
  command->add_option("--compass", options->compass, "ArduPilot .bin input: MAG, MAG2 or MAG3")->capture_default_str();
  command->add_option("--labels", options->labels,
                      "Log input: the fault labels of an injected log (inject's OUT.labels.json), copied to "
                      "OUT/labels.json and shaded in the report");
  command->add_option("--set", options->sets, "Scenario override KEY=VALUE, e.g. estimator.policy=drop (repeatable)");
  command->add_option("--out", options->out, "Output directory, or - to stream flight.csv rows to stdout")
      ->capture_default_str();
  command->callback([&action, options, command] {
    options->scenario_given = command->count("--scenario") > 0;
    action = [options] { return evaluate(*options); };
  });
}

}  // namespace copterhealth::cli
