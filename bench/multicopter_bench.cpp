// The plant model's cost: one Euler step of eq. (4) and its Jacobian, at a realistic state.
#include <benchmark/benchmark.h>

#include "copterhealth/multicopter/dynamics.hpp"

namespace {

using namespace copterhealth::multicopter;

State realistic_state() {
  State x;
  x << 0.05, -0.03, -5.02, 0.01, -0.02, 0.005, 0.004, -0.003, 0.002, 0.01, -0.01, 0.003;
  return x;
}

void BM_EulerStep(benchmark::State& loop) {
  const VehicleParameters vehicle;
  State x = realistic_state();
  const Input u{vehicle.mass * vehicle.g, 1e-3, -1e-3, 5e-4};
  for (auto _ : loop) {
    x = euler_step(vehicle, 0.01, x, u);
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_EulerStep);

void BM_EulerStepJacobian(benchmark::State& loop) {
  const VehicleParameters vehicle;
  const State x = realistic_state();
  const Input u{vehicle.mass * vehicle.g, 1e-3, -1e-3, 5e-4};
  for (auto _ : loop) {
    StateJacobian A = euler_step_jacobian(vehicle, 0.01, x, u);
    benchmark::DoNotOptimize(A);
  }
}
BENCHMARK(BM_EulerStepJacobian);

}  // namespace
