// The estimators against the simulator's ground truth:
// - the EKF is consistent on healthy flight: its normalised estimation error squared (NEES)
//   averaged over independent runs stays within the chi-square bounds (Bar-Shalom, Li &
//   Kirubarajan, "Estimation with Applications to Tracking and Navigation", section 5.4.2);
// - every anomaly injected into the paper scenario raises the probability of its own status;
// - probabilities and covariances stay valid over the whole paper scenario;
// - the observation policies that score the full measurement space do not depend on units.
#include <gtest/gtest.h>

#include <cstdio>

#include <Eigen/Cholesky>
#include <boost/math/distributions/chi_squared.hpp>

#include "copterhealth/core/angle.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/estimator_observers.hpp"
#include "copterhealth/multicopter/observers.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::multicopter {
namespace {

/// The paper's vehicle, noises and mission with no anomaly.
Scenario healthy_flight(double duration) {
  Scenario scenario = io::load_scenario("paper");
  scenario.anomalies.clear();
  scenario.duration = duration;
  return scenario;
}

/// NEES e^T P^-1 e of one snapshot against the truth (angles wrapped).
double nees(const EstimateSnapshot& snapshot, const State& truth) {
  State error = truth - snapshot.mean;
  for (const int row : {kPhi, kTheta, kPsi}) error[row] = wrap_to_pi(error[row]);
  return error.dot(snapshot.covariance.llt().solve(error));
}

/// Per step k, the NEES averaged over `runs` independent flights of `observer_name`.
std::vector<double> ensemble_nees(const std::string& observer_name, int runs, const Scenario& scenario) {
  std::vector<double> average(static_cast<std::size_t>(scenario.step_count()), 0.0);
  for (int run = 0; run < runs; ++run) {
    const auto observer = make_observer(observer_name, scenario);
    EstimateSnapshot snapshot;
    simulate(scenario, 1000 + static_cast<std::uint64_t>(run), *observer,
             [&](const StepRecord& record, const Observer& o) {
               o.snapshot(snapshot);
               average[static_cast<std::size_t>(record.k - 1)] += nees(snapshot, record.truth) / runs;
             });
  }
  return average;
}

// M runs x n = 12 states: M * average NEES ~ chi2(M n) at every step if the filter is consistent.
// Two-sided 99 % bounds, so about 1 % of the steps fall outside by chance; we allow 3 %. The
// overall mean over all steps and runs must be within 5 % of n.
void expect_consistent(const std::string& observer_name) {
  constexpr int kRuns = 24;
  const Scenario scenario = healthy_flight(20.0);
  const std::vector<double> average = ensemble_nees(observer_name, kRuns, scenario);
  const boost::math::chi_squared chi2(kRuns * kStateDim);
  const double lower = boost::math::quantile(chi2, 0.005) / kRuns;
  const double upper = boost::math::quantile(chi2, 0.995) / kRuns;
  int outside = 0;
  double sum = 0.0;
  for (const double value : average) {
    outside += value < lower || value > upper;
    sum += value;
  }
  const double share_outside = static_cast<double>(outside) / static_cast<double>(average.size());
  const double mean = sum / static_cast<double>(average.size());
  std::printf("NEES %s: mean %.3f, %.4f of steps outside [%.3f, %.3f]\n", observer_name.c_str(), mean, share_outside, lower, upper);
  EXPECT_LT(share_outside, 0.03) << "bounds [" << lower << ", " << upper << "], mean NEES " << mean;
  EXPECT_NEAR(mean, kStateDim, 0.05 * kStateDim);
}

TEST(EstimatorConsistency, EkfNeesWithinChiSquareBoundsOnHealthyFlight) { expect_consistent("ekf"); }

// On healthy data the IMM's fused estimate must be as consistent as the EKF's: its anomaly modes
// carry little weight and their estimates stay close to the healthy one.
TEST(EstimatorConsistency, ModifiedImmNeesWithinChiSquareBoundsOnHealthyFlight) {
  expect_consistent("modified_imm");
}

// The NEES check can fail: a filter told the noise is 4x smaller than it is (covariance 16x too
// small) must land far outside the bounds.
TEST(EstimatorConsistency, NeesDetectsAnOverconfidentFilter) {
  Scenario scenario = healthy_flight(5.0);
  const Scenario truth_scenario = scenario;
  scenario.measurement_std = {0.025, 0.0125, 0.0025, 0.0025};
  scenario.process_std = {0.25e-3, 0.25e-2, 0.25e-3, 0.25e-2};
  // Fly the truth with the real noises but filter with the overconfident model.
  const auto observer = make_observer("ekf", scenario);
  EstimateSnapshot snapshot;
  double sum = 0.0;
  simulate(truth_scenario, 7, *observer, [&](const StepRecord& record, const Observer& o) {
    o.snapshot(snapshot);
    sum += nees(snapshot, record.truth);
  });
  EXPECT_GT(sum / static_cast<double>(scenario.step_count()), 5.0 * kStateDim);
}

/// Mean probability of each status over the steps of each anomaly, and over the healthy steps.
struct StatusResponse {
  std::vector<Vector<kHealthStatusCount>> per_anomaly;
  Vector<kHealthStatusCount> healthy = Vector<kHealthStatusCount>::Zero();
};

StatusResponse status_response(const std::string& observer_name, bool stuck_branch) {
  const Scenario scenario =
      io::load_scenario("paper", {{"estimator.stuck_branch", stuck_branch ? "true" : "false"}});
  StatusResponse response;
  response.per_anomaly.assign(scenario.anomalies.size(), Vector<kHealthStatusCount>::Zero());
  std::vector<int> counts(scenario.anomalies.size(), 0);
  int healthy_steps = 0;
  const auto observer = make_observer(observer_name, scenario);
  EstimateSnapshot snapshot;
  simulate(scenario, 1, *observer, [&](const StepRecord& record, const Observer& o) {
    o.snapshot(snapshot);
    if (record.anomaly == nullptr) {
      response.healthy += snapshot.statuses->probabilities;
      ++healthy_steps;
      return;
    }
    const auto i = static_cast<std::size_t>(record.anomaly - scenario.anomalies.data());
    response.per_anomaly[i] += snapshot.statuses->probabilities;
    ++counts[i];
  });
  for (std::size_t i = 0; i < counts.size(); ++i) response.per_anomaly[i] /= counts[i];
  response.healthy /= healthy_steps;
  return response;
}

// Each anomaly of Table 5 makes its own status the most probable one, on average over its
// interval, and far more probable than on healthy steps. Without the stuck branch the lost
// sensors are invisible (docs/stuck-sensors.md, StuckBranch tests), so they are left out.
void expect_each_anomaly_raises_its_status(const std::string& observer_name, bool stuck_branch) {
  const Scenario scenario = io::load_scenario("paper");
  const StatusResponse response = status_response(observer_name, stuck_branch);
  for (std::size_t i = 0; i < scenario.anomalies.size(); ++i) {
    const Anomaly& anomaly = scenario.anomalies[i];
    if (!stuck_branch && anomaly.kind == AnomalyKind::lost) continue;
    const int own = static_cast<int>(status_of(anomaly.sensor)) - 1;
    const auto& mean = response.per_anomaly[i];
    SCOPED_TRACE(anomaly_label(&anomaly) + " at " + std::to_string(anomaly.start) + " s");
    int most_probable = 0;
    mean.maxCoeff(&most_probable);
    EXPECT_EQ(most_probable, own) << mean.transpose();
    EXPECT_GT(mean[own], 0.5);
    EXPECT_GT(mean[own], 20.0 * response.healthy[own]);
  }
}

TEST(EstimatorResponse, EachAnomalyRaisesItsOwnStatusModifiedImm) {
  expect_each_anomaly_raises_its_status("modified_imm", true);
}

TEST(EstimatorResponse, EachAnomalyRaisesItsOwnStatusClassicImm) {
  expect_each_anomaly_raises_its_status("classic_imm", true);
}

TEST(EstimatorResponse, EachVisibleAnomalyRaisesItsOwnStatusWithThePapersFourModes) {
  expect_each_anomaly_raises_its_status("modified_imm", false);
  expect_each_anomaly_raises_its_status("classic_imm", false);
}

/// Symmetric (to rounding) and positive definite.
bool symmetric_positive_definite(const StateCovariance& P) {
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * P.cwiseAbs().maxCoeff()) return false;
  return Eigen::LLT<StateCovariance>(P).info() == Eigen::Success;
}

// Over the whole paper scenario (16 000 steps, every anomaly of Table 5), for the classic and
// the modified IMM with and without the stuck branch: the mode probabilities stay in [0, 1] and
// sum to 1, every mode-matched covariance and the fused one stay symmetric positive definite,
// and the fused estimate is Table 2 step 4 with every term, those the IMM leaves out for their
// negligible weight (hybrid::kNegligibleWeight) included, to rounding.
template <class Model>
void expect_valid_over_paper_scenario(bool modified) {
  const Scenario scenario = io::load_scenario(
      "paper", {{"estimator.stuck_branch", Model::kModeCount > kHealthStatusCount ? "true" : "false"}});
  ImmObserver<Model> observer(scenario, modified ? modified_imm_options(scenario) : classic_imm_options(scenario),
                              "under test");
  long bad_probabilities = 0, bad_covariances = 0, bad_fusions = 0, negligible_steps = 0;
  simulate(scenario, 1, observer, [&](const StepRecord&, const Observer&) {
    const auto& filter = observer.filter();
    const auto& mu = filter.mode_probabilities();
    State x = State::Zero();
    for (int j = 0; j < Model::kModeCount; ++j) x += mu[j] * filter.mode_mean(j);
    StateCovariance P = StateCovariance::Zero();
    for (int j = 0; j < Model::kModeCount; ++j) {
      const State spread = filter.mode_mean(j) - x;
      P += mu[j] * (filter.mode_covariance(j) + spread * spread.transpose());
    }
    if ((x - filter.mean()).cwiseAbs().maxCoeff() > 1e-13 * (1.0 + x.cwiseAbs().maxCoeff()) ||
        (P - filter.covariance()).cwiseAbs().maxCoeff() > 1e-13 * P.cwiseAbs().maxCoeff())
      ++bad_fusions;
    if (mu.minCoeff() < hybrid::kNegligibleWeight) ++negligible_steps;
    if (std::abs(mu.sum() - 1.0) > 1e-9 || mu.minCoeff() < 0.0 || mu.maxCoeff() > 1.0) ++bad_probabilities;
    for (int j = 0; j < Model::kModeCount; ++j)
      if (!symmetric_positive_definite(filter.mode_covariance(j))) ++bad_covariances;
    if (!symmetric_positive_definite(filter.covariance())) ++bad_covariances;
  });
  EXPECT_EQ(bad_probabilities, 0);
  EXPECT_EQ(bad_covariances, 0);
  EXPECT_EQ(bad_fusions, 0);
  // The stuck modes sit at the probability floor most of the flight: the shortcut is taken.
  if (Model::kModeCount > kHealthStatusCount) {
    EXPECT_GT(negligible_steps, 1000);
  }
  std::printf("%d modes, %s IMM: %ld of 16000 steps with a negligible weight in the fusion\n", Model::kModeCount,
              modified ? "modified" : "classic", negligible_steps);
}

TEST(EstimatorInvariants, ProbabilitiesAndCovariancesValidOverThePaperScenario) {
  expect_valid_over_paper_scenario<ShsModel>(false);
  expect_valid_over_paper_scenario<ShsModel>(true);
  expect_valid_over_paper_scenario<StuckAwareShsModel>(false);
  expect_valid_over_paper_scenario<StuckAwareShsModel>(true);
}

/// The status probabilities of every step of the first `duration` seconds of the paper
/// scenario, with the estimators' measurement rows in `units`.
std::vector<Vector<kHealthStatusCount>> status_probabilities(const std::string& policy, const std::string& units,
                                                              double duration) {
  Scenario scenario = io::load_scenario(
      "paper", {{"estimator.policy", policy}, {"estimator.measurement_units", units}});
  scenario.duration = duration;
  std::vector<Vector<kHealthStatusCount>> probabilities;
  const auto observer = make_observer("modified_imm", scenario);
  EstimateSnapshot snapshot;
  simulate(scenario, 1, *observer, [&](const StepRecord&, const Observer& o) {
    o.snapshot(snapshot);
    probabilities.push_back(snapshot.statuses->probabilities);
  });
  return probabilities;
}

double largest_difference(const std::vector<Vector<kHealthStatusCount>>& a,
                          const std::vector<Vector<kHealthStatusCount>>& b) {
  double largest = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) largest = std::max(largest, (a[k] - b[k]).cwiseAbs().maxCoeff());
  return largest;
}

// docs/imm.md, "Units": a likelihood over the full measurement space (inflate, discard) does
// not depend on the units the rows are expressed in, the paper's reduced-dimension one (drop)
// does. 30 s of the paper scenario cover its first GPS noise and drift anomalies.
TEST(ObservationPolicy, InflateAndDiscardDoNotDependOnUnitsDropDoes) {
  constexpr double kDuration = 30.0;
  for (const std::string policy : {"inflate", "discard"}) {
    SCOPED_TRACE(policy);
    EXPECT_LT(largest_difference(status_probabilities(policy, "si", kDuration),
                                 status_probabilities(policy, "cm-deg", kDuration)),
              1e-6);
  }
  EXPECT_GT(largest_difference(status_probabilities("drop", "si", kDuration),
                               status_probabilities("drop", "cm-deg", kDuration)),
            0.5);
}

}  // namespace
}  // namespace copterhealth::multicopter
