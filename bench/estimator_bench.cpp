// The cost of the paper's estimators on the multicopter SHS model (12 states, 12 measurements),
// at realistic states: the whole 160 s paper scenario (seed 1) is flown once with the modified
// IMM in the loop and its inputs and measurements recorded; the cycles below replay them in
// order (every anomaly of Table 5 is in there), restarting the filter at the end.
//
//   BM_EkfStep               the single-mode EKF (the SCS baseline), one step
//   BM_ClassicImmCycle       Table 2 on the paper's 4 modes (ShsModel) + the health degree H(k)
//   BM_ModifiedImmCycle      Table 3 on the paper's 4 modes (ShsModel) + H(k): the 5 µs target
//   BM_StuckAwareImmCycle    Table 3 on the 7 modes of the stuck branch (the scenario default) + H(k)
//   BM_MixtureHealthDegree   H(k) alone for the 4-mode modified IMM's mixtures
//   BM_PaperScenario/<name>  the whole case study (simulation, estimator, evaluation) for one
//                            estimator, as `copterhealth run` flies it without predictions
//                            (health.horizons: []); .../modified_imm_predicting with them
//   BM_HealthPrediction/<at> one prediction of H_N (docs/health-prediction.md)
// The estimator settings are the paper scenario's (policy discard, mixed-no-spread covariance,
// relabelling of Pi); stuck_branch is switched off for the 4-mode benchmarks only. Targets and
// timings: docs/performance.md.
#include <benchmark/benchmark.h>

#include <array>
#include <span>
#include <vector>

#include "copterhealth/evaluation/case_study.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/health_prediction.hpp"
#include "paper_flight.hpp"

namespace {

using namespace copterhealth;
using namespace copterhealth::multicopter;

const bench::PaperFlight& recorded() {
  static const bench::PaperFlight flight = bench::record_flight(io::load_scenario("paper"), "modified_imm");
  return flight;
}

void BM_EkfStep(benchmark::State& loop) {
  const bench::PaperFlight& r = recorded();
  hybrid::Ekf<ShsModel> ekf(ShsModel(r.scenario));
  ekf.reset(r.scenario.initial_state, bench::initial_covariance(r.scenario));
  std::size_t k = 0;
  for (auto _ : loop) {
    if (k == r.u.size()) {
      k = 0;
      ekf.reset(r.scenario.initial_state, bench::initial_covariance(r.scenario));
    }
    benchmark::DoNotOptimize(ekf.step(r.u[k], r.y[k]));
    ++k;
  }
}
BENCHMARK(BM_EkfStep);

/// One IMM cycle followed by the health degree of its mixture (Table 3 steps 1-6).
template <class Model>
void imm_cycle(benchmark::State& loop, const hybrid::ImmOptions& options, bool with_health) {
  const bench::PaperFlight& r = recorded();
  hybrid::Imm<Model> imm = bench::make_imm<Model>(r.scenario, options);
  std::size_t k = 0;
  for (auto _ : loop) {
    if (k == r.u.size()) {
      k = 0;
      imm = bench::make_imm<Model>(r.scenario, options);
    }
    imm.step(r.u[k], r.y[k]);
    if (with_health) benchmark::DoNotOptimize(bench::health_degree(bench::position_mixture(imm), r, k));
    benchmark::DoNotOptimize(imm.mean());
    ++k;
  }
}

void BM_ClassicImmCycle(benchmark::State& loop) {
  imm_cycle<ShsModel>(loop, classic_imm_options(recorded().scenario), true);
}
BENCHMARK(BM_ClassicImmCycle);

void BM_ModifiedImmCycle(benchmark::State& loop) {
  imm_cycle<ShsModel>(loop, modified_imm_options(recorded().scenario), true);
}
BENCHMARK(BM_ModifiedImmCycle);

/// The same cycle without H(k): the filter's share of BM_ModifiedImmCycle.
void BM_ModifiedImmCycleWithoutHealth(benchmark::State& loop) {
  imm_cycle<ShsModel>(loop, modified_imm_options(recorded().scenario), false);
}
BENCHMARK(BM_ModifiedImmCycleWithoutHealth);

void BM_StuckAwareImmCycle(benchmark::State& loop) {
  imm_cycle<StuckAwareShsModel>(loop, modified_imm_options(recorded().scenario), true);
}
BENCHMARK(BM_StuckAwareImmCycle);

/// H(k) alone, for the mixtures the 4-mode modified IMM produces along the flight (computed
/// once, outside the timing).
void BM_MixtureHealthDegree(benchmark::State& loop) {
  const bench::PaperFlight& r = recorded();
  hybrid::Imm<ShsModel> imm = bench::make_imm<ShsModel>(r.scenario, modified_imm_options(r.scenario));
  std::vector<std::array<health::MixtureComponent, ShsModel::kModeCount>> mixtures;
  for (std::size_t k = 0; k < r.u.size(); ++k) {
    imm.step(r.u[k], r.y[k]);
    mixtures.push_back(bench::position_mixture(imm));
  }
  std::size_t k = 0;
  for (auto _ : loop) {
    benchmark::DoNotOptimize(bench::health_degree(mixtures[k], r, k));
    k = (k + 1) % mixtures.size();
  }
}
BENCHMARK(BM_MixtureHealthDegree);

/// The whole case study for one estimator: 16 000 steps of simulation, estimator, health
/// degree and metrics (what `copterhealth run` does per estimator, without writing files).
void BM_PaperScenario(benchmark::State& loop, const char* estimator, bool stuck_branch, bool predicting = false) {
  Scenario scenario = io::load_scenario("paper");
  scenario.estimator.stuck_branch = stuck_branch;
  if (!predicting) scenario.health.forecast.horizons.clear();
  for (auto _ : loop) {
    const auto flight = evaluation::fly_and_evaluate(scenario, 1, estimator);
    benchmark::DoNotOptimize(flight.metrics->brier);
  }
}
BENCHMARK_CAPTURE(BM_PaperScenario, ekf, "ekf", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperScenario, classic_imm, "classic_imm", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperScenario, modified_imm, "modified_imm", true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperScenario, modified_imm_4modes, "modified_imm", false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperScenario, modified_imm_predicting, "modified_imm", true, true)->Unit(benchmark::kMillisecond);

/// One prediction of H_N (the default 64 trajectories over 1 and 5 s) from the stuck-aware
/// modified IMM's estimate after step k of the recorded flight: k = 2500 (healthy hover) and
/// k = 15000 (the GPS lost since 130 s, dead-reckoned).
void BM_HealthPrediction(benchmark::State& loop, long k) {
  const bench::PaperFlight& r = recorded();
  ImmObserver<StuckAwareShsModel> observer(r.scenario, modified_imm_options(r.scenario), "modified_imm");
  observer.reset(r.scenario.initial_state, bench::initial_covariance(r.scenario));
  const State unused_truth = State::Zero();
  for (long i = 0; i < k; ++i) observer.step({r.u[i], r.y[i], unused_truth});
  ModeEstimates modes;
  observer.mode_estimates(modes);
  const HealthPredictor predictor(r.scenario);
  std::uint64_t seed = 0;
  for (auto _ : loop) benchmark::DoNotOptimize(predictor.predict(k, modes, r.y[k - 1], ++seed));
}
BENCHMARK_CAPTURE(BM_HealthPrediction, healthy, 2500L)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_HealthPrediction, gps_lost, 15000L)->Unit(benchmark::kMillisecond);

}  // namespace
