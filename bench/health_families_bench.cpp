// The health degree's worst case: families of adversarial mixtures, each timed member by
// member in one benchmark, with the median and the largest member cost as counters, beside the
// hover mixtures of the case study (BM_MixtureHealthDegree). Run them together:
//   copterhealth_bench --benchmark_filter='BM_HealthFamily|BM_MixtureHealthDegree'
// The calls are the flights' own (mixture_probability at kFlightHealthTolerance), and for the ball
// also at full accuracy (tolerance 0, the health-degree verb's), the "ball_full" variants.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "copterhealth/core/random.hpp"
#include "copterhealth/health/region_probability.hpp"

namespace {

using copterhealth::Matrix3;
using copterhealth::Vector3;
using namespace copterhealth::health;

using Mixture = std::vector<MixtureComponent>;

/// A covariance with the given standard deviations along a fixed, tilted set of axes (no
/// axis of it along x, y or z).
Matrix3 covariance(double s1, double s2, double s3) {
  const Matrix3 R = (Eigen::AngleAxisd(0.7, Vector3::UnitZ()) * Eigen::AngleAxisd(0.4, Vector3::UnitY()) *
                     Eigen::AngleAxisd(0.3, Vector3::UnitX()))
                        .toRotationMatrix();
  return R * Vector3(s1 * s1, s2 * s2, s3 * s3).asDiagonal() * R.transpose();
}

Mixture single(const Vector3& mean, const Matrix3& cov) { return {{1.0, mean, cov}}; }

constexpr double kEps = 2.0;  // the real-flight health set [m]

/// Anisotropy: condition numbers 1 .. 1e12 of the covariance (std ratios 1 .. 1e6), the largest
/// std eps / 2, the mean at 0, eps / 2 and eps.
std::vector<Mixture> anisotropy() {
  std::vector<Mixture> out;
  for (double ratio = 1.0; ratio <= 1e6; ratio *= 10.0)
    for (double offset : {0.0, 0.5, 1.0})
      out.push_back(single(Vector3(offset * kEps, 0.0, 0.0), covariance(kEps / 2, kEps / 2 / std::sqrt(ratio), kEps / 2 / ratio)));
  return out;
}

/// Non-centrality: the mean 0 .. 1e6 standard deviations from the centre (std eps / 4, mildly
/// anisotropic).
std::vector<Mixture> non_centrality() {
  std::vector<Mixture> out;
  const double s = kEps / 4;
  for (double d : {0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 1e3, 1e4, 1e5, 1e6})
    out.push_back(single(Vector3(0.6, 0.64, 0.48) * d * s, covariance(s, 0.7 * s, 0.4 * s)));  // a unit vector
  return out;
}

/// Spread against eps: std / eps from 1e-4 to 1e4, the mean at eps / 2 (inside) and 1.5 eps.
std::vector<Mixture> spread() {
  std::vector<Mixture> out;
  for (double r = 1e-4; r <= 1e4 * 1.0001; r *= 10.0)
    for (double offset : {0.5, 1.5})
      out.push_back(single(Vector3(0.0, offset * kEps, 0.0), covariance(r * kEps, 0.6 * r * kEps, 0.3 * r * kEps)));
  return out;
}

/// The boundary: the mean on the sphere or 1e-3 eps either side of it, tiny spreads (1e-4 ..
/// 1e-2 eps), isotropic and flat (1e-3).
std::vector<Mixture> boundary() {
  std::vector<Mixture> out;
  for (double side : {-1e-3, 0.0, 1e-3})
    for (double s : {1e-4, 1e-3, 1e-2})
      for (double flat : {1.0, 1e-3})
        out.push_back(single(Vector3(1.0, 2.0, 2.0) / 3.0 * kEps * (1.0 + side), covariance(s * kEps, s * kEps, flat * s * kEps)));
  return out;
}

/// 1 .. 7 components that disagree, of the shapes a GPS fault gives: horizontal spreads of
/// metres, vertical of decimetres, means metres apart (some outside eps).
std::vector<Mixture> components() {
  std::vector<Mixture> out;
  const Vector3 means[] = {{0.3, -0.2, 0.1}, {2.5, 1.0, -0.3}, {-1.8, 0.4, 0.2}, {0.9, -2.6, 0.0},
                           {4.0, 3.0, 0.5}, {-0.5, 1.7, -0.4}, {1.2, 0.8, 1.9}};
  const Matrix3 covs[] = {covariance(1.5, 1.2, 0.2), covariance(3.0, 2.0, 0.3), covariance(0.8, 0.8, 0.1),
                          covariance(5.0, 1.0, 0.4), covariance(2.0, 2.0, 0.05), covariance(0.3, 0.2, 0.02),
                          covariance(1.0, 0.5, 0.5)};
  for (int n = 1; n <= 7; ++n) {
    Mixture m;
    for (int j = 0; j < n; ++j) m.push_back({1.0 / n, means[j], covs[j]});
    out.push_back(m);
  }
  return out;
}

/// Every member of the five families, for the median and the largest over all of them.
std::vector<Mixture> all() {
  std::vector<Mixture> out;
  for (const auto& family : {anisotropy(), non_centrality(), spread(), boundary(), components()})
    out.insert(out.end(), family.begin(), family.end());
  return out;
}

/// Times every member of a family on its own; the counters give the median and the largest
/// member's mean cost per call [µs].
void run_family(benchmark::State& loop, const std::vector<Mixture>& family, Region region, double tolerance) {
  std::vector<double> seconds(family.size(), 0.0);
  long rounds = 0;
  for (auto _ : loop) {
    for (std::size_t i = 0; i < family.size(); ++i) {
      const auto start = std::chrono::steady_clock::now();
      benchmark::DoNotOptimize(mixture_probability(region, family[i], Vector3::Zero(), kEps, tolerance));
      seconds[i] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    ++rounds;
  }
  std::vector<double> per_call(seconds.size());
  for (std::size_t i = 0; i < seconds.size(); ++i) per_call[i] = seconds[i] / static_cast<double>(rounds) * 1e6;
  std::vector<double> sorted = per_call;
  std::sort(sorted.begin(), sorted.end());
  loop.counters["median_us"] = sorted[(sorted.size() - 1) / 2];
  loop.counters["max_us"] = sorted.back();
  loop.counters["worst_member"] = static_cast<double>(std::max_element(per_call.begin(), per_call.end()) - per_call.begin());
  loop.counters["members"] = static_cast<double>(family.size());
}

/// Random single components beyond the families: a third concentrated near the boundary (largest
/// std 1e-3 to 0.5 of eps, the others down to 1e-3 of it, the mean 0.8 to 1.2 eps from the centre),
/// a third wider (largest std 0.01 to 1 of eps, the mean within 1.5 eps), a third as wide but down
/// to 1e-6 anisotropic; tilted at random. Each is timed on its own (three calls); the counters give
/// the cost's median, 99th and 99.9th percentiles and maximum per component [µs].
std::vector<Mixture> random_components(int count) {
  copterhealth::Random random(7);
  std::vector<Mixture> out;
  for (int trial = 0; trial < count; ++trial) {
    const int kind = trial % 3;
    const Matrix3 axes = (Eigen::AngleAxisd(6.0 * random.uniform(), Vector3::UnitZ()) *
                          Eigen::AngleAxisd(3.0 * random.uniform(), Vector3::UnitY()) *
                          Eigen::AngleAxisd(6.0 * random.uniform(), Vector3::UnitX()))
                             .toRotationMatrix();
    const double largest = kind == 0 ? std::pow(10.0, -3.0 + 2.7 * random.uniform()) : std::pow(10.0, -2.0 + 2.0 * random.uniform());
    Vector3 variances;
    for (int i = 0; i < 3; ++i) {
      const double ratio = std::pow(10.0, (kind == 2 ? -6.0 : -3.0) * random.uniform());
      variances[i] = largest * ratio * largest * ratio * kEps * kEps;
    }
    const Vector3 direction = Vector3(random.normal(), random.normal(), random.normal()).normalized();
    const double distance = kind == 0 ? 0.8 + 0.4 * random.uniform() : 1.5 * random.uniform();
    out.push_back(single(distance * kEps * direction, axes * variances.asDiagonal() * axes.transpose()));
  }
  return out;
}

void BM_HealthRandomComponents(benchmark::State& loop) {
  static const std::vector<Mixture> components = random_components(20000);
  std::vector<double> per_call;
  for (auto _ : loop) {
    per_call.clear();
    for (const Mixture& m : components) {
      const auto start = std::chrono::steady_clock::now();
      for (int r = 0; r < 3; ++r)
        benchmark::DoNotOptimize(mixture_probability(Region::ball, m, Vector3::Zero(), kEps, kFlightHealthTolerance));
      per_call.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / 3.0 * 1e6);
    }
  }
  std::sort(per_call.begin(), per_call.end());
  const auto at = [&](double q) { return per_call[static_cast<std::size_t>(q * static_cast<double>(per_call.size() - 1))]; };
  loop.counters["p50_us"] = at(0.5);
  loop.counters["p99_us"] = at(0.99);
  loop.counters["p999_us"] = at(0.999);
  loop.counters["max_us"] = per_call.back();
  loop.counters["members"] = static_cast<double>(per_call.size());
}
BENCHMARK(BM_HealthRandomComponents)->Unit(benchmark::kMillisecond)->Iterations(1);

#define COPTERHEALTH_FAMILY(name)                                                                        \
  void BM_HealthFamily_##name(benchmark::State& loop, Region region, double tolerance) {               \
    static const std::vector<Mixture> family = name();                                                   \
    run_family(loop, family, region, tolerance);                                                         \
  }                                                                                                      \
  BENCHMARK_CAPTURE(BM_HealthFamily_##name, ball, Region::ball, kFlightHealthTolerance)                  \
      ->Unit(benchmark::kMicrosecond);                                                                   \
  BENCHMARK_CAPTURE(BM_HealthFamily_##name, ball_full, Region::ball, 0.0)->Unit(benchmark::kMicrosecond); \
  BENCHMARK_CAPTURE(BM_HealthFamily_##name, box, Region::box, kFlightHealthTolerance)                    \
      ->Unit(benchmark::kMicrosecond);

COPTERHEALTH_FAMILY(anisotropy)
COPTERHEALTH_FAMILY(non_centrality)
COPTERHEALTH_FAMILY(spread)
COPTERHEALTH_FAMILY(boundary)
COPTERHEALTH_FAMILY(components)
COPTERHEALTH_FAMILY(all)

}  // namespace
