// The mode-matched EKF (hybrid/ekf.hpp): hand cases, the three observation policies against an
// independent textbook computation, missing readings, angle wrapping and numerical failure.
#include "copterhealth/hybrid/ekf.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/LU>

#include "copterhealth/hybrid/linear_model.hpp"
#include "hybrid/test_models.hpp"
#include "support/finite_difference.hpp"

namespace copterhealth::hybrid {
namespace {

using testing::SensorFaultModel;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

/// The textbook update on an explicit subset of rows, with an explicit inverse and determinant
/// and Table 2 step 2.7's P - K S K^T: deliberately not the masked, factored code under test.
struct TextbookUpdate {
  Eigen::VectorXd x;
  Eigen::MatrixXd P;
  double log_likelihood;
  double quadratic;  // r^T S^-1 r
};

TextbookUpdate textbook_update(const Eigen::VectorXd& x, const Eigen::MatrixXd& P, const Eigen::MatrixXd& H,
                               const Eigen::MatrixXd& R, const Eigen::VectorXd& y, const std::vector<int>& rows) {
  const auto m = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd H_used(m, H.cols()), R_used(m, m);
  Eigen::VectorXd r(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    H_used.row(a) = H.row(rows[a]);
    r[a] = y[rows[a]] - H.row(rows[a]).dot(x);
    for (Eigen::Index b = 0; b < m; ++b) R_used(a, b) = R(rows[a], rows[b]);
  }
  const Eigen::MatrixXd S = H_used * P * H_used.transpose() + R_used;
  const Eigen::MatrixXd K = P * H_used.transpose() * S.inverse();
  const double quadratic = r.dot(S.inverse() * r);
  return {x + K * r, P - K * S * K.transpose(), -0.5 * (quadratic + std::log(S.determinant()) + m * kLog2Pi),
          quadratic};
}

void expect_near_matrix(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected, double tolerance) {
  ASSERT_EQ(actual.rows(), expected.rows());
  ASSERT_EQ(actual.cols(), expected.cols());
  for (Eigen::Index i = 0; i < actual.rows(); ++i)
    for (Eigen::Index j = 0; j < actual.cols(); ++j)
      EXPECT_NEAR(actual(i, j), expected(i, j), tolerance * (1.0 + std::abs(expected(i, j))))
          << "entry (" << i << ", " << j << ")";
}

TEST(WrapToPi, MapsIntoTheHalfOpenInterval) {
  constexpr double pi = std::numbers::pi;
  EXPECT_DOUBLE_EQ(wrap_to_pi(0.3), 0.3);
  EXPECT_DOUBLE_EQ(wrap_to_pi(-0.3), -0.3);
  EXPECT_DOUBLE_EQ(wrap_to_pi(pi), pi);
  EXPECT_DOUBLE_EQ(wrap_to_pi(-pi), pi);  // -pi is not in (-pi, pi]
  EXPECT_NEAR(wrap_to_pi(2.0 * pi + 0.1), 0.1, 1e-15);
  EXPECT_NEAR(wrap_to_pi(-7.0 * pi + 0.2), -pi + 0.2, 1e-14);
}

TEST(EkfPredict, TransitionJacobianMatchesFiniteDifferences) {
  const SensorFaultModel model;
  const Vector<3> x(0.4, -1.7, 2.9);
  const auto f = [&](const Vector<3>& at) { return model.transition(0, at, {}); };
  EXPECT_TRUE(testing::jacobians_agree(model.transition_jacobian(0, x, {}), testing::numerical_jacobian(f, x)));
}

TEST(EkfPredict, PropagatesWithTheJacobianAtThePriorMean) {
  // Table 2 steps 2.1-2.2 at x0 = (1, 2, 3): f(x0) = (1 + 0.1 * 2, 2 - 0.1 * 0.05 * 8, 3 + 0.08)
  // = (1.2, 1.96, 3.08); A = [[1, 0.1, 0], [0, 1 - 3 * 0.1 * 0.05 * 4, 0], [0, 0, 1]], A(1,1) = 0.94.
  // With P0 = diag(1, 1, 1): P = A A^T + Q = [[1.01, 0.094, 0], [0.094, 0.8836, 0], [0, 0, 1]] + Q.
  const SensorFaultModel model;
  Vector<3> x(1.0, 2.0, 3.0);
  Covariance<3> P = Covariance<3>::Identity();
  ekf_predict(model, 0, {}, x, P);
  EXPECT_NEAR(x[0], 1.2, 1e-15);
  EXPECT_NEAR(x[1], 1.96, 1e-15);
  EXPECT_NEAR(x[2], 3.08, 1e-15);
  Covariance<3> expected;
  expected << 1.01, 0.094, 0, 0.094, 0.8836, 0, 0, 0, 1;
  expected += model.process_noise(0);
  expect_near_matrix(P, expected, 1e-15);
}

TEST(EkfUpdate, ScalarKalmanFilterByHand) {
  // x0 = 0, P0 = 1, F = 1, Q = 0.5, H = 1, R = 1, y = 1:
  // predict P = 1.5; S = 2.5; K = 0.6; x = 0.6; P = 1.5 - 0.6 * 2.5 * 0.6 = 0.6;
  // log L = -0.5 (1 / 2.5 + log 2.5 + log 2 pi) = -1.5770838991417502.
  const LinearJumpMarkovModel::Mode mode{Eigen::MatrixXd::Constant(1, 1, 1.0), Eigen::MatrixXd::Constant(1, 1, 1.0),
                                         Eigen::MatrixXd::Constant(1, 1, 0.5), Eigen::MatrixXd::Constant(1, 1, 1.0)};
  const LinearJumpMarkovModel model(std::vector{mode});
  Ekf<LinearJumpMarkovModel> ekf(model);
  ekf.reset(Eigen::VectorXd::Zero(1), Eigen::MatrixXd::Identity(1, 1));
  EXPECT_EQ(ekf.step({}, Eigen::VectorXd::Constant(1, 1.0)), FilterStatus::ok);
  EXPECT_NEAR(ekf.mean()[0], 0.6, 1e-15);
  EXPECT_NEAR(ekf.covariance()(0, 0), 0.6, 1e-15);
  EXPECT_NEAR(ekf.log_likelihood(), -1.5770838991417502, 1e-15);
}

/// The prior of the policy cases: correlated position and velocity, the heading apart.
struct PolicyCase {
  SensorFaultModel model;
  Vector<3> x{0.0, 0.5, 0.1};
  Covariance<3> P = (Covariance<3>() << 1.0, 0.5, 0.0, 0.5, 2.0, 0.0, 0.0, 0.0, 0.1).finished();
  // The GPS (row 0) reads 3 m while the second sensor reads 1 m: mode 1 distrusts the GPS.
  Vector<3> y{3.0, 1.0, 0.2};
};

TEST(EkfUpdate, DropRemovesSuspectRowsFromUpdateAndLikelihood) {
  // Mode 1 under drop: only rows 1 and 2 are used, R unchanged (paper eq. 9-10).
  const PolicyCase c;
  const Eigen::MatrixXd H = c.model.observation(1).H, R = c.model.observation(1).R;
  const TextbookUpdate expected = textbook_update(c.x, c.P, H, R, c.y, {1, 2});
  Vector<3> x = c.x;
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 1, ObservationPolicy::drop, c.y, x, P);
  ASSERT_EQ(report.status, FilterStatus::ok);
  EXPECT_EQ(report.update_rows, 2);
  EXPECT_EQ(report.likelihood_rows, 2);
  expect_near_matrix(x, expected.x, 1e-13);
  expect_near_matrix(P, expected.P, 1e-13);
  EXPECT_NEAR(report.log_likelihood, expected.log_likelihood, 1e-13);
  EXPECT_NEAR(report.innovation_square, expected.quadratic, 1e-13);
}

TEST(EkfUpdate, InflateKeepsSuspectRowsWithAnomalyVariance) {
  // Mode 1 under inflate: all rows, R(0,0) + V(0) = 0.01 + 4 in the update and the likelihood.
  const PolicyCase c;
  const Eigen::MatrixXd H = c.model.observation(1).H;
  Eigen::MatrixXd R = c.model.observation(1).R;
  R(0, 0) += 4.0;
  const TextbookUpdate expected = textbook_update(c.x, c.P, H, R, c.y, {0, 1, 2});
  Vector<3> x = c.x;
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 1, ObservationPolicy::inflate, c.y, x, P);
  ASSERT_EQ(report.status, FilterStatus::ok);
  EXPECT_EQ(report.update_rows, 3);
  EXPECT_EQ(report.likelihood_rows, 3);
  expect_near_matrix(x, expected.x, 1e-13);
  expect_near_matrix(P, expected.P, 1e-13);
  EXPECT_NEAR(report.log_likelihood, expected.log_likelihood, 1e-13);
  EXPECT_NEAR(report.innovation_square, expected.quadratic, 1e-12);
}

TEST(EkfUpdate, DiscardUpdatesLikeDropAndScoresLikeInflate) {
  const PolicyCase c;
  const Eigen::MatrixXd H = c.model.observation(1).H, R = c.model.observation(1).R;
  Eigen::MatrixXd R_inflated = R;
  R_inflated(0, 0) += 4.0;
  const TextbookUpdate expected_state = textbook_update(c.x, c.P, H, R, c.y, {1, 2});
  // The likelihood of all rows, residuals taken at the prior (the textbook update's score).
  const TextbookUpdate expected_score = textbook_update(c.x, c.P, H, R_inflated, c.y, {0, 1, 2});
  const double expected_log_likelihood = expected_score.log_likelihood;
  Vector<3> x = c.x;
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 1, ObservationPolicy::discard, c.y, x, P);
  ASSERT_EQ(report.status, FilterStatus::ok);
  EXPECT_EQ(report.update_rows, 2);
  EXPECT_EQ(report.likelihood_rows, 3);
  expect_near_matrix(x, expected_state.x, 1e-13);
  expect_near_matrix(P, expected_state.P, 1e-13);
  EXPECT_NEAR(report.log_likelihood, expected_log_likelihood, 1e-13);
  EXPECT_NEAR(report.innovation_square, expected_score.quadratic, 1e-12);

  // The three policies really differ on this case: the GPS reading leaks into the inflate
  // estimate only, and the likelihoods of drop (2 rows) and discard (3 rows) are not comparable.
  Vector<3> x_inflate = c.x;
  Covariance<3> P_inflate = c.P;
  ekf_update(c.model, 1, ObservationPolicy::inflate, c.y, x_inflate, P_inflate);
  EXPECT_GT(x_inflate[0], x[0] + 1e-3);
  Vector<3> x_drop = c.x;
  Covariance<3> P_drop = c.P;
  const UpdateReport drop = ekf_update(c.model, 1, ObservationPolicy::drop, c.y, x_drop, P_drop);
  EXPECT_EQ(x_drop, x);
  EXPECT_GT(std::abs(drop.log_likelihood - report.log_likelihood), 1.0);
}

TEST(EkfUpdate, DriftRowsMoveTheirBiasNotTheState) {
  // Mode 1 with the GPS row drifting: bias 0.5 and rate 0.2 with covariance [0.02 0.004; 0.004
  // 0.01], step T = 0.1, the rate walking by 0.001 a step. The state takes rows 1 and 2 only; the
  // GPS row is then scored at that posterior against the predicted bias, by hand:
  //   b = 0.5 + 0.1 0.2 = 0.52,  v = 0.02 + 2 0.1 0.004 + 0.01 0.01 = 0.0209,
  //   c = 0.004 + 0.1 0.01 = 0.005,  w = 0.01 + 0.001 = 0.011,
  //   e = y_0 - x_0 - b,  s = P_00 + R_00 + v,  log L += log N(e; 0, s),
  //   b += v / s e,  d += c / s e,  v -= v^2 / s,  c -= v c / s,  w -= c^2 / s.
  PolicyCase c;
  auto& observation = c.model.observations[1];
  observation.suspect.setConstant(false);
  observation.has_drift_rows = true;
  observation.drift << true, false, false;
  observation.drift_rate_variance << 0.001, 0.0, 0.0;
  observation.drift_step = 0.1;
  const TextbookUpdate others =
      textbook_update(c.x, c.P, observation.H, observation.R, c.y, {1, 2});
  RowBias<3> bias;
  bias.mean[0] = 0.5;
  bias.rate[0] = 0.2;
  bias.variance[0] = 0.02;
  bias.covariance[0] = 0.004;
  bias.rate_variance[0] = 0.01;
  Vector<3> x = c.x;
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 1, ObservationPolicy::discard, c.y, x, P, nullptr, &bias);
  ASSERT_EQ(report.status, FilterStatus::ok);
  expect_near_matrix(x, others.x, 1e-13);
  expect_near_matrix(P, others.P, 1e-13);
  const double b = 0.52, v = 0.0209, cross = 0.005, w = 0.011;
  const double e = c.y[0] - others.x[0] - b, s = others.P(0, 0) + 0.01 + v;
  EXPECT_NEAR(report.log_likelihood, others.log_likelihood - 0.5 * (e * e / s + std::log(2.0 * std::numbers::pi * s)),
              1e-12);
  EXPECT_EQ(report.likelihood_rows, 3);
  EXPECT_NEAR(bias.mean[0], b + v / s * e, 1e-15);
  EXPECT_NEAR(bias.rate[0], 0.2 + cross / s * e, 1e-15);
  EXPECT_NEAR(bias.variance[0], v - v * v / s, 1e-15);
  EXPECT_NEAR(bias.covariance[0], cross - v * cross / s, 1e-15);
  EXPECT_NEAR(bias.rate_variance[0], w - cross * cross / s, 1e-15);
  EXPECT_EQ(bias.mean[1], 0.0);
  // Without a bias to keep, the row is an ordinary one of the mode.
  const TextbookUpdate all = textbook_update(c.x, c.P, observation.H, observation.R, c.y, {0, 1, 2});
  x = c.x;
  P = c.P;
  const UpdateReport plain = ekf_update(c.model, 1, ObservationPolicy::discard, c.y, x, P);
  expect_near_matrix(x, all.x, 1e-13);
  EXPECT_NEAR(plain.log_likelihood, all.log_likelihood, 1e-12);
}

TEST(EkfUpdate, PoliciesAgreeInAModeWithoutSuspectRows) {
  const PolicyCase c;
  std::vector<double> log_likelihoods;
  std::vector<Vector<3>> means;
  for (const ObservationPolicy policy : {ObservationPolicy::drop, ObservationPolicy::inflate, ObservationPolicy::discard}) {
    Vector<3> x = c.x;
    Covariance<3> P = c.P;
    log_likelihoods.push_back(ekf_update(c.model, 0, policy, c.y, x, P).log_likelihood);
    means.push_back(x);
  }
  EXPECT_EQ(log_likelihoods[0], log_likelihoods[1]);
  EXPECT_EQ(log_likelihoods[0], log_likelihoods[2]);
  EXPECT_EQ(means[0], means[1]);
  EXPECT_EQ(means[0], means[2]);
}

TEST(EkfUpdate, MissingReadingsAreSkippedForEveryPolicy) {
  const PolicyCase c;
  const Eigen::MatrixXd H = c.model.observation(0).H, R = c.model.observation(0).R;
  Vector<3> y = c.y;
  y[1] = kNaN;
  // Healthy mode: rows 0 and 2 only.
  {
    const TextbookUpdate expected = textbook_update(c.x, c.P, H, R, y, {0, 2});
    Vector<3> x = c.x;
    Covariance<3> P = c.P;
    const UpdateReport report = ekf_update(c.model, 0, ObservationPolicy::discard, y, x, P);
    ASSERT_EQ(report.status, FilterStatus::ok);
    EXPECT_EQ(report.update_rows, 2);
    expect_near_matrix(x, expected.x, 1e-13);
    expect_near_matrix(P, expected.P, 1e-13);
    EXPECT_NEAR(report.log_likelihood, expected.log_likelihood, 1e-13);
  }
  // Mode 2 distrusts row 1, which has no reading: every policy reduces to the rows 0 and 2.
  for (const ObservationPolicy policy : {ObservationPolicy::drop, ObservationPolicy::inflate, ObservationPolicy::discard}) {
    const TextbookUpdate expected = textbook_update(c.x, c.P, H, R, y, {0, 2});
    Vector<3> x = c.x;
    Covariance<3> P = c.P;
    const UpdateReport report = ekf_update(c.model, 2, policy, y, x, P);
    EXPECT_EQ(report.likelihood_rows, 2) << to_string(policy);
    EXPECT_NEAR(report.log_likelihood, expected.log_likelihood, 1e-13) << to_string(policy);
    expect_near_matrix(x, expected.x, 1e-13);
  }
  // No reading at all: no update and the likelihood of nothing, log 1 = 0.
  Vector<3> x = c.x;
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 0, ObservationPolicy::drop, Vector<3>::Constant(kNaN), x, P);
  EXPECT_EQ(report.status, FilterStatus::ok);
  EXPECT_EQ(report.update_rows, 0);
  EXPECT_EQ(report.log_likelihood, 0.0);
  EXPECT_EQ(x, c.x);
  EXPECT_EQ(P, c.P);
}

TEST(EkfUpdate, AngularResidualIsWrapped) {
  // Heading estimate pi - 0.05, compass reading -pi + 0.05: the residual is +0.1, not 0.1 - 2 pi.
  const SensorFaultModel model;
  const Vector<3> prior(0.0, 0.0, std::numbers::pi - 0.05);
  const Covariance<3> P = Covariance<3>::Identity() * 0.01;
  const Vector<3> y(kNaN, kNaN, -std::numbers::pi + 0.05);
  Vector<3> x = prior;
  Covariance<3> P_updated = P;
  const UpdateReport report = ekf_update(model, 0, ObservationPolicy::drop, y, x, P_updated);
  const double S = 0.01 + 0.001, residual = 0.1;
  EXPECT_NEAR(x[2], prior[2] + 0.01 / S * residual, 1e-12);
  EXPECT_NEAR(report.log_likelihood, -0.5 * (residual * residual / S + std::log(S) + kLog2Pi), 1e-12);
}

TEST(EkfUpdate, ReportsAnInnovationCovarianceThatIsNotPositiveDefinite) {
  // R = -2 with P = 1 gives S = -1: a status, the estimate untouched.
  using Scalar = BasicLinearJumpMarkovModel<1, 1, 1>;
  const Scalar model(std::array{Scalar::Mode{Matrix<1, 1>::Identity(), Matrix<1, 1>::Identity(),
                                             Matrix<1, 1>::Zero(), Matrix<1, 1>::Constant(-2.0)}});
  Vector<1> x = Vector<1>::Constant(0.5);
  Covariance<1> P = Covariance<1>::Identity();
  const UpdateReport report = ekf_update(model, 0, ObservationPolicy::drop, Vector<1>::Constant(1.0), x, P);
  EXPECT_EQ(report.status, FilterStatus::not_positive_definite);
  EXPECT_EQ(report.log_likelihood, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(x[0], 0.5);
  EXPECT_EQ(P(0, 0), 1.0);
}

TEST(EkfUpdate, ReportsANonFiniteLikelihood) {
  const PolicyCase c;
  Vector<3> x = c.x;
  x[0] = std::numeric_limits<double>::infinity();
  Covariance<3> P = c.P;
  const UpdateReport report = ekf_update(c.model, 0, ObservationPolicy::drop, c.y, x, P);
  EXPECT_EQ(report.status, FilterStatus::non_finite);
  EXPECT_EQ(P, c.P);
}

TEST(EkfCycle, ReportsAnIndefinitePosteriorAndKeepsThePrediction) {
  // P0 with a correlation of 2 between p and v: positive variances, indefinite. The prediction
  // stays indefinite, S = H P H^T + R stays positive definite (the rows read p, p and psi), and
  // the update takes P_vv to P_vv - P_pv^2 / (P_pp + 0.008) = 0.971 - 2.07^2 / 1.42 = -2.05 by
  // hand (0.008 the two p rows' combined variance): the posterior check refuses it.
  const SensorFaultModel model;
  Vector<3> x(0.0, 1.0, 0.0);
  Covariance<3> P;
  P << 1.0, 2.0, 0.0,
       2.0, 1.0, 0.0,
       0.0, 0.0, 1e-3;
  Vector<3> x_predicted = x;
  Covariance<3> P_predicted = P;
  ekf_predict(model, 0, {}, x_predicted, P_predicted);
  ASSERT_LT(P_predicted(0, 0) * P_predicted(1, 1) - P_predicted(0, 1) * P_predicted(0, 1), 0.0);
  const UpdateReport report = ekf_cycle(model, 0, ObservationPolicy::drop, {}, Vector<3>(0.1, 0.1, 0.08), x, P);
  EXPECT_EQ(report.status, FilterStatus::covariance_not_positive_semidefinite);
  EXPECT_EQ(report.log_likelihood, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(x, x_predicted);
  EXPECT_EQ(P, P_predicted);
}

TEST(Ekf, MatchesTheTextbookKalmanFilterOverManySteps) {
  const auto modes = testing::random_linear_modes(3, 2, 1, 7);
  const LinearJumpMarkovModel model(modes);
  Ekf<LinearJumpMarkovModel> ekf(model);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(3, 3);
  ekf.reset(x, P);
  Random random(11);
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd y = random.normal(Vector<2>(Vector<2>::Ones()));
    ASSERT_EQ(ekf.step({}, y), FilterStatus::ok);
    x = modes[0].F * x;
    P = modes[0].F * P * modes[0].F.transpose() + modes[0].Q;
    const TextbookUpdate expected = textbook_update(x, P, modes[0].H, modes[0].R, y, {0, 1});
    x = expected.x;
    P = expected.P;
    EXPECT_NEAR(ekf.log_likelihood(), expected.log_likelihood, 1e-10);
  }
  expect_near_matrix(ekf.mean(), x, 1e-10);
  expect_near_matrix(ekf.covariance(), P, 1e-10);
}

// The hand-made cases, for the packed check and for its plain reference.
template <bool kReference>
void check_posterior_cases() {
  const auto posterior_valid = [](const auto& x, const auto& P) {
    return kReference ? detail::posterior_valid_reference(x, P) : detail::posterior_valid(x, P);
  };
  const Vector<3> x(1.0, -2.0, 0.5);
  Covariance<3> P;
  P << 4.0, 1.0, -0.5,
       1.0, 2.0, 0.3,
      -0.5, 0.3, 1.0;
  EXPECT_TRUE(posterior_valid(x, P));
  EXPECT_TRUE(posterior_valid(x, Covariance<3>::Zero()));  // a state known exactly
  const Vector<3> v(2.0, -1.0, 3.0);
  EXPECT_TRUE(posterior_valid(x, Covariance<3>(v * v.transpose())));  // rank one: every correlation +-1
  Covariance<3> rounded = P;
  rounded(2, 2) = -1e-12;  // a zero variance after rounding, far within 1e-9 of the largest (4)
  rounded(0, 2) = rounded(2, 0) = rounded(1, 2) = rounded(2, 1) = 0.0;
  EXPECT_TRUE(posterior_valid(x, rounded));
  Covariance<3> negative = rounded;
  negative(2, 2) = -1e-6;
  EXPECT_FALSE(posterior_valid(x, negative));
  Covariance<3> correlated = P;
  correlated(0, 1) = correlated(1, 0) = 1.001 * std::sqrt(P(0, 0) * P(1, 1));  // correlation 1.001
  EXPECT_FALSE(posterior_valid(x, correlated));
  correlated(0, 1) = correlated(1, 0) = 0.999 * std::sqrt(P(0, 0) * P(1, 1));
  EXPECT_TRUE(posterior_valid(x, correlated));
  Covariance<3> infinite = P;
  infinite(1, 2) = infinite(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(posterior_valid(x, infinite));
  EXPECT_FALSE(posterior_valid(Vector<3>(1.0, kNaN, 0.0), P));
  // The same on a dynamic-size matrix (the JSON model's filters).
  EXPECT_FALSE(posterior_valid(Eigen::VectorXd(x), Eigen::MatrixXd(negative)));
  EXPECT_TRUE(posterior_valid(Eigen::VectorXd(x), Eigen::MatrixXd(P)));
}

TEST(Ekf, PosteriorCheckAcceptsSemiDefiniteAndRefusesWhatNoCovarianceCanBe) {
  check_posterior_cases<false>();
  check_posterior_cases<true>();
}

template <int N>
bool posterior_rule(const Vector<N>& x, const Covariance<N>& P) {
  return detail::posterior_valid_reference(x, P);
}

TEST(Ekf, PosteriorCheckAtFixedSizeAgreesWithTheRuleEntryByEntry) {
  // The 12-state check runs on vector packets; every entry of the lower triangle is spoiled in
  // turn (a correlation beyond 1, a NaN, an infinity; mirrored, as every posterior is
  // symmetric), and every entry of x and of the diagonal.
  constexpr int N = 12;
  std::mt19937_64 generator(7);
  std::normal_distribution<double> normal;
  Covariance<N> root;
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) root(r, c) = normal(generator);
  const Covariance<N> P = root * root.transpose() + 0.1 * Covariance<N>::Identity();
  Vector<N> x;
  for (int i = 0; i < N; ++i) x[i] = normal(generator);
  ASSERT_TRUE(posterior_rule<N>(x, P));
  EXPECT_TRUE(detail::posterior_valid(x, P));
  int cases = 0;
  for (int c = 0; c < N; ++c)
    for (int r = c; r < N; ++r) {
      const double limit = std::sqrt(P(r, r) * P(c, c));
      for (const double value : {1.001 * limit, -1.001 * limit, 0.999 * limit, kNaN,
                                 std::numeric_limits<double>::infinity()}) {
        Covariance<N> spoiled = P;
        spoiled(r, c) = spoiled(c, r) = value;
        EXPECT_EQ(detail::posterior_valid(x, spoiled), posterior_rule<N>(x, spoiled)) << r << "," << c << ": " << value;
        ++cases;
      }
    }
  for (int i = 0; i < N; ++i) {
    for (const double value : {kNaN, std::numeric_limits<double>::infinity()}) {
      Vector<N> bad_x = x;
      bad_x[i] = value;
      EXPECT_EQ(detail::posterior_valid(bad_x, P), posterior_rule<N>(bad_x, P)) << "x " << i << ": " << value;
      ++cases;
    }
    for (const double value : {kNaN, std::numeric_limits<double>::infinity(), -1e-6 * P.diagonal().maxCoeff()}) {
      Covariance<N> bad_P = P;
      bad_P(i, i) = value;
      EXPECT_EQ(detail::posterior_valid(x, bad_P), posterior_rule<N>(x, bad_P)) << "P " << i << i << ": " << value;
      ++cases;
    }
  }
  // And on random symmetric matrices near the boundary: correlations spread about +-1.
  for (int trial = 0; trial < 2000; ++trial) {
    Covariance<N> near = P;
    const int r = static_cast<int>(generator() % N), c = static_cast<int>(generator() % N);
    const double sign = generator() % 2 == 0 ? 1.0 : -1.0;
    if (r != c) near(r, c) = near(c, r) = sign * (1.0 + 0.01 * normal(generator)) * std::sqrt(P(r, r) * P(c, c));
    EXPECT_EQ(detail::posterior_valid(x, near), posterior_rule<N>(x, near)) << trial;
    ++cases;
  }
  EXPECT_EQ(cases, 78 * 5 + 12 * 5 + 2000);
}

}  // namespace
}  // namespace copterhealth::hybrid
