// `copterhealth inject`: a copy of a real ULog with labelled sensor faults, and `copterhealth
// score`: any detector's flight.csv against those labels (docs/field-test-bench.md).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "copterhealth/io/json_input.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/io/ulog_injection.hpp"

namespace copterhealth::cli {
namespace {

struct InjectOptions {
  std::string input;
  std::vector<std::string> faults;
  std::uint64_t seed = 1;
  std::string out;
};

int run_inject(const InjectOptions& options) {
  std::vector<fieldtest::FaultSpec> faults;
  for (const auto& text : options.faults) faults.push_back(fieldtest::parse_fault_spec(text));
  std::error_code ignored;
  if (std::filesystem::equivalent(options.input, options.out, ignored))
    throw InputError(options.out, 0, "--out", "is the input log; write the copy elsewhere");
  const auto labels = io::write_injected_log(options.input, faults, options.seed, options.out);
  std::cerr << "copterhealth inject: " << labels.faults.size() << (labels.faults.size() == 1 ? " fault" : " faults")
            << " -> " << options.out << ", " << io::labels_path_for(options.out) << "\n";
  for (const auto& f : labels.faults) {
    char line[256];
    std::snprintf(line, sizeof line, "  %s: %.3f .. %.3f s (log), %zu samples, expected mode %d\n", f.spec.text.c_str(),
                  f.start_log_s, f.end_log_s, f.samples, f.expected_mode);
    std::cerr << line;
  }
  return kExitOk;
}

struct ScoreOptions {
  std::vector<std::string> labels, flights, references;
  std::string batch;
  double dwell = 0.5;
  double error_window = 10.0;
  std::string json;
};

/// The cases of a batch file: {"cases": [{"labels": ..., "flight": ..., "reference": ...}]},
/// paths relative to the batch file.
std::vector<io::ScoreCaseFiles> batch_cases(const std::string& path) {
  const auto j = io::parse_json_document(io::read_text_file(path), path);
  const auto cases = j.find("cases");
  if (!j.is_object() || cases == j.end() || !cases->is_array())
    throw InputError(path, 0, "cases", "expected {\"cases\": [{\"labels\": ..., \"flight\": ...}, ...]}");
  const auto base = std::filesystem::path(path).parent_path();
  std::vector<io::ScoreCaseFiles> out;
  for (std::size_t i = 0; i < cases->size(); ++i) {
    const auto& c = (*cases)[i];
    auto file = [&](const char* key, bool required) -> std::string {
      if (!c.is_object() || !c.contains(key)) {
        if (required) throw InputError(path, 0, "cases[" + std::to_string(i) + "]." + key, "missing");
        return "";
      }
      if (!c[key].is_string()) throw InputError(path, 0, "cases[" + std::to_string(i) + "]." + key, "expected a path");
      return (base / c[key].get<std::string>()).string();
    };
    out.push_back({file("labels", true), file("flight", true), file("reference", false)});
  }
  return out;
}

std::string cell(const std::optional<double>& v, const char* format = "%.3f") {
  if (!v) return "-";
  char text[32];
  std::snprintf(text, sizeof text, format, *v);
  return text;
}
std::string cell(const std::optional<bool>& v) { return v ? (*v ? "yes" : "no") : "-"; }

int run_score(const ScoreOptions& options) {
  std::vector<io::ScoreCaseFiles> cases;
  if (!options.batch.empty()) cases = batch_cases(options.batch);
  if (options.labels.size() != options.flights.size())
    throw InputError("", 0, "--flight", "give one --flight per --labels (" + std::to_string(options.labels.size()) +
                                            " labels, " + std::to_string(options.flights.size()) + " flights)");
  if (!options.references.empty() && options.references.size() != options.labels.size())
    throw InputError("", 0, "--reference", "give one --reference per --labels, or none");
  for (std::size_t i = 0; i < options.labels.size(); ++i)
    cases.push_back({options.labels[i], options.flights[i], options.references.empty() ? "" : options.references[i]});
  if (cases.empty()) throw InputError("", 0, "--labels", "nothing to score: give --labels and --flight, or --batch");

  fieldtest::ScoreOptions settings;
  settings.dwell_s = options.dwell;
  settings.error_window_s = options.error_window;
  std::vector<fieldtest::CaseScore> scores;
  fieldtest::ScoreTotals totals;
  const auto json = io::score_files(cases, settings, &scores, &totals);

  std::printf("%-40s %8s %9s %6s %9s %8s %9s %7s %8s\n", "case", "detected", "1st-alarm", "domin.", "delay_s",
              "pre-FA", "FA/min", "brier", "p95_m");
  for (const auto& s : scores)
    std::printf("%-40s %8s %9s %6s %9s %8s %9s %7s %8s\n", s.name.c_str(),
                s.positive ? cell(s.detected).c_str() : (s.clean.value_or(false) ? "clean" : "ALARM"),
                cell(s.first_alarm_correct).c_str(),
                s.dominant_mode ? std::to_string(*s.dominant_mode).c_str() : "-", cell(s.delay_s, "%.2f").c_str(),
                cell(s.pre_onset_false_alarm_share).c_str(), cell(s.false_alarm_episodes_per_min, "%.2f").c_str(),
                cell(s.brier).c_str(), cell(s.position_error_p95_m, "%.2f").c_str());
  std::printf("totals: %zu cases; detected %zu/%zu, first alarm correct %zu/%zu, negatives clean %zu/%zu; "
              "median delay %s s; pre-onset false alarms %s of airborne time, %s episodes/min; mean Brier %s\n",
              totals.cases, totals.detected, totals.positives, totals.first_alarm_correct, totals.positives,
              totals.negatives_clean, totals.negatives, cell(totals.delay_median_s, "%.2f").c_str(),
              cell(totals.pre_onset_false_alarm_share).c_str(), cell(totals.false_alarm_episodes_per_min, "%.2f").c_str(),
              cell(totals.brier_mean).c_str());
  if (!options.json.empty()) {
    io::AtomicOutputFile out(options.json);
    out.stream() << json.dump(2) << '\n';
    out.commit();
  }
  return kExitOk;
}

}  // namespace

void add_inject_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<InjectOptions>();
  CLI::App* command = app.add_subcommand(
      "inject", "Write a copy of a PX4 ULog with labelled sensor faults (docs/field-test-bench.md)");
  command->add_option("--input", options->input, "Source ULog (.ulg)")->required();
  command
      ->add_option("--fault", options->faults,
                   "SENSOR.KIND:key=value,... with start (and duration) in s since the log's first timestamp, e.g. "
                   "gps.noise:std=7,start=30,duration=20; sensors and kinds: " + fieldtest::fault_catalogue() +
                       " (repeatable; none: a clean copy)");
  command->add_option("--seed", options->seed, "Seed of the injected noise")->capture_default_str()->check(non_negative_integer());
  command->add_option("--out", options->out, "Output ULog; the labels go to OUT.labels.json beside it")->required();
  command->callback([&action, options] { action = [options] { return run_inject(*options); }; });
}

void add_score_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<ScoreOptions>();
  CLI::App* command = app.add_subcommand(
      "score", "Score a detector's flight.csv against the labels of an injected log (docs/field-test-bench.md)");
  command->add_option("--labels", options->labels, "Labels file written by inject (repeatable)");
  command->add_option("--flight", options->flights, "The detector's flight.csv (t, mode_id, mu_1..mu_4), one per --labels");
  command->add_option("--reference", options->references,
                      "flight.csv of `evaluate` on the clean source log: position error against its px4_x..px4_z");
  command->add_option("--batch", options->batch, "JSON {\"cases\": [{\"labels\", \"flight\", \"reference\"}, ...]}");
  command->add_option("--dwell", options->dwell, "Seconds a status must hold to count as detected or as an alarm")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  command->add_option("--error-window", options->error_window,
                      "Seconds from the first fault's start over which the position error is taken")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  command->add_option("--json", options->json, "Write the scores (cases and totals) as JSON");
  command->callback([&action, options] { action = [options] { return run_score(*options); }; });
}

}  // namespace copterhealth::cli
