// The structure-exploiting paths of the generic filter give the general path's numbers:
//  - ekf_predict's sparse product (A P A^T skipping A's exact zeros) is the dense product bit for
//    bit on the multicopter Jacobian and falls back to it for a dense A;
//  - ekf_update's sequential scalar updates (Observation::identity_H, diagonal_R) give the batch
//    masked update's posterior and likelihood (the batch path is checked against a textbook
//    Kalman filter in tests/hybrid/ekf_test.cpp), for every mode of the stuck-aware SHS model,
//    every policy, with missing readings, wrapped angles and stuck rows;
//  - the health degree's tolerance shortcut (mixture_probability with a tolerance) stays within
//    its tolerance of the full computation on random mixtures.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "copterhealth/core/random.hpp"
#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/hybrid/ekf.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/shs_model.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::multicopter {
namespace {

/// The same model with the structure flags set (Structured: the filter's sequential update) or
/// cleared (its general path). The SHS model itself leaves identity_H off for now (shs_model.cpp).
template <bool Structured>
class WithStructureFlags {
 public:
  static constexpr int kStateDim = StuckAwareShsModel::kStateDim;
  static constexpr int kMeasurementDim = StuckAwareShsModel::kMeasurementDim;
  static constexpr int kModeCount = StuckAwareShsModel::kModeCount;
  using State = StuckAwareShsModel::State;
  using Input = StuckAwareShsModel::Input;
  using Measurement = StuckAwareShsModel::Measurement;

  explicit WithStructureFlags(const StuckAwareShsModel& model) : model_(model) {
    for (int j = 0; j < kModeCount; ++j) {
      observations_[j] = model.observation(j);
      EXPECT_TRUE(observations_[j].H.isIdentity(0.0));  // SI units: H = I exactly
      observations_[j].identity_H = observations_[j].diagonal_R = Structured;
    }
  }
  int state_dim() const { return kStateDim; }
  int measurement_dim() const { return kMeasurementDim; }
  int mode_count() const { return kModeCount; }
  State transition(int mode, const State& x, const Input& u) const { return model_.transition(mode, x, u); }
  StateJacobian transition_jacobian(int mode, const State& x, const Input& u) const {
    return model_.transition_jacobian(mode, x, u);
  }
  const StateCovariance& process_noise(int mode) const { return model_.process_noise(mode); }
  const hybrid::Observation<kStateDim, kMeasurementDim>& observation(int mode) const { return observations_[mode]; }

 private:
  StuckAwareShsModel model_;
  std::array<hybrid::Observation<kStateDim, kMeasurementDim>, kModeCount> observations_;
};
using WithStructure = WithStructureFlags<true>;
using WithoutStructure = WithStructureFlags<false>;
static_assert(hybrid::HybridModel<WithStructure>);
static_assert(hybrid::HybridModel<WithoutStructure>);

/// A covariance like the filter's: diagonal of the right sizes plus random correlations.
StateCovariance random_covariance(Random& random) {
  Matrix<12, 12> G;
  for (int a = 0; a < 12; ++a)
    for (int b = 0; b < 12; ++b) G(a, b) = random.normal();
  Vector<12> scale;
  scale << 0.03, 0.03, 0.03, 0.05, 0.05, 0.05, 0.01, 0.01, 0.01, 0.02, 0.02, 0.02;
  const StateCovariance C = scale.asDiagonal() * (G * G.transpose() / 12.0 + Matrix<12, 12>::Identity()) *
                            scale.asDiagonal();
  return 0.5 * (C + C.transpose());
}

State hover_state(Random& random) {
  State x;
  x << 0.05, -0.03, -5.0, 0.01, -0.02, 0.005, 0.004, -0.003, 3.1, 0.01, -0.01, 0.003;
  for (int i = 0; i < 12; ++i) x[i] += 0.01 * random.normal();
  return x;
}

TEST(FilterStructure, SparsePredictIsTheDenseProductBitForBit) {
  static_assert(hybrid::HasJacobianPattern<ShsModel>);
  const Scenario scenario = io::load_scenario("paper");
  const ShsModel model(scenario);
  Random random(11);
  for (int trial = 0; trial < 50; ++trial) {
    State x = hover_state(random);
    const Input u{scenario.vehicle.mass * scenario.vehicle.g * (1.0 + 0.1 * random.normal()), 1e-3 * random.normal(),
                  1e-3 * random.normal(), 1e-3 * random.normal()};
    StateCovariance P = random_covariance(random);
    const StateJacobian A = model.transition_jacobian(0, x, u);
    const StateCovariance dense =
        hybrid::detail::product(hybrid::detail::product(A, P), A.transpose()) + model.process_noise(0);
    // The run-time search of A's zeros, and the EKF's prediction, which takes the model's
    // Jacobian pattern (hybrid::HasJacobianPattern) instead.
    StateCovariance searched = P;
    ASSERT_TRUE(hybrid::detail::sparse_propagate(A, searched));
    searched += model.process_noise(0);
    hybrid::ekf_predict(model, 0, u, x, P);
    // The lower triangle is the dense product's, the upper one its mirror (the dense product is
    // symmetric only to rounding).
    for (int a = 0; a < 12; ++a)
      for (int b = 0; b <= a; ++b) {
        ASSERT_EQ(P(a, b), dense(a, b)) << trial << " " << a << " " << b;
        ASSERT_EQ(P(b, a), P(a, b)) << trial << " " << a << " " << b;
        ASSERT_EQ(searched(a, b), dense(a, b)) << trial << " " << a << " " << b;
        ASSERT_EQ(searched(b, a), searched(a, b)) << trial << " " << a << " " << b;
      }
  }
  // A dense matrix is refused (the caller then takes the dense product).
  Matrix<12, 12> dense_matrix;
  for (int a = 0; a < 12; ++a)
    for (int b = 0; b < 12; ++b) dense_matrix(a, b) = 1.0 + random.normal();
  StateCovariance P = random_covariance(random);
  const StateCovariance before = P;
  EXPECT_FALSE(hybrid::detail::sparse_propagate(dense_matrix, P));
  EXPECT_EQ(P, before);
}

TEST(FilterStructure, SequentialUpdateMatchesTheBatchUpdate) {
  const Scenario scenario = io::load_scenario("paper");
  const WithStructure model{StuckAwareShsModel(scenario)};
  const WithoutStructure general{StuckAwareShsModel(scenario)};
  Random random(12);
  const Vector<12> nominal = scenario.measurement_std.variances();
  int compared = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const State x0 = hover_state(random);
    const StateCovariance P0 = random_covariance(random);
    Measurement y = x0 + random.normal<12>(nominal);
    y[kPsi] += 2.0 * std::numbers::pi * (trial % 3 - 1);  // angle wrapping: +-2 pi or none
    if (trial % 4 == 1) y[kPz] = std::numeric_limits<double>::quiet_NaN();  // no baro reading
    if (trial % 5 == 2) y[kPx] = y[kPy] = std::numeric_limits<double>::quiet_NaN();
    if (trial % 7 == 3) y[kPx] += 1.5;  // a GPS jump
    const Measurement previous = y + random.normal<12>(0.01 * nominal);
    for (int mode = 0; mode < StuckAwareShsModel::kModeCount; ++mode)
      for (const auto policy : {hybrid::ObservationPolicy::drop, hybrid::ObservationPolicy::inflate,
                                hybrid::ObservationPolicy::discard}) {
        State x_fast = x0, x_general = x0;
        StateCovariance P_fast = P0, P_general = P0;
        const auto fast = hybrid::ekf_update(model, mode, policy, y, x_fast, P_fast, &previous);
        const auto reference = hybrid::ekf_update(general, mode, policy, y, x_general, P_general, &previous);
        ASSERT_EQ(fast.status, hybrid::FilterStatus::ok);
        ASSERT_EQ(reference.status, hybrid::FilterStatus::ok);
        EXPECT_EQ(fast.update_rows, reference.update_rows);
        EXPECT_EQ(fast.likelihood_rows, reference.likelihood_rows);
        EXPECT_NEAR(fast.innovation_square, reference.innovation_square, 1e-10 * (1.0 + reference.innovation_square));
        EXPECT_NEAR(fast.log_likelihood, reference.log_likelihood, 1e-10 * (1.0 + std::abs(reference.log_likelihood)))
            << "mode " << mode << " policy " << hybrid::to_string(policy);
        EXPECT_LE((x_fast - x_general).cwiseAbs().maxCoeff(), 1e-13 * (1.0 + x_general.cwiseAbs().maxCoeff()));
        EXPECT_LE((P_fast - P_general).cwiseAbs().maxCoeff(), 1e-12 * P_general.cwiseAbs().maxCoeff());
        EXPECT_EQ(P_fast, P_fast.transpose());  // exactly symmetric
        ++compared;
      }
  }
  EXPECT_EQ(compared, 40 * 7 * 3);
}

TEST(FilterStructure, SequentialUpdateReportsFailureAndKeepsThePrediction) {
  const Scenario scenario = io::load_scenario("paper");
  const WithStructure model{StuckAwareShsModel(scenario)};
  Random random(13);
  const State x0 = hover_state(random);
  StateCovariance P0 = random_covariance(random);
  P0(3, 3) = -1.0;  // S = P + R has a negative pivot on row 3
  State x = x0;
  StateCovariance P = P0;
  const Measurement y = x0;
  const auto report = hybrid::ekf_update(model, 0, hybrid::ObservationPolicy::drop, y, x, P);
  EXPECT_EQ(report.status, hybrid::FilterStatus::not_positive_definite);
  EXPECT_EQ(x, x0);
  EXPECT_EQ(P, P0);
  EXPECT_EQ(report.log_likelihood, -std::numeric_limits<double>::infinity());
}

TEST(FilterStructure, MixtureToleranceShortcutStaysWithinItsTolerance) {
  // Random mixtures from concentrated to wide, means inside and outside the ball, equal and
  // unequal weights: the shortcut and the full computation agree to the tolerance, and the
  // shortcut is really taken (else this test would show nothing). (The golden test covers the mixtures of a real flight.)
  Random random(14);
  int shortcut_taken = 0, computed = 0;
  double worst = 0.0;
  const Vector3 center(0.0, 0.0, -5.0);
  for (int trial = 0; trial < 250; ++trial) {
    std::array<health::MixtureComponent, 4> components;
    for (auto& c : components) {
      const double spread = std::pow(10.0, -4.0 + 3.0 * random.uniform());  // variance scale 1e-4 .. 1e-1 m^2
      Matrix3 G;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) G(a, b) = random.normal();
      c.cov = spread * (G * G.transpose() / 3.0 + 0.05 * Matrix3::Identity());
      c.mean = center + 0.3 * std::pow(10.0, random.uniform() - 0.5) * random.normal<3>(Vector3::Ones());
      c.weight = 0.25;
    }
    // Half the trials with unequal weights down to 1e-8 (normalised): the light components get
    // a larger share of the error budget, the sum must still meet the tolerance.
    if (trial % 2 == 1) {
      double sum = 0.0;
      for (auto& c : components) sum += (c.weight = std::pow(10.0, -8.0 * random.uniform()));
      for (auto& c : components) c.weight /= sum;
    }
    const double exact = health::mixture_probability(health::Region::ball, components, center, 0.3);
    const double fast =
        health::mixture_probability(health::Region::ball, components, center, 0.3, health::kFlightHealthTolerance);
    worst = std::max(worst, std::abs(fast - exact));
    for (const auto& c : components) {
      const std::array one{health::MixtureComponent{1.0, c.mean, c.cov}};
      const double alone =
          health::mixture_probability(health::Region::ball, one, center, 0.3, health::kFlightHealthTolerance);
      const double full = health::ball_probability(c.mean, c.cov, center, 0.3);
      EXPECT_LE(std::abs(alone - full), health::kFlightHealthTolerance + 4e-16) << full;
      // Settled by the tolerance bound (not by the full computation's own rounding to 0 or 1).
      if ((alone == 0.0 || alone == 1.0) && full != alone) ++shortcut_taken;
      if (alone != 0.0 && alone != 1.0) ++computed;
    }
  }
  EXPECT_LE(worst, health::kFlightHealthTolerance + 1e-15);
  EXPECT_GT(shortcut_taken, 50);  // the shortcut is exercised ...
  EXPECT_GT(computed, 50);        // ... and so is the full computation
  EXPECT_THROW(health::mixture_probability(health::Region::ball, std::array<health::MixtureComponent, 0>{},
                                           Vector3::Zero(), 0.3, 1.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace copterhealth::multicopter

namespace copterhealth::multicopter {
namespace {

TEST(FilterStructure, ImmOverTheFirstSecondsAgreesWithTheGeneralPath) {
  // The 7-mode modified and classic IMM on the measurements of the seed-1 paper flight's first
  // 20 s (open loop: both filters see the same inputs), with and without the structure flags.
  Scenario scenario = io::load_scenario("paper");
  scenario.duration = 20.0;
  std::vector<Input> u;
  std::vector<Measurement> y;
  IdealObserver ideal;
  simulate(scenario, 1, ideal, [&](const StepRecord& step, const Observer&) {
    u.push_back(step.u);
    y.push_back(step.y);
  });
  const WithStructure model{StuckAwareShsModel(scenario)};
  const WithoutStructure general{StuckAwareShsModel(scenario)};
  const StateCovariance P0 = scenario.measurement_std.variances().asDiagonal();
  const auto pi = StuckAwareShsModel::transition_matrix(scenario.estimator, scenario.T);
  const auto mu0 = StuckAwareShsModel::initial_probabilities(scenario.estimator, scenario.T);
  for (const auto& options : {classic_imm_options(scenario), modified_imm_options(scenario)}) {
    hybrid::Imm<WithStructure> fast(model, options, pi, mu0, scenario.initial_state, P0);
    hybrid::Imm<WithoutStructure> reference(general, options, pi, mu0, scenario.initial_state, P0);
    double worst_mean = 0.0, worst_probability = 0.0;
    std::size_t worst_step = 0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      fast.step(u[k], y[k]);
      reference.step(u[k], y[k]);
      const double mean = (fast.mean() - reference.mean()).cwiseAbs().maxCoeff();
      if (mean > worst_mean) worst_step = k;
      worst_mean = std::max(worst_mean, mean);
      worst_probability =
          std::max(worst_probability, (fast.mode_probabilities() - reference.mode_probabilities()).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst_mean, 1e-9) << "step " << worst_step;
    EXPECT_LT(worst_probability, 1e-9);
    std::printf("IMM open loop, 20 s: worst |mean difference| %.3g (step %zu), worst |probability difference| %.3g\n",
                worst_mean, worst_step, worst_probability);
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
