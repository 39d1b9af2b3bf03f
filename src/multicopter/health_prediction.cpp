#include "copterhealth/multicopter/health_prediction.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "copterhealth/core/random.hpp"
#include "copterhealth/multicopter/controller.hpp"
#include "copterhealth/multicopter/dynamics.hpp"

namespace copterhealth::multicopter {
namespace {

/// A square root L of a covariance, L L^T = P: Cholesky, or the eigen decomposition (negative
/// eigenvalues of rounding set to zero) for a semi-definite P.
StateJacobian square_root(const StateCovariance& P) {
  const Eigen::LLT<StateCovariance> llt(P);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  const Eigen::SelfAdjointEigenSolver<StateCovariance> eigen(P);
  return eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

/// The gain K = P- C_U^T (C_U P- C_U^T + R_U)^-1 on the rows U with a finite variance (C = I), zero
/// on the others: columns of rows outside U are zero.
StateJacobian fixed_gain(const StateCovariance& predicted, const Vector<kStateDim>& row_variance) {
  StateCovariance S = predicted;
  StateJacobian PC = predicted;
  for (int i = 0; i < kStateDim; ++i) {
    if (std::isfinite(row_variance[i])) {
      S(i, i) += row_variance[i];
    } else {
      S.row(i).setZero();
      S.col(i).setZero();
      S(i, i) = 1.0;
      PC.col(i).setZero();
    }
  }
  // K S = PC, S symmetric: K = (S^-1 PC^T)^T.
  return S.ldlt().solve(PC.transpose()).transpose();
}

}  // namespace

HealthPredictor::HealthPredictor(const Scenario& scenario)
    : scenario_(scenario),
      process_variance_(scenario.process_std.variances()),
      horizon_steps_(scenario.health.forecast.horizon_steps(scenario.T)),
      interval_steps_(scenario.health.forecast.interval_steps(scenario.T)) {}

bool HealthPredictor::due(long k) const { return !horizon_steps_.empty() && (k - 1) % interval_steps_ == 0; }

health::Forecast HealthPredictor::predict(long k, const ModeEstimates& estimate, const Measurement& latest,
                                          std::uint64_t seed, const MissionPoint* hold) const {
  return first_exits(k, estimate, latest, seed, horizon_steps_, /*from_now=*/false, hold);
}

double HealthPredictor::predict_window(long k, long steps, const ModeEstimates& estimate, const Measurement& latest,
                                       std::uint64_t seed, const MissionPoint* hold) const {
  if (steps < 1) throw std::invalid_argument("predict_window: a window has at least one step");
  // Steps k..k+steps-1: the trajectory's start and steps - 1 steps after it.
  const std::vector<long> horizon = {steps - 1};
  return first_exits(k, estimate, latest, seed, horizon, /*from_now=*/true, hold).H[0];
}

health::Forecast HealthPredictor::first_exits(long k, const ModeEstimates& estimate, const Measurement& latest,
                                              std::uint64_t seed, const std::vector<long>& horizon_steps,
                                              bool from_now, const MissionPoint* hold) const {
  const health::HealthSet& set = scenario_.health.set;
  const long steps = horizon_steps.back();
  // The setpoint the controller flies to at step k + i + 1 and the centre of the health set at k + i.
  std::vector<const MissionPoint*> mission(static_cast<std::size_t>(steps) + 1);
  for (long i = 0; i <= steps; ++i) mission[i] = hold ? hold : &scenario_.mission_at(scenario_.time_of_step(k + i));
  const Setpoint now{mission[0]->position, mission[0]->psi};
  const Input u_now = control(scenario_.vehicle, scenario_.controller, estimate.fused, now);

  std::array<double, ModeEstimates::kMaxModes> weights{};
  for (int j = 0; j < estimate.count; ++j) weights[j] = estimate.modes[j].weight;
  const std::vector<int> particles =
      health::allocate_particles({weights.data(), static_cast<std::size_t>(estimate.count)},
                                 scenario_.health.forecast.particles);
  const Vector<kStateDim> process_std = process_variance_.cwiseSqrt();
  health::FirstPassageCount count(horizon_steps);
  Random random(seed);
  for (int j = 0; j < estimate.count; ++j) {
    if (particles[j] == 0) continue;
    const ModeEstimate& mode = estimate.modes[j];
    Vector<kStateDim> row_variance = mode.row_variance;
    for (int i = 0; i < kStateDim; ++i)
      if (!std::isfinite(latest[i])) row_variance[i] = std::numeric_limits<double>::infinity();
    const StateJacobian A = euler_step_jacobian(scenario_.vehicle, scenario_.T, mode.mean, u_now);
    const StateJacobian K =
        fixed_gain(A * mode.covariance * A.transpose() + StateCovariance(process_variance_.asDiagonal()), row_variance);
    const Vector<kStateDim> reading_std = row_variance.unaryExpr([](double v) { return std::isfinite(v) ? std::sqrt(v) : 0.0; });
    const StateJacobian L = square_root(mode.covariance);
    count.begin(mode.weight);
    for (int p = 0; p < particles[j]; ++p) {
      State z;
      for (int i = 0; i < kStateDim; ++i) z[i] = random.normal();
      State x = mode.mean + L * z;
      State x_hat = estimate.fused;
      long exit = from_now && !set.contains(position(x), mission[0]->position) ? 0 : health::FirstPassageCount::kNever;
      for (long i = 1; i <= steps && exit == health::FirstPassageCount::kNever; ++i) {
        const MissionPoint& target = *mission[i - 1];
        const Input u = control(scenario_.vehicle, scenario_.controller, x_hat, {target.position, target.psi});
        for (int r = 0; r < kStateDim; ++r) z[r] = random.normal();
        x = euler_step(scenario_.vehicle, scenario_.T, x, u) + process_std.cwiseProduct(z);
        const State predicted = euler_step(scenario_.vehicle, scenario_.T, x_hat, u);
        State residual = State::Zero();
        for (int r = 0; r < kStateDim; ++r)
          if (std::isfinite(row_variance[r])) residual[r] = x[r] + reading_std[r] * random.normal() - predicted[r];
        for (int r = kAttitudeBlock; r < kAttitudeBlock + 3; ++r)
          residual[r] = std::remainder(residual[r], 2.0 * std::numbers::pi);
        x_hat = predicted + K * residual;
        if (!set.contains(position(x), mission[i]->position)) exit = i;
      }
      count.add(exit);
    }
  }
  return count.finish();
}

}  // namespace copterhealth::multicopter
