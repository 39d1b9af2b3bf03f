#include "copterhealth/multicopter/dynamics.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "copterhealth/core/random.hpp"
#include "support/finite_difference.hpp"

namespace copterhealth::multicopter {
namespace {

State random_state(Random& rng) {
  State x;
  for (int i = 0; i < kStateDim; ++i) x[i] = rng.normal();
  attitude(x) *= 0.5;  // roll and pitch well inside (-pi/2, pi/2), where eq. (1) is defined
  return x;
}

Input random_input(Random& rng) {
  const VehicleParameters vehicle;
  return Input{vehicle.mass * vehicle.g * (1.0 + 0.3 * rng.normal()), 0.1 * rng.normal(),
               0.1 * rng.normal(), 0.1 * rng.normal()};
}

TEST(Dynamics, HoverIsAnEquilibrium) {
  const VehicleParameters vehicle;
  State x = State::Zero();
  position(x) << 1.0, -2.0, -5.0;
  const Input hover{vehicle.mass * vehicle.g, 0.0, 0.0, 0.0};
  EXPECT_EQ(dynamics(vehicle, x, hover), State::Zero());
}

TEST(Dynamics, MatchesEquationOneAtAHandPoint) {
  // phi = 0, theta = 0.1, psi = 0: vx' = -uz sin(theta) / m, vz' = -uz cos(theta) / m + g.
  const VehicleParameters vehicle;
  State x = State::Zero();
  x[kTheta] = 0.1;
  x[kWtheta] = 0.2;
  x[kWpsi] = 0.3;
  const Input u{15.0, 0.01, 0.02, 0.03};
  const State xdot = dynamics(vehicle, x, u);
  EXPECT_NEAR(xdot[kVx], -15.0 * std::sin(0.1) / vehicle.mass, 1e-15);
  EXPECT_NEAR(xdot[kVy], 0.0, 1e-15);
  EXPECT_NEAR(xdot[kVz], -15.0 * std::cos(0.1) / vehicle.mass + vehicle.g, 1e-14);
  EXPECT_NEAR(xdot[kPhi], std::tan(0.1) * 0.3, 1e-15);
  EXPECT_NEAR(xdot[kTheta], 0.2, 1e-15);
  EXPECT_NEAR(xdot[kPsi], 0.3 / std::cos(0.1), 1e-15);
  EXPECT_NEAR(xdot[kWphi], (vehicle.Jy - vehicle.Jz) * 0.3 * 0.2 / vehicle.Jx + 0.01 / vehicle.Jx, 1e-14);
  EXPECT_NEAR(xdot[kWtheta], 0.02 / vehicle.Jy, 1e-14);
  EXPECT_NEAR(xdot[kWpsi], 0.03 / vehicle.Jz, 1e-14);
}

TEST(Dynamics, JacobianMatchesFiniteDifferencesAtRandomStates) {
  const VehicleParameters vehicle;
  Random rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const State x = random_state(rng);
    const Input u = random_input(rng);
    const auto numeric = testing::numerical_jacobian(
        [&](const State& s) { return dynamics(vehicle, s, u); }, x);
    ASSERT_TRUE(testing::jacobians_agree(dynamics_jacobian(vehicle, x, u), numeric)) << "trial " << trial;
  }
}

TEST(Dynamics, JacobianPatternIsWhereTheEulerStepJacobianCanBeNonzero) {
  const VehicleParameters vehicle;
  const double T = 0.01;
  Random rng(7);
  std::array<std::array<bool, kStateDim>, kStateDim> seen_nonzero{};
  for (int trial = 0; trial < 200; ++trial) {
    const State x = random_state(rng);
    const Input u = random_input(rng);
    const StateJacobian A = euler_step_jacobian(vehicle, T, x, u);
    // An independent look at the same structure: finite differences of the step itself.
    const auto numeric = testing::numerical_jacobian([&](const State& s) { return euler_step(vehicle, T, s, u); }, x);
    for (int r = 0; r < kStateDim; ++r)
      for (int c = 0; c < kStateDim; ++c) {
        if (kEulerStepJacobianPattern[r][c]) {
          seen_nonzero[r][c] = seen_nonzero[r][c] || A(r, c) != 0.0;
          continue;
        }
        ASSERT_EQ(A(r, c), 0.0) << "trial " << trial << ", entry " << r << " " << c;
        ASSERT_LT(std::abs(numeric(r, c)), 1e-9) << "trial " << trial << ", entry " << r << " " << c;
      }
  }
  for (int r = 0; r < kStateDim; ++r)
    for (int c = 0; c < kStateDim; ++c)
      EXPECT_EQ(seen_nonzero[r][c], kEulerStepJacobianPattern[r][c]) << "entry " << r << " " << c;
}

TEST(Dynamics, EulerStepJacobianMatchesFiniteDifferences) {
  const VehicleParameters vehicle;
  Random rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const State x = random_state(rng);
    const Input u = random_input(rng);
    const auto numeric = testing::numerical_jacobian(
        [&](const State& s) { return euler_step(vehicle, 0.01, s, u); }, x);
    ASSERT_TRUE(testing::jacobians_agree(euler_step_jacobian(vehicle, 0.01, x, u), numeric)) << "trial " << trial;
  }
}

TEST(Dynamics, EulerStepIsEquationFour) {
  const VehicleParameters vehicle;
  Random rng(3);
  const State x = random_state(rng);
  const Input u = random_input(rng);
  const State expected = x + 0.01 * dynamics(vehicle, x, u);
  EXPECT_TRUE(euler_step(vehicle, 0.01, x, u).isApprox(expected, 1e-15));
}

TEST(Dynamics, StepWithJacobianGivesTheSameValuesAsTheTwoCalls) {
  // Bit for bit in the portable build. Where the compiler may fuse a * b + c into one rounding
  // (FMA, as -DCOPTERHEALTH_NATIVE=ON gives on CPUs that have it), it fuses the two code paths
  // differently: there they agree up to rounding.
#ifdef __FMA__
  constexpr double kRounding = 1e-14;
#else
  constexpr double kRounding = 0.0;
#endif
  const VehicleParameters vehicle;
  Random rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const State x = random_state(rng);
    const Input u = random_input(rng);
    StateJacobian A = StateJacobian::Constant(7.0);  // every entry must be overwritten
    const State next = euler_step_with_jacobian(vehicle, 0.01, x, u, A);
    const State expected_next = euler_step(vehicle, 0.01, x, u);
    const StateJacobian expected_A = euler_step_jacobian(vehicle, 0.01, x, u);
    ASSERT_LE((next - expected_next).cwiseAbs().maxCoeff(), kRounding * expected_next.cwiseAbs().maxCoeff())
        << "trial " << trial << "\n" << next.transpose() << "\n" << expected_next.transpose();
    ASSERT_LE((A - expected_A).cwiseAbs().maxCoeff(), kRounding * expected_A.cwiseAbs().maxCoeff())
        << "trial " << trial << "\n" << A << "\n\n" << expected_A;
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
