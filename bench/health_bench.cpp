// One instantaneous health degree (eq. 13) for one Gaussian, with a filter-like position
// covariance: the cost the estimators pay per mode and control step. Report the median:
//   copterhealth_bench --benchmark_filter=HealthDegree --benchmark_repetitions=10 \
//                      --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "copterhealth/health/region_probability.hpp"

namespace {

using copterhealth::Matrix3;
using copterhealth::Vector3;

// diag(2e-3, 2.5e-3, 1e-3) m^2 with small correlations, mean 5 cm off the mission point,
// eps = 0.3 m (the paper's case study).
Matrix3 filter_covariance() {
  Matrix3 cov;
  cov << 2e-3, 1e-4, -5e-5, 1e-4, 2.5e-3, 2e-4, -5e-5, 2e-4, 1e-3;
  return cov;
}

void BM_HealthDegreeBall(benchmark::State& state) {
  const Matrix3 cov = filter_covariance();
  const Vector3 mean(0.04, -0.02, 0.02), center = Vector3::Zero();
  for (auto _ : state) benchmark::DoNotOptimize(copterhealth::health::ball_probability(mean, cov, center, 0.3));
}
BENCHMARK(BM_HealthDegreeBall);

void BM_HealthDegreeBox(benchmark::State& state) {
  const Matrix3 cov = filter_covariance();
  const Vector3 mean(0.04, -0.02, 0.02), center = Vector3::Zero();
  for (auto _ : state) benchmark::DoNotOptimize(copterhealth::health::box_probability(mean, cov, center, 0.3));
}
BENCHMARK(BM_HealthDegreeBox)->Unit(benchmark::kMicrosecond);

}  // namespace
