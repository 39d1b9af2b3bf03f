// The cost of one cycle of the paper's estimators on the multicopter SHS model (4 modes,
// 12 states, 12 measurements), at realistic states: the first 20 s of the paper scenario are
// recorded once, and the cycles replay them (GPS big noise from 6 s on, so the modes disagree).
#include <benchmark/benchmark.h>

#include <vector>

#include "copterhealth/evaluation/flight_evaluation.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace {

using namespace copterhealth;
using namespace copterhealth::multicopter;

struct Recorded {
  Scenario scenario;
  std::vector<Input> u;
  std::vector<Measurement> y;
  State x0;
};

const Recorded& recorded() {
  static const Recorded data = [] {
    Recorded r{io::load_scenario("paper"), {}, {}, State::Zero()};
    r.scenario.duration = 20.0;
    IdealObserver observer;
    simulate(r.scenario, 7, observer, [&](const StepRecord& step, const Observer&) {
      r.u.push_back(step.u);
      r.y.push_back(step.y);
    });
    r.x0 = r.scenario.initial_state;
    return r;
  }();
  return data;
}

StateCovariance initial_covariance(const Scenario& scenario) {
  return scenario.measurement_std.variances().asDiagonal();
}

void BM_EkfStep(benchmark::State& loop) {
  const Recorded& r = recorded();
  hybrid::Ekf<ShsModel> ekf(ShsModel(r.scenario));
  ekf.reset(r.x0, initial_covariance(r.scenario));
  std::size_t k = 0;
  for (auto _ : loop) {
    if (k == r.u.size()) {
      k = 0;
      ekf.reset(r.x0, initial_covariance(r.scenario));
    }
    benchmark::DoNotOptimize(ekf.step(r.u[k], r.y[k]));
    ++k;
  }
}
BENCHMARK(BM_EkfStep);

/// One IMM cycle followed by the health degree of its mixture (Table 3 steps 1-6).
void imm_cycle(benchmark::State& loop, const hybrid::ImmOptions& options) {
  const Recorded& r = recorded();
  const ShsModel model(r.scenario);
  auto make = [&] {
    return hybrid::Imm<ShsModel>(model, options, r.scenario.estimator.transition,
                                 r.scenario.estimator.initial_probabilities, r.x0, initial_covariance(r.scenario));
  };
  hybrid::Imm<ShsModel> imm = make();
  const Vector3 mission_point = r.scenario.mission.front().position;
  std::size_t k = 0;
  for (auto _ : loop) {
    if (k == r.u.size()) {
      k = 0;
      imm = make();
    }
    imm.step(r.u[k], r.y[k]);
    std::array<health::MixtureComponent, kHealthStatusCount> components;
    for (int j = 0; j < kHealthStatusCount; ++j)
      components[j] = {imm.mode_probabilities()[j], position(imm.mode_mean(j)), position_covariance(imm.mode_covariance(j))};
    benchmark::DoNotOptimize(health::mixture_probability(health::Region::ball, components, mission_point, 0.3));
    ++k;
  }
}

void BM_ClassicImmCycle(benchmark::State& loop) { imm_cycle(loop, hybrid::classic_imm_options()); }
BENCHMARK(BM_ClassicImmCycle);

void BM_ModifiedImmCycle(benchmark::State& loop) { imm_cycle(loop, hybrid::modified_imm_options()); }
BENCHMARK(BM_ModifiedImmCycle);

}  // namespace
