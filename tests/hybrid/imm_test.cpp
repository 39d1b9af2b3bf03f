// The IMM (hybrid/imm.hpp): a hand-derived case, its relations to the Kalman filter and between
// the classic and modified variants, invariants over long runs, underflow recovery, the
// relabelling transition update, and fixed versus dynamic sizes.
#include "copterhealth/hybrid/imm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

#include "copterhealth/hybrid/linear_model.hpp"
#include "hybrid/test_models.hpp"

namespace copterhealth::hybrid {
namespace {

using testing::SensorFaultModel;

LinearJumpMarkovModel::Mode scalar_mode(double F, double H, double Q, double R) {
  return {Eigen::MatrixXd::Constant(1, 1, F), Eigen::MatrixXd::Constant(1, 1, H), Eigen::MatrixXd::Constant(1, 1, Q),
          Eigen::MatrixXd::Constant(1, 1, R)};
}

Eigen::VectorXd scalar(double value) { return Eigen::VectorXd::Constant(1, value); }

/// Two modes of a random walk x' = x + w observed as y = x + v, R = 1, differing in Q:
/// Q_0 = 0.5, Q_1 = 2. Pi = [[0.9, 0.1], [0.2, 0.8]], mu(0) = (0.5, 0.5), x0 = 0, P0 = 1.
Imm<LinearJumpMarkovModel> two_random_walks() {
  const LinearJumpMarkovModel model(std::vector{scalar_mode(1, 1, 0.5, 1), scalar_mode(1, 1, 2.0, 1)});
  Eigen::MatrixXd Pi(2, 2);
  Pi << 0.9, 0.1, 0.2, 0.8;
  return Imm<LinearJumpMarkovModel>(model, classic_imm_options(), Pi, Eigen::Vector2d(0.5, 0.5), scalar(0.0),
                                    Eigen::MatrixXd::Identity(1, 1));
}

TEST(Imm, TwoStepsDerivedByHand) {
  Imm<LinearJumpMarkovModel> imm = two_random_walks();
  constexpr double kTolerance = 1e-14;  // O(1) numbers; a few roundings between the two computations

  // Step 1, y = 1. Both modes start at (0, 1), so mixing changes nothing. c = Pi^T mu(0) =
  // (0.55, 0.45).
  //   mode 0: P = 1.5, S = 2.5, K = 0.6, x = 0.6, P = 1.5 - 0.6^2 2.5 = 0.6,
  //           log L_0 = -0.5 (1/2.5 + log 2.5 + log 2 pi) = -1.5770838991417502
  //   mode 1: P = 3, S = 4, K = 0.75, x = 0.75, P = 0.75,
  //           log L_1 = -0.5 (1/4 + log 4 + log 2 pi) = -1.737085713764618
  //   mu_0 = 1 / (1 + (0.45 / 0.55) exp(log L_1 - log L_0)) = 0.5892032200323499
  //   x = 0.6 mu_0 + 0.75 mu_1 = 0.6616195169951475,
  //   P = sum_j mu_j (P_j + (x - x_j)^2) = 0.6670654796697044.
  ASSERT_EQ(imm.step({}, scalar(1.0)), FilterStatus::ok);
  EXPECT_NEAR(imm.mode_log_likelihood(0), -1.5770838991417502, kTolerance);
  EXPECT_NEAR(imm.mode_log_likelihood(1), -1.737085713764618, kTolerance);
  EXPECT_NEAR(imm.mode_mean(0)[0], 0.6, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(0)(0, 0), 0.6, kTolerance);
  EXPECT_NEAR(imm.mode_mean(1)[0], 0.75, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(1)(0, 0), 0.75, kTolerance);
  EXPECT_NEAR(imm.mode_probabilities()[0], 0.5892032200323499, kTolerance);
  EXPECT_NEAR(imm.mode_probabilities()[1], 0.41079677996765007, kTolerance);
  EXPECT_NEAR(imm.mean()[0], 0.6616195169951475, kTolerance);
  EXPECT_NEAR(imm.covariance()(0, 0), 0.6670654796697044, kTolerance);
  EXPECT_EQ(imm.recognised_mode(), -1);  // 0.589 < mu_T = 0.9

  // Step 2, y = 3: now the modes differ and the interaction matters.
  //   c = (0.9 mu_0 + 0.2 mu_1, 0.1 mu_0 + 0.8 mu_1) = (0.6124422540226451, 0.3875577459773551)
  //   mixing: mu_00 = 0.9 mu_0 / c_0 = 0.8658496283463613, mu_10 = 0.1341503716536387,
  //           mu_01 = 0.1 mu_0 / c_1 = 0.1520297881149244, mu_11 = 0.8479702118850756
  //   x0_0 = 0.6 mu_00 + 0.75 mu_10 = 0.6201225557480458, x0_1 = 0.7271955317827613
  //   P0_0 = mu_00 (0.6 + (0.6 - x0_0)^2) + mu_10 (0.75 + (0.75 - x0_0)^2) = 0.6227360218604194,
  //   P0_1 = 0.7300961582446761 (with the spread terms)
  //   mode 0: P = 1.1227360218604194, S = 2.1227360218604194, K = 0.5289098645795934,
  //           x = x0_0 + K (3 - x0_0) = 1.8788632125033757, P = 0.5289098645795935,
  //           log L_0 = -2.629375525924503
  //   mode 1: x = 2.3906847513317766, P = 0.7319103965216318, log L_1 = -2.269582749574538
  //   mu = (0.5244297877650734, 0.4755702122349266), x = 2.1222702903504054,
  //   P = 0.6907848502384328.
  ASSERT_EQ(imm.step({}, scalar(3.0)), FilterStatus::ok);
  EXPECT_NEAR(imm.mode_mean(0)[0], 1.8788632125033757, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(0)(0, 0), 0.5289098645795935, kTolerance);
  EXPECT_NEAR(imm.mode_mean(1)[0], 2.3906847513317766, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(1)(0, 0), 0.7319103965216318, kTolerance);
  EXPECT_NEAR(imm.mode_log_likelihood(0), -2.629375525924503, kTolerance);
  EXPECT_NEAR(imm.mode_log_likelihood(1), -2.269582749574538, kTolerance);
  EXPECT_NEAR(imm.mode_probabilities()[0], 0.5244297877650734, kTolerance);
  EXPECT_NEAR(imm.mean()[0], 2.1222702903504054, kTolerance);
  EXPECT_NEAR(imm.covariance()(0, 0), 0.6907848502384328, kTolerance);
  EXPECT_NEAR(std::exp(imm.log_mode_probabilities()[1]), 0.4755702122349266, kTolerance);
}

TEST(Imm, PredictThenUpdateIsOneStepAndShowsThePredictions) {
  // The model and numbers of TwoStepsDerivedByHand; its step 2 as predict() and update().
  Imm<LinearJumpMarkovModel> imm = two_random_walks();
  constexpr double kTolerance = 1e-14;
  EXPECT_THROW(imm.update(scalar(1.0)), std::logic_error);  // no prediction yet
  ASSERT_EQ(imm.step({}, scalar(1.0)), FilterStatus::ok);
  imm.predict({});
  // Mode j's prediction is its mixed estimate moved by F = 1 with Q_j added (hand values above).
  EXPECT_NEAR(imm.mode_mean(0)[0], 0.6201225557480458, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(0)(0, 0), 1.1227360218604194, kTolerance);
  EXPECT_NEAR(imm.mode_mean(1)[0], 0.7271955317827613, kTolerance);
  EXPECT_NEAR(imm.mode_covariance(1)(0, 0), 0.7300961582446761 + 2.0, kTolerance);
  ASSERT_EQ(imm.update(scalar(3.0)), FilterStatus::ok);
  EXPECT_NEAR(imm.mode_mean(0)[0], 1.8788632125033757, kTolerance);
  EXPECT_NEAR(imm.mode_probabilities()[0], 0.5244297877650734, kTolerance);
  EXPECT_NEAR(imm.mean()[0], 2.1222702903504054, kTolerance);
  EXPECT_NEAR(imm.covariance()(0, 0), 0.6907848502384328, kTolerance);
  EXPECT_THROW(imm.update(scalar(3.0)), std::logic_error);  // one update per prediction
}

TEST(Imm, RecognisesTheMostLikelyModeAtTheThreshold) {
  // The first step above gives mu = (0.589, 0.411): recognised at mu_T = 0.55, not at 0.6.
  const LinearJumpMarkovModel model(std::vector{scalar_mode(1, 1, 0.5, 1), scalar_mode(1, 1, 2.0, 1)});
  Eigen::MatrixXd Pi(2, 2);
  Pi << 0.9, 0.1, 0.2, 0.8;
  for (const auto& [threshold, expected] : {std::pair{0.55, 0}, std::pair{0.6, -1}}) {
    ImmOptions options = classic_imm_options();
    options.recognition_threshold = threshold;
    Imm<LinearJumpMarkovModel> imm(model, options, Pi, Eigen::Vector2d(0.5, 0.5), scalar(0.0),
                                   Eigen::MatrixXd::Identity(1, 1));
    imm.step({}, scalar(1.0));
    EXPECT_EQ(imm.recognised_mode(), expected) << "mu_T = " << threshold;
  }
}

TEST(Imm, OneModeIsTheKalmanFilter) {
  // With one mode, mixing weights are exp(0) = 1 and the spread is exactly zero, so the IMM must
  // reproduce the EKF (here a Kalman filter) bit for bit.
  const auto modes = testing::random_linear_modes(3, 2, 1, 3);
  const LinearJumpMarkovModel model(modes);
  const Eigen::VectorXd x0 = Eigen::Vector3d(1.0, -2.0, 0.5);
  const Eigen::MatrixXd P0 = Eigen::MatrixXd::Identity(3, 3) * 2.0;
  Imm<LinearJumpMarkovModel> imm(model, classic_imm_options(), Eigen::MatrixXd::Ones(1, 1),
                                 Eigen::VectorXd::Ones(1), x0, P0);
  Ekf<LinearJumpMarkovModel> ekf(model);
  ekf.reset(x0, P0);
  for (const Eigen::VectorXd& y : testing::simulate_linear(modes, Eigen::MatrixXd::Ones(1, 1), 300, 5)) {
    ASSERT_EQ(imm.step({}, y), FilterStatus::ok);
    ASSERT_EQ(ekf.step({}, y), FilterStatus::ok);
    ASSERT_EQ(imm.mean(), ekf.mean());
    ASSERT_EQ(imm.covariance(), ekf.covariance());
    ASSERT_EQ(imm.mode_probabilities()[0], 1.0);
    ASSERT_EQ(imm.mode_log_likelihood(0), ekf.log_likelihood());
  }
}

/// Runs an IMM on the sensor-fault flight and returns it.
Imm<SensorFaultModel> run_sensor_fault_flight(const ImmOptions& options, const testing::SensorFaultFlight& flight) {
  const SensorFaultModel model;
  Imm<SensorFaultModel> imm(model, options, testing::paper_transition(),
                            Vector<4>(0.97, 0.01, 0.01, 0.01), Vector<3>(0.0, 1.0, 0.0),
                            Vector<3>(0.01, 0.01, 0.001).asDiagonal());
  for (const Vector<3>& y : flight.measurements) imm.step({}, y);
  return imm;
}

TEST(Imm, ModifiedWithBothSwitchesOffIsTheClassicImm) {
  const testing::SensorFaultFlight flight = testing::simulate_sensor_faults(SensorFaultModel(), 1200, 21);
  ImmOptions switched_off = modified_imm_options();
  switched_off.covariance = CovarianceSetting::mixed;
  switched_off.transition_update = TransitionUpdate::none;
  const SensorFaultModel model;
  const Matrix<4, 4> Pi = testing::paper_transition();
  const Vector<4> mu0(0.97, 0.01, 0.01, 0.01);
  const Vector<3> x0(0.0, 1.0, 0.0);
  const Covariance<3> P0 = Vector<3>(0.01, 0.01, 0.001).asDiagonal();
  Imm<SensorFaultModel> classic(model, classic_imm_options(), Pi, mu0, x0, P0);
  Imm<SensorFaultModel> modified(model, switched_off, Pi, mu0, x0, P0);
  for (const Vector<3>& y : flight.measurements) {
    classic.step({}, y);
    modified.step({}, y);
    ASSERT_EQ(classic.mode_probabilities(), modified.mode_probabilities());
    ASSERT_EQ(classic.mean(), modified.mean());
    ASSERT_EQ(classic.covariance(), modified.covariance());
    ASSERT_EQ(classic.recognised_mode(), modified.recognised_mode());
  }
}

TEST(Imm, EachModificationAloneChangesTheEstimate) {
  // The switches are live: each one alone moves the result away from the classic IMM.
  const testing::SensorFaultFlight flight = testing::simulate_sensor_faults(SensorFaultModel(), 1200, 21);
  const auto classic = run_sensor_fault_flight(classic_imm_options(), flight);
  for (const CovarianceSetting setting : {CovarianceSetting::own, CovarianceSetting::mixed_no_spread}) {
    ImmOptions options = classic_imm_options();
    options.covariance = setting;
    const auto modified = run_sensor_fault_flight(options, flight);
    EXPECT_GT((modified.covariance() - classic.covariance()).norm(), 1e-9 * classic.covariance().norm())
        << to_string(setting);
  }
  // Pi(k) returns to Pi(0) whenever q1 is recognised again, so compare along the flight.
  ImmOptions relabel_options = classic_imm_options();
  relabel_options.transition_update = TransitionUpdate::relabel;
  const SensorFaultModel model;
  const Vector<4> mu0(0.97, 0.01, 0.01, 0.01);
  const Vector<3> x0(0.0, 1.0, 0.0);
  const Covariance<3> P0 = Vector<3>(0.01, 0.01, 0.001).asDiagonal();
  Imm<SensorFaultModel> reference(model, classic_imm_options(), testing::paper_transition(), mu0, x0, P0);
  Imm<SensorFaultModel> relabel(model, relabel_options, testing::paper_transition(), mu0, x0, P0);
  int relabelled_steps = 0;
  double largest_probability_change = 0.0;
  for (const Vector<3>& y : flight.measurements) {
    reference.step({}, y);
    relabel.step({}, y);
    if (relabel.transition() != reference.transition()) ++relabelled_steps;
    largest_probability_change = std::max(
        largest_probability_change, (relabel.mode_probabilities() - reference.mode_probabilities()).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(relabelled_steps, 100);
  EXPECT_GT(largest_probability_change, 0.01);
}

/// Symmetric to rounding and with no eigenvalue below -1e-12 of the largest.
::testing::AssertionResult symmetric_psd(const Eigen::MatrixXd& P) {
  const double scale = P.cwiseAbs().maxCoeff();
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    return ::testing::AssertionFailure() << "not symmetric:\n" << P;
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P, Eigen::EigenvaluesOnly).eigenvalues()[0];
  if (smallest < -1e-12 * scale) return ::testing::AssertionFailure() << "eigenvalue " << smallest << " in\n" << P;
  return ::testing::AssertionSuccess();
}

template <class Filter>
void expect_invariants(const Filter& imm, int step, const std::string& label) {
  const auto& mu = imm.mode_probabilities();
  ASSERT_NEAR(mu.sum(), 1.0, 1e-12) << label << " step " << step;
  ASSERT_TRUE((mu.array() >= 0.0).all() && (mu.array() <= 1.0).all()) << label << " step " << step << ": " << mu.transpose();
  ASSERT_TRUE(symmetric_psd(imm.covariance())) << label << " step " << step << " fused";
  for (int j = 0; j < imm.mode_count(); ++j)
    ASSERT_TRUE(symmetric_psd(imm.mode_covariance(j))) << label << " step " << step << " mode " << j;
}

TEST(Imm, ProbabilitiesAndCovariancesStayValidForEveryOptionOnAFaultyFlight) {
  // 1200 steps with GPS, second-sensor and compass anomalies, 5% missing readings, the heading
  // crossing +-pi: every combination of covariance setting, transition update and policy.
  const testing::SensorFaultFlight flight = testing::simulate_sensor_faults(SensorFaultModel(), 1200, 5);
  const SensorFaultModel model;
  for (const CovarianceSetting setting : {CovarianceSetting::mixed, CovarianceSetting::own, CovarianceSetting::mixed_no_spread})
    for (const TransitionUpdate update : {TransitionUpdate::none, TransitionUpdate::relabel})
      for (const ObservationPolicy policy : {ObservationPolicy::drop, ObservationPolicy::inflate, ObservationPolicy::discard}) {
        const ImmOptions options{setting, update, policy, 0.9};
        const std::string label = std::string(to_string(setting)) + "/" + std::string(to_string(update)) + "/" +
                                  std::string(to_string(policy));
        Imm<SensorFaultModel> imm(model, options, testing::paper_transition(),
                                  Vector<4>(0.97, 0.01, 0.01, 0.01), Vector<3>(0.0, 1.0, 0.0),
                                  Vector<3>(0.01, 0.01, 0.001).asDiagonal());
        for (std::size_t k = 0; k < flight.measurements.size(); ++k) {
          ASSERT_EQ(imm.step({}, flight.measurements[k]), FilterStatus::ok) << label << " step " << k;
          ASSERT_NO_FATAL_FAILURE(expect_invariants(imm, static_cast<int>(k), label));
        }
      }
}

/// A flight of SensorFaultModel without a modelled fault, the two position sensors offset by +3 m
/// and -3 m in steps [300, 500): no mode explains that (each anomaly mode distrusts one sensor, and
/// no state agrees with both).
std::vector<Vector<3>> opposite_offsets_flight(const SensorFaultModel& model, std::uint64_t seed) {
  Random random(seed);
  std::vector<Vector<3>> measurements;
  Vector<3> x(0.0, 1.0, 0.0);
  for (int k = 0; k < 900; ++k) {
    x = model.transition(0, x, {}) + random.normal<3>(model.process_noise(0).diagonal());
    Vector<3> y = model.observation(0).H * x + random.normal<3>(model.observation(0).R.diagonal());
    if (k >= 300 && k < 500) y += Vector<3>(3.0, -3.0, 0.0);
    y[2] = wrap_to_pi(y[2]);
    measurements.push_back(y);
  }
  return measurements;
}

TEST(Imm, SelfAwarenessFlagsOnlyDataNoModeExplains) {
  const SensorFaultModel model;
  const Vector<4> mu0(0.97, 0.01, 0.01, 0.01);
  const Vector<3> x0(0.0, 1.0, 0.0);
  const Covariance<3> P0 = Vector<3>(0.01, 0.01, 0.001).asDiagonal();
  ImmOptions aware = modified_imm_options();
  aware.consistency_memory = 50.0;
  aware.unexplained_ratio = 2.0;
  // The modelled faults (noise of variance V on one sensor at a time) are explained at every step.
  {
    const testing::SensorFaultFlight flight = testing::simulate_sensor_faults(model, 1200, 21);
    Imm<SensorFaultModel> imm(model, aware, testing::paper_transition(), mu0, x0, P0);
    double largest = 0.0;
    for (std::size_t k = 0; k < flight.measurements.size(); ++k) {
      imm.step({}, flight.measurements[k]);
      ASSERT_FALSE(imm.unexplained());
      ASSERT_EQ(imm.uncertainty_scale(), 1.0);
      if (k >= 50) largest = std::max(largest, imm.consistency());  // once the window has filled
    }
    EXPECT_LT(largest, 1.6);
  }
  // Opposite offsets of the two position sensors: unexplained from their onset to within a few
  // windows of their end; no mode is recognised then, and the health degree is to be read with a
  // covariance scaled by the excess (residuals of metres against a state variance of about
  // 1e-3). The statistic never moves the estimate: without the threshold it is the same.
  const std::vector<Vector<3>> measurements = opposite_offsets_flight(model, 7);
  ImmOptions measured_only = aware;
  measured_only.unexplained_ratio = 0.0;
  Imm<SensorFaultModel> imm(model, aware, testing::paper_transition(), mu0, x0, P0);
  Imm<SensorFaultModel> plain(model, modified_imm_options(), testing::paper_transition(), mu0, x0, P0);
  Imm<SensorFaultModel> measured(model, measured_only, testing::paper_transition(), mu0, x0, P0);
  int unexplained_in_fault = 0, unexplained_outside = 0;
  for (std::size_t k = 0; k < measurements.size(); ++k) {
    imm.step({}, measurements[k]);
    plain.step({}, measurements[k]);
    measured.step({}, measurements[k]);
    ASSERT_EQ(measured.mean(), plain.mean());
    ASSERT_EQ(measured.recognised_mode(), plain.recognised_mode());
    ASSERT_FALSE(measured.unexplained());
    if (imm.unexplained()) {
      EXPECT_EQ(imm.recognised_mode(), -1);
      EXPECT_GT(imm.uncertainty_scale(), 10.0) << "step " << k;
    } else {
      EXPECT_EQ(imm.uncertainty_scale(), 1.0);
    }
    const bool in_fault = k >= 330 && k < 500;
    if (in_fault) unexplained_in_fault += imm.unexplained();
    if (k < 300 || k >= 700) unexplained_outside += imm.unexplained();
  }
  EXPECT_GE(unexplained_in_fault, 160);  // of 170
  EXPECT_EQ(unexplained_outside, 0);
  EXPECT_EQ(imm.recognised_mode(), 0);  // healthy again at the end
}

TEST(Imm, ProbabilitiesAndCovariancesStayValidOnALongRandomRun) {
  // A 12-state, 12-measurement, 4-mode random model over 5000 steps of a switching truth.
  const auto modes = testing::random_linear_modes(12, 12, 4, 17);
  const Eigen::MatrixXd Pi = testing::sticky_transition(4, 0.95);
  const auto model = testing::fixed_size_model<12, 12, 4>(modes);
  for (const CovarianceSetting setting : {CovarianceSetting::mixed, CovarianceSetting::own, CovarianceSetting::mixed_no_spread}) {
    Imm<BasicLinearJumpMarkovModel<12, 12, 4>> imm(model, {setting, TransitionUpdate::relabel, ObservationPolicy::drop, 0.9},
                                                   Matrix<4, 4>(Pi), Vector<4>::Constant(0.25), Vector<12>::Zero(),
                                                   Covariance<12>::Identity());
    int step = 0;
    for (const Eigen::VectorXd& y : testing::simulate_linear(modes, Pi, 5000, 19)) {
      ASSERT_EQ(imm.step({}, y), FilterStatus::ok);
      ASSERT_NO_FATAL_FAILURE(expect_invariants(imm, step++, std::string(to_string(setting))));
    }
  }
}

TEST(Imm, IdentifiesEachInjectedSensorFault) {
  // Classic IMM, discard policy, on the faulty flight: in each interval (after 20 steps to
  // settle) the true mode is recognised on at least two thirds of the steps (measured: 143 to
  // 179 of 180; big noise of variance 4 often draws a small error that looks healthy). A
  // filter that cannot tell the modes apart scores near 0 in the fault intervals.
  const testing::SensorFaultFlight flight = testing::simulate_sensor_faults(SensorFaultModel(), 1200, 8, 0.0);
  const SensorFaultModel model;
  Imm<SensorFaultModel> imm(model, classic_imm_options(ObservationPolicy::discard),
                            testing::paper_transition(), Vector<4>(0.97, 0.01, 0.01, 0.01),
                            Vector<3>(0.0, 1.0, 0.0), Vector<3>(0.01, 0.01, 0.001).asDiagonal());
  std::vector<int> hits(6, 0);
  for (std::size_t k = 0; k < flight.measurements.size(); ++k) {
    imm.step({}, flight.measurements[k]);
    if (k % 200 >= 20 && imm.recognised_mode() == flight.true_modes[k]) ++hits[k / 200];
  }
  for (std::size_t interval = 0; interval < hits.size(); ++interval)
    EXPECT_GE(hits[interval], 120) << "interval " << interval << " (true mode " << flight.true_modes[interval * 200]
                                   << "): recognised on " << hits[interval] << " of 180 steps";
}

TEST(Imm, ModeWhoseProbabilityUnderflowsRecovers) {
  // Pi = I gives a mode no inflow from the others: only the floor can bring it back. Mode 0
  // expects precise readings (R = 0.01), mode 1 noisy ones (R = 100). 300 noisy readings cost
  // mode 0 about 5000 nats each; without the floor log mu_0 would reach about -1.5e6 and need
  // some 10^5 precise readings (about 4 nats each) to recover. With it, mode 0 sits at the
  // floor, stays positive, and is recognised again within the 400 precise readings that follow.
  using Model = BasicLinearJumpMarkovModel<1, 1, 2>;
  const Model model(std::array{Model::Mode{Matrix<1, 1>::Ones(), Matrix<1, 1>::Ones(), Matrix<1, 1>::Constant(1e-4),
                                           Matrix<1, 1>::Constant(0.01)},
                               Model::Mode{Matrix<1, 1>::Ones(), Matrix<1, 1>::Ones(), Matrix<1, 1>::Constant(1e-4),
                                           Matrix<1, 1>::Constant(100.0)}});
  Imm<Model> imm(model, classic_imm_options(), Matrix<2, 2>::Identity(), Vector<2>(0.5, 0.5), Vector<1>::Zero(),
                 Covariance<1>::Identity());
  Random random(3);
  for (int k = 0; k < 300; ++k) ASSERT_EQ(imm.step({}, Vector<1>::Constant(10.0 * random.normal())), FilterStatus::ok);
  EXPECT_NEAR(imm.log_mode_probabilities()[0], std::log(kModeProbabilityFloor), 1e-9);
  EXPECT_GT(imm.mode_probabilities()[0], 0.0);
  EXPECT_EQ(imm.recognised_mode(), 1);
  int recovered_at = -1;
  for (int k = 0; k < 400 && recovered_at < 0; ++k) {
    imm.step({}, Vector<1>::Constant(0.1 * random.normal()));
    if (imm.recognised_mode() == 0) recovered_at = k;
  }
  EXPECT_GE(recovered_at, 0) << "mode 0 never came back";
  // About 691 nats at about 4 per step: not before some 100 steps, so the floor is what matters.
  EXPECT_GT(recovered_at, 100);
}

TEST(Imm, ModeThatNoModeCanReachStaysFinite) {
  // Column 1 of Pi is zero: mu_1(k|k-1) = 0 every step. No division by it may happen.
  using Model = BasicLinearJumpMarkovModel<1, 1, 2>;
  const Model::Mode mode{Matrix<1, 1>::Ones(), Matrix<1, 1>::Ones(), Matrix<1, 1>::Constant(0.1), Matrix<1, 1>::Ones()};
  Imm<Model> imm(Model(std::array{mode, mode}), classic_imm_options(), (Matrix<2, 2>() << 1, 0, 1, 0).finished(),
                 Vector<2>(1.0, 0.0), Vector<1>::Zero(), Covariance<1>::Identity());
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(imm.step({}, Vector<1>::Constant(0.5)), FilterStatus::ok);
    ASSERT_TRUE(imm.mean().allFinite() && imm.covariance().allFinite() && imm.mode_mean(1).allFinite());
    EXPECT_NEAR(imm.mode_probabilities()[1] / kModeProbabilityFloor, 1.0, 1e-12);
  }
}

TEST(Imm, RelabelTransitionUpdateByHand) {
  // Three modes whose likelihoods the reading selects: x = (0, 1) is known exactly (P = 0,
  // Q = 0), H_j = [1, b_j] with offsets b = (0, 10, -10) and R = 1, so y = b_j points at mode j.
  using Model = BasicLinearJumpMarkovModel<2, 1, 3>;
  auto mode = [](double offset) {
    return Model::Mode{Matrix<2, 2>::Identity(), Matrix<1, 2>(1.0, offset), Matrix<2, 2>::Zero(), Matrix<1, 1>::Ones()};
  };
  const Model model(std::array{mode(0.0), mode(10.0), mode(-10.0)});
  Matrix<3, 3> Pi0;
  Pi0 << 0.8, 0.1, 0.1,  //
      0.3, 0.6, 0.1,     //
      0.3, 0.1, 0.6;
  Imm<Model> imm(model, modified_imm_options(), Pi0, Vector<3>(1.0, 0.0, 0.0), Vector<2>(0.0, 1.0),
                 Covariance<2>::Zero());
  Imm<Model> classic(model, classic_imm_options(), Pi0, Vector<3>(1.0, 0.0, 0.0), Vector<2>(0.0, 1.0),
                     Covariance<2>::Zero());

  // Step 1, y = -10: mode 2 recognised; the last recognised mode is mu(0)'s argmax, 0. Theta
  // exchanges 0 and 2: swap rows 0, 2 -> [[.3,.1,.6],[.3,.6,.1],[.8,.1,.1]], then columns 0, 2.
  Matrix<3, 3> Pi1;
  Pi1 << 0.6, 0.1, 0.3,  //
      0.1, 0.6, 0.3,     //
      0.1, 0.1, 0.8;
  imm.step({}, Vector<1>::Constant(-10.0));
  ASSERT_EQ(imm.recognised_mode(), 2);
  EXPECT_EQ(imm.transition(), Pi1);

  // Step 2, y = 5: modes 0 and 1 explain it equally, mu ~ (0.5, 0.5, 0): no mode recognised,
  // Theta = I, and the last recognised mode stays 2.
  imm.step({}, Vector<1>::Constant(5.0));
  ASSERT_EQ(imm.recognised_mode(), -1);
  EXPECT_EQ(imm.transition(), Pi1);

  // Step 3, y = 10: mode 1 recognised; Theta exchanges 2 (not "none") and 1.
  Matrix<3, 3> Pi3;
  Pi3 << 0.6, 0.3, 0.1,  //
      0.1, 0.8, 0.1,     //
      0.1, 0.3, 0.6;
  imm.step({}, Vector<1>::Constant(10.0));
  ASSERT_EQ(imm.recognised_mode(), 1);
  EXPECT_EQ(imm.transition(), Pi3);

  // Step 4, y = 10 again: i = j = 1, Theta = I.
  imm.step({}, Vector<1>::Constant(10.0));
  ASSERT_EQ(imm.recognised_mode(), 1);
  EXPECT_EQ(imm.transition(), Pi3);

  // The classic IMM never touches Pi.
  for (const double y : {-10.0, 5.0, 10.0, 10.0}) classic.step({}, Vector<1>::Constant(y));
  EXPECT_EQ(classic.transition(), Pi0);
}

/// RelabelTransitionUpdateByHand's three modes (offsets 0, 10, -10) and a fourth, offset 0, whose
/// row drifts.
struct OffsetModesWithADriftingOne : BasicLinearJumpMarkovModel<2, 1, 4> {
  using Base = BasicLinearJumpMarkovModel<2, 1, 4>;
  static Base::Mode offset_mode(double offset) {
    return {Matrix<2, 2>::Identity(), Matrix<1, 2>(1.0, offset), Matrix<2, 2>::Zero(), Matrix<1, 1>::Ones()};
  }
  OffsetModesWithADriftingOne()
      : Base(std::array{offset_mode(0.0), offset_mode(10.0), offset_mode(-10.0), offset_mode(0.0)}) {
    drifting = Base::observation(3);
    drifting.has_drift_rows = true;
    drifting.drift << true;
    drifting.drift_rate_variance << 1e-4;
    drifting.drift_step = 1.0;
  }
  const Observation<2, 1>& observation(int j) const { return j == 3 ? drifting : Base::observation(j); }
  Observation<2, 1> drifting;
};
static_assert(HybridModel<OffsetModesWithADriftingOne>);

/// Pi(0) for OffsetModesWithADriftingOne: the drifting mode is entered from mode 0 (0.01) and
/// left for it (0.2).
Matrix<4, 4> drifting_one_transition() {
  return (Matrix<4, 4>() << 0.79, 0.1, 0.1, 0.01,  //
          0.3, 0.6, 0.1, 0.0,                       //
          0.3, 0.1, 0.6, 0.0,                       //
          0.2, 0.0, 0.0, 0.8)
      .finished();
}

TEST(Imm, RelabelKeepsADriftingModeTiedToItsModes) {
  // RelabelTransitionUpdateByHand's three modes and a fourth with a drifting row, entered from
  // mode 0 (onset 0.01) and left for it (0.2). The exchanges move the other modes' rows and
  // columns; the drifting mode's links stay with mode 0, whose diagonal takes up its onset, and
  // its persistence follows mode 0's.
  using Model = OffsetModesWithADriftingOne;
  const Matrix<4, 4> Pi0 = drifting_one_transition();
  Imm<Model> imm(Model(), modified_imm_options(), Pi0, Vector<4>(1.0, 0.0, 0.0, 0.0), Vector<2>(0.0, 1.0),
                 Covariance<2>::Zero());
  auto expect_transition = [&](const Matrix<4, 4>& expected) {
    EXPECT_LT((imm.transition() - expected).cwiseAbs().maxCoeff(), 1e-15) << imm.transition();
  };

  // y = -10: mode 2 recognised, Theta exchanges 0 and 2 (Pi1 of the three-mode case), but the
  // drifting mode still leaves for mode 0 and is entered from it (0.01): 0.6 - 0.01 = 0.59. Its
  // persistence keeps its ratio to mode 0's: 0.8 x 0.59 / 0.79.
  const double stay = 0.8 * 0.59 / 0.79;
  Matrix<4, 4> Pi1;
  Pi1 << 0.59, 0.1, 0.3, 0.01,  //
      0.1, 0.6, 0.3, 0.0,       //
      0.1, 0.1, 0.8, 0.0,       //
      1.0 - stay, 0.0, 0.0, stay;
  imm.step({}, Vector<1>::Constant(-10.0));
  ASSERT_EQ(imm.recognised_mode(), 2);
  expect_transition(Pi1);

  // y = 10: mode 1 recognised, 2 and 1 exchanged; no drifting link among them.
  Matrix<4, 4> Pi2;
  Pi2 << 0.59, 0.3, 0.1, 0.01,  //
      0.1, 0.8, 0.1, 0.0,       //
      0.1, 0.3, 0.6, 0.0,       //
      1.0 - stay, 0.0, 0.0, stay;
  imm.step({}, Vector<1>::Constant(10.0));
  ASSERT_EQ(imm.recognised_mode(), 1);
  expect_transition(Pi2);

  // y = 0: mode 0 recognised again, and Pi is Pi(0) again.
  imm.step({}, Vector<1>::Constant(0.0));
  ASSERT_EQ(imm.recognised_mode(), 0);
  expect_transition(Pi0);

  // A persistence too small to take up the onset is refused.
  Matrix<4, 4> thin = Pi0;
  thin.row(1) << 0.995, 0.005, 0.0, 0.0;
  EXPECT_THROW(Imm<Model>(Model(), modified_imm_options(), thin, Vector<4>(1.0, 0.0, 0.0, 0.0), Vector<2>(0.0, 1.0),
                          Covariance<2>::Zero()),
               std::invalid_argument);
}

TEST(Imm, ALikelihoodPenaltyLowersItsModesLogOddsByItself) {
  // One step from the same mu(0) and Pi: the drifting mode's log-odds against mode 0 fall by the
  // penalty, its log-likelihood too; the other modes' are untouched.
  using Model = OffsetModesWithADriftingOne;
  const Matrix<4, 4> Pi = drifting_one_transition();
  const Vector<4> mu0(0.7, 0.1, 0.1, 0.1);
  Model penalised;
  penalised.drifting.likelihood_penalty = 0.37;
  Imm<Model> plain(Model(), classic_imm_options(), Pi, mu0, Vector<2>(0.0, 1.0), Covariance<2>::Identity());
  Imm<Model> paying(penalised, classic_imm_options(), Pi, mu0, Vector<2>(0.0, 1.0), Covariance<2>::Identity());
  plain.step({}, Vector<1>::Constant(0.3));
  paying.step({}, Vector<1>::Constant(0.3));
  auto log_odds = [](const Imm<Model>& imm, int j) {
    return std::log(imm.mode_probabilities()[j] / imm.mode_probabilities()[0]);
  };
  EXPECT_NEAR(log_odds(paying, 3) - log_odds(plain, 3), -0.37, 1e-12);
  EXPECT_NEAR(paying.mode_log_likelihood(3) - plain.mode_log_likelihood(3), -0.37, 1e-12);
  for (const int j : {1, 2}) EXPECT_NEAR(log_odds(paying, j), log_odds(plain, j), 1e-12);
}

TEST(Imm, FixedAndDynamicSizesAgree) {
  // The same 12-state model through std::array/fixed-size and std::vector/Dynamic storage.
  // Eigen orders the floating-point operations of fixed and dynamic products differently, so
  // the results agree to rounding, not bit for bit.
  const auto modes = testing::random_linear_modes(12, 12, 4, 23);
  const Eigen::MatrixXd Pi = testing::sticky_transition(4, 0.9);
  const Eigen::Vector4d mu0(0.7, 0.1, 0.1, 0.1);
  Imm<BasicLinearJumpMarkovModel<12, 12, 4>> fixed(testing::fixed_size_model<12, 12, 4>(modes), classic_imm_options(),
                                                   Matrix<4, 4>(Pi), mu0, Vector<12>::Zero(), Covariance<12>::Identity());
  Imm<LinearJumpMarkovModel> dynamic(LinearJumpMarkovModel(modes), classic_imm_options(), Pi, mu0,
                                     Eigen::VectorXd::Zero(12), Eigen::MatrixXd::Identity(12, 12));
  double largest_difference = 0.0;
  for (const Eigen::VectorXd& y : testing::simulate_linear(modes, Pi, 500, 29)) {
    fixed.step({}, y);
    dynamic.step({}, y);
    largest_difference = std::max({largest_difference, (fixed.mode_probabilities() - dynamic.mode_probabilities()).cwiseAbs().maxCoeff(),
                                   (fixed.mean() - dynamic.mean()).cwiseAbs().maxCoeff() / (1.0 + dynamic.mean().cwiseAbs().maxCoeff()),
                                   (fixed.covariance() - dynamic.covariance()).cwiseAbs().maxCoeff() /
                                       dynamic.covariance().cwiseAbs().maxCoeff()});
  }
  EXPECT_LT(largest_difference, 1e-10);
}

TEST(Imm, RefusesArgumentsThatAreNotDistributions) {
  const LinearJumpMarkovModel model(std::vector{scalar_mode(1, 1, 0.5, 1), scalar_mode(1, 1, 2.0, 1)});
  const Eigen::MatrixXd good = Eigen::MatrixXd::Constant(2, 2, 0.5);
  Eigen::MatrixXd bad_row = good;
  bad_row(1, 1) = 0.6;
  const Eigen::MatrixXd P0 = Eigen::MatrixXd::Identity(1, 1);
  using Filter = Imm<LinearJumpMarkovModel>;
  EXPECT_THROW(Filter(model, classic_imm_options(), bad_row, Eigen::Vector2d(0.5, 0.5), scalar(0), P0), std::invalid_argument);
  EXPECT_THROW(Filter(model, classic_imm_options(), good, Eigen::Vector2d(-0.5, 1.5), scalar(0), P0), std::invalid_argument);
  EXPECT_THROW(Filter(model, classic_imm_options(), good, Eigen::Vector3d(0.2, 0.3, 0.5), scalar(0), P0), std::invalid_argument);
  EXPECT_THROW(Filter(model, classic_imm_options(), good, Eigen::Vector2d(0.5, 0.5), Eigen::VectorXd::Zero(2), P0),
               std::invalid_argument);
  // mu(0) need not be normalised: it is divided by its sum.
  const Filter imm(model, classic_imm_options(), good, Eigen::Vector2d(1.0, 3.0), scalar(0), P0);
  EXPECT_EQ(imm.mode_probabilities(), Eigen::Vector2d(0.25, 0.75));
}

}  // namespace
}  // namespace copterhealth::hybrid
