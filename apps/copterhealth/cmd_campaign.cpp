// `copterhealth campaign`: many seeded flights, parameter sweeps, per-run metrics and their
// aggregates. Threads on one machine; with the MPI build, `mpirun -np P copterhealth campaign`
// spreads the flights over ranks (see docs/performance.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/campaign.hpp"
#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/metrics_json.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::cli {
namespace {

struct CampaignOptions {
  long runs = 100;
  int threads = 0;  // 0: all hardware threads
  std::uint64_t seed = 1;
  std::string scenario = "paper";
  std::vector<std::string> sets, sweeps;
  std::vector<std::string> estimators = evaluation::case_study_estimators();
  std::string out = "copterhealth-campaign";
};

void write_runs_csv(const std::filesystem::path& path, const evaluation::CampaignSpec& spec,
                    const std::vector<evaluation::SweepPoint>& points,
                    const std::vector<evaluation::RunResult>& results) {
  io::AtomicOutputFile out(path);
  out.stream() << "point,run,seed,estimator";
  for (const auto& sweep : spec.sweeps) out.stream() << ',' << sweep.key;
  for (const auto& name : evaluation::run_metric_names()) out.stream() << ',' << name;
  out.stream() << '\n';
  for (const auto& r : results) {
    out.stream() << r.point << ',' << r.run << ',' << r.seed << ',' << r.estimator;
    // Sweep values may contain commas (lists): quote them.
    for (const auto& assignment : points[r.point].assignments) out.stream() << ",\"" << assignment.value << '"';
    for (std::size_t m = 0; m < evaluation::run_metric_names().size(); ++m) {
      const double value = evaluation::run_metric(r.metrics, m);
      out.stream() << ',' << (std::isfinite(value) ? io::format_number(value) : "");
    }
    out.stream() << '\n';
  }
  out.commit();
}

nlohmann::json summary_json(const evaluation::CampaignSpec& spec, const std::vector<evaluation::SweepPoint>& points,
                            const std::vector<evaluation::RunResult>& results) {
  nlohmann::json summary = {{"scenario", spec.scenario}, {"runs", spec.runs}, {"seed", spec.seed},
                            {"estimators", spec.estimators}};
  nlohmann::json sets = nlohmann::json::object();
  for (const auto& o : spec.overrides) sets[o.key] = o.value;
  summary["set"] = sets;
  summary["points"] = nlohmann::json::array();
  for (std::size_t p = 0; p < points.size(); ++p) {
    nlohmann::json point = {{"label", points[p].label()}};
    nlohmann::json assignments = nlohmann::json::object();
    for (const auto& a : points[p].assignments) assignments[a.key] = a.value;
    point["sweep"] = assignments;
    for (const auto& estimator : spec.estimators) {
      nlohmann::json metrics;
      for (std::size_t m = 0; m < evaluation::run_metric_names().size(); ++m) {
        std::vector<double> values;
        for (const auto& r : results)
          if (r.point == p && r.estimator == estimator) values.push_back(evaluation::run_metric(r.metrics, m));
        const auto a = evaluation::aggregate(values);
        auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
        metrics[evaluation::run_metric_names()[m]] = {{"n", a.count}, {"mean", number(a.mean)}, {"std", number(a.std)},
                                                      {"ci95", {number(a.ci_low), number(a.ci_high)}}};
      }
      point["estimators"][evaluation::output_name(estimator)] = metrics;
    }
    summary["points"].push_back(point);
  }
  return summary;
}

int campaign(const CampaignOptions& options) {
  evaluation::CampaignSpec spec;
  spec.scenario = options.scenario;
  spec.overrides = overrides_of(options.sets);
  for (const auto& text : options.sweeps) spec.sweeps.push_back(evaluation::parse_sweep(text));
  spec.estimators = options.estimators;
  spec.runs = options.runs;
  spec.seed = options.seed;
  if (spec.runs < 1) throw InputError("", 0, "--runs", "must be >= 1");
  for (const auto& e : spec.estimators)
    if (std::find(evaluation::case_study_estimators().begin(), evaluation::case_study_estimators().end(), e) ==
        evaluation::case_study_estimators().end())
      throw InputError("", 0, "--estimators", "unknown estimator '" + e + "'");
  const int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto points = evaluation::sweep_points(spec);
  const std::size_t total = evaluation::campaign_size(spec);
  io::CreatedDirectoryGuard created(options.out);  // removed again if the campaign fails
  std::fprintf(stderr, "copterhealth campaign: %zu point(s) x %ld run(s) x %zu estimator(s) = %zu flights on %d thread(s)\n",
               points.size(), spec.runs, spec.estimators.size(), total, threads);
  const auto started = std::chrono::steady_clock::now();
  auto progress = [&](std::size_t done) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const int width = 30;
    const int filled = static_cast<int>(width * done / total);
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu flights, %.1f s, ETA %.0f s ", filled, "##############################",
                 width - filled, "", done, total, elapsed, done ? elapsed * (total - done) / done : 0.0);
    if (done == total) std::fputc('\n', stderr);
  };
  const auto results = evaluation::run_campaign(spec, 0, total, threads, progress);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  write_runs_csv(std::filesystem::path(options.out) / "runs.csv", spec, points, results);
  nlohmann::json summary = summary_json(spec, points, results);
  summary["timing"] = {{"threads", threads}, {"wall_seconds", seconds}};
  io::write_json_file((std::filesystem::path(options.out) / "summary.json").string(), summary);
  created.keep();
  std::fprintf(stderr, "copterhealth campaign: %zu flights in %.1f s -> %s\n", total, seconds, options.out.c_str());
  return kExitOk;
}

}  // namespace

void add_campaign_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<CampaignOptions>();
  CLI::App* command = app.add_subcommand("campaign", "Monte Carlo campaign: many seeded flights, sweeps, aggregates");
  command->add_option("--runs", options->runs, "Flights per sweep point and estimator")->capture_default_str();
  command->add_option("--threads", options->threads, "Worker threads (0: all cores)")->capture_default_str();
  command->add_option("--seed", options->seed, "Campaign seed; run i uses a seed derived from it and i")
      ->capture_default_str();
  command->add_option("--scenario", options->scenario, "Built-in scenario name or YAML file")->capture_default_str();
  command->add_option("--set", options->sets, "Scenario override KEY=VALUE (repeatable)");
  command->add_option("--sweep", options->sweeps, "Swept key KEY=V1,V2,... (repeatable; Cartesian product)");
  command->add_option("--estimators", options->estimators, "Estimators to fly")->delimiter(',')->capture_default_str();
  command->add_option("--out", options->out, "Output directory")->capture_default_str();
  command->callback([&action, options] { action = [options] { return campaign(*options); }; });
}

}  // namespace copterhealth::cli
