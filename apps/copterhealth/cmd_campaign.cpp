// `copterhealth campaign`: many seeded flights, parameter sweeps, per-run metrics and their
// aggregates. Threads on one machine; with the MPI build (CMake option COPTERHEALTH_WITH_MPI),
// `mpirun -np P copterhealth campaign` spreads the flights over ranks and rank 0 writes the same
// runs.csv and summary.json (see docs/performance.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <thread>
#include <utility>

#include <unistd.h>

#if defined(COPTERHEALTH_WITH_MPI)
#include <mpi.h>
#endif

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/campaign.hpp"
#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/metrics_json.hpp"
#include "copterhealth/io/scenario_file.hpp"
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

// The one metric that is a wall-clock measurement: its aggregates go to timing.json, so that
// summary.json depends only on the seeds (byte-identical between thread counts and MPI ranks).
constexpr std::string_view kTimingMetric = "time_per_cycle_us";

nlohmann::json aggregate_json(const std::vector<evaluation::RunResult>& results, std::size_t point,
                              const std::string& estimator, std::size_t metric) {
  std::vector<double> values;
  for (const auto& r : results)
    if (r.point == point && r.estimator == estimator) values.push_back(evaluation::run_metric(r.metrics, metric));
  const auto a = evaluation::aggregate(values, evaluation::run_metric_range(metric));
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"n", a.count}, {"mean", number(a.mean)}, {"std", number(a.std)}, {"ci95", {number(a.ci_low), number(a.ci_high)}}};
}

nlohmann::json summary_json(const evaluation::CampaignSpec& spec, const std::vector<evaluation::SweepPoint>& points,
                            const std::vector<evaluation::RunResult>& results, bool timing) {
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
        const std::string& name = evaluation::run_metric_names()[m];
        if ((name == kTimingMetric) == timing) metrics[name] = aggregate_json(results, p, estimator, m);
      }
      point["estimators"][estimator] = metrics;
    }
    summary["points"].push_back(point);
  }
  return summary;
}

/// This process's place among the MPI ranks (rank 0 of 1 without MPI).
struct Ranks {
  int rank = 0;
  int size = 1;
};

#if defined(COPTERHEALTH_WITH_MPI)
/// MPI for the lifetime of the process: initialised on first use (only the calling thread talks
/// to MPI; the flights' worker threads never do), finalised at exit.
class MpiSession {
 public:
  static MpiSession& instance() {
    static MpiSession session;
    return session;
  }
  Ranks ranks() const { return ranks_; }
  /// MPI_Finalize now (idempotent), rather than in a static destructor at exit.
  void finalize() {
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (owner_ && !finalised) MPI_Finalize();
  }

 private:
  MpiSession() {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
      int provided = 0;
      MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
      owner_ = true;
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &ranks_.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks_.size);
  }
  ~MpiSession() { finalize(); }
  Ranks ranks_;
  bool owner_ = false;
};

Ranks mpi_ranks() { return MpiSession::instance().ranks(); }
void mpi_finalize() { MpiSession::instance().finalize(); }
#else
Ranks mpi_ranks() { return {}; }
void mpi_finalize() {}
#endif

/// The contiguous block of flight indices a rank flies: [total r / P, total (r + 1) / P).
std::pair<std::size_t, std::size_t> flights_of_rank(std::size_t total, const Ranks& ranks) {
  const auto size = static_cast<std::size_t>(ranks.size), rank = static_cast<std::size_t>(ranks.rank);
  return {total * rank / size, total * (rank + 1) / size};
}

/// Every flight of the campaign, in index order, on rank 0 (other ranks: an empty list). Each
/// rank flies its block on `threads` threads; the metrics are gathered on rank 0, which knows
/// each flight's point, run, estimator and seed from its index. The numbers are the same as in
/// a one-process run: the same flights with the same seeds, aggregated in the same order.
std::vector<evaluation::RunResult> run_flights(const evaluation::CampaignSpec& spec, std::size_t total, int threads,
                                               const Ranks& ranks, const std::function<void(std::size_t)>& progress) {
  const auto [first, end] = flights_of_rank(total, ranks);
  if (ranks.size == 1) return evaluation::run_campaign(spec, first, end, threads, progress);
#if defined(COPTERHEALTH_WITH_MPI)
  std::vector<evaluation::RunResult> mine;
  try {
    mine = evaluation::run_campaign(spec, first, end, threads, progress);
  } catch (const std::exception& e) {
    // The other ranks would wait for this one's results forever: stop them all.
    const bool bad_input = dynamic_cast<const InputError*>(&e) != nullptr;
    std::fprintf(stderr, "copterhealth: %s (MPI rank %d): %s\n", bad_input ? "error" : "internal error", ranks.rank,
                 e.what());
    MPI_Abort(MPI_COMM_WORLD, bad_input ? kExitBadInput : kExitInternal);
  }
  const std::size_t metric_count = evaluation::run_metric_names().size();
  std::vector<double> packed;
  packed.reserve(mine.size() * metric_count);
  for (const auto& r : mine)
    for (std::size_t m = 0; m < metric_count; ++m) packed.push_back(evaluation::run_metric(r.metrics, m));
  std::vector<int> counts(static_cast<std::size_t>(ranks.size)), offsets(static_cast<std::size_t>(ranks.size));
  for (int r = 0; r < ranks.size; ++r) {
    const auto [a, b] = flights_of_rank(total, {r, ranks.size});
    counts[static_cast<std::size_t>(r)] = static_cast<int>((b - a) * metric_count);
    offsets[static_cast<std::size_t>(r)] = static_cast<int>(a * metric_count);
  }
  std::vector<double> all(ranks.rank == 0 ? total * metric_count : 0);
  MPI_Gatherv(packed.data(), static_cast<int>(packed.size()), MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
              MPI_DOUBLE, 0, MPI_COMM_WORLD);
  std::vector<evaluation::RunResult> results;
  if (ranks.rank != 0) return results;
  results.reserve(total);
  for (std::size_t index = 0; index < total; ++index) {
    evaluation::RunResult r = evaluation::campaign_flight(spec, index);
    const double* v = all.data() + index * metric_count;
    for (std::size_t m = 0; m < metric_count; ++m) evaluation::set_run_metric(r.metrics, m, v[m]);
    results.push_back(std::move(r));
  }
  return results;
#else
  (void)threads;
  (void)progress;
  throw std::logic_error("several ranks without MPI");
#endif
}

int campaign(const CampaignOptions& options) {
  evaluation::CampaignSpec spec;
  spec.scenario = options.scenario;
  spec.make_scenario = [name = options.scenario](const std::vector<multicopter::ScenarioOverride>& overrides) {
    return io::load_scenario(name, overrides);
  };
  spec.overrides = overrides_of(options.sets);
  for (const auto& text : options.sweeps) spec.sweeps.push_back(evaluation::parse_sweep(text));
  spec.estimators = options.estimators;
  spec.runs = options.runs;
  spec.seed = options.seed;
  evaluation::check_case_study_estimators(spec.estimators);
  const Ranks ranks = mpi_ranks();
  const int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto points = evaluation::sweep_points(spec);
  const std::size_t total = evaluation::campaign_size(spec);
  std::optional<io::OutputDirectory> output;  // rank 0's; put in place of --out when complete
  if (ranks.rank == 0) {
    output.emplace(options.out);
    std::fprintf(stderr, "copterhealth campaign: %zu point(s) x %ld run(s) x %zu estimator(s) = %zu flights on %d thread(s)",
                 points.size(), spec.runs, spec.estimators.size(), total, threads);
    if (ranks.size > 1) std::fprintf(stderr, " x %d MPI ranks (progress: rank 0's share)", ranks.size);
    std::fputc('\n', stderr);
  }
  const auto started = std::chrono::steady_clock::now();
  // On a terminal one bar redrawn in place after every flight; into a file or a CI log one line
  // per tenth of the flights instead of thousands of carriage returns.
  const bool terminal = isatty(fileno(stderr)) == 1;
  std::size_t last_tenth = 0;
  auto progress = [&, total = flights_of_rank(total, ranks).second - flights_of_rank(total, ranks).first](std::size_t done) {
    if (ranks.rank != 0) return;
    const std::size_t tenth = 10 * done / total;
    if (!terminal && tenth == last_tenth && done != total) return;
    last_tenth = tenth;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const int width = 30;
    const int filled = static_cast<int>(width * done / total);
    std::fprintf(stderr, "%s[%.*s%*s] %zu/%zu flights, %.1f s, ETA %.0f s%s", terminal ? "\r" : "", filled,
                 "##############################", width - filled, "", done, total, elapsed,
                 done ? elapsed * (total - done) / done : 0.0, terminal ? " " : "\n");
    if (terminal && done == total) std::fputc('\n', stderr);
  };
  const auto results = run_flights(spec, total, threads, ranks, progress);
  if (ranks.size > 1) mpi_finalize();  // every rank is done with MPI: rank 0 writes the outputs
  if (ranks.rank != 0) return kExitOk;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  write_runs_csv(output->path() / "runs.csv", spec, points, results);
  io::write_json_file((output->path() / "summary.json").string(),
                      summary_json(spec, points, results, false));
  nlohmann::json timing = summary_json(spec, points, results, true);
  timing["threads"] = threads;
  timing["ranks"] = ranks.size;
  timing["wall_seconds"] = seconds;
  io::write_json_file((output->path() / "timing.json").string(), timing);
  output->commit();
  std::fprintf(stderr, "copterhealth campaign: %zu flights in %.1f s -> %s\n", total, seconds, options.out.c_str());
  return kExitOk;
}

}  // namespace

void add_campaign_command(CLI::App& app, Action& action) {
  auto options = std::make_shared<CampaignOptions>();
  CLI::App* command = app.add_subcommand("campaign", "Monte Carlo campaign: many seeded flights, sweeps, aggregates");
  command->add_option("--runs", options->runs, "Flights per sweep point and estimator (1 to 10^7)")
      ->check(integer_in(1, 10'000'000))
      ->capture_default_str();
  command->add_option("--threads", options->threads, "Worker threads (0: all cores; at most 1024)")
      ->check(integer_in(0, 1024))
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Campaign seed; run i uses a seed derived from it and i")
      ->check(non_negative_integer())
      ->capture_default_str();
  command->add_option("--scenario", options->scenario, "Built-in scenario name or YAML file")->capture_default_str();
  command->add_option("--set", options->sets, "Scenario override KEY=VALUE (repeatable)");
  command->add_option("--sweep", options->sweeps, "Swept key KEY=V1,V2,... (repeatable; Cartesian product)");
  command->add_option("--estimators", options->estimators, "Estimators to fly")
      ->delimiter(',')
      ->transform(estimator_spelling())
      ->capture_default_str();
  command->add_option("--out", options->out, "Output directory")->capture_default_str();
  command->callback([&action, options] { action = [options] { return campaign(*options); }; });
}

}  // namespace copterhealth::cli
