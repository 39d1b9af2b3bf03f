#include "copterhealth/multicopter/controller.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "copterhealth/core/angle.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace copterhealth::multicopter {
namespace {

/// The paper scenario with no noise and no anomaly: the controller and the plant alone.
Scenario noiseless_hover() {
  Scenario scenario = io::load_scenario("paper");
  scenario.process_std = {0, 0, 0, 0};
  scenario.measurement_std = {0, 0, 0, 0};
  scenario.anomalies.clear();
  return scenario;
}

TEST(Controller, AtTheSetpointWithNoNoiseTheStateDoesNotMove) {
  const Scenario scenario = noiseless_hover();
  IdealObserver observer;
  long steps = 0;
  simulate(scenario, 1, observer, [&](const StepRecord& step, const Observer&) {
    ++steps;
    ASSERT_EQ(step.truth, scenario.initial_state) << "moved at step " << step.k;
  });
  EXPECT_EQ(steps, 16000);
}

TEST(Controller, EachLoopSettlesFromAnOffsetStartAndStays) {
  Scenario scenario = noiseless_hover();
  scenario.duration = 40.0;
  position(scenario.initial_state) << 1.0, -1.5, -4.0;  // 1 m, 1.5 m and 1 m off the setpoint
  scenario.initial_state[kPsi] = 0.4;                     // 0.4 rad off in yaw
  IdealObserver observer;
  const Vector3 target = scenario.mission.front().position;
  double worst_late_error[4] = {0, 0, 0, 0};
  double initial_error[4] = {1.0, 1.5, 1.0, 0.4};
  simulate(scenario, 1, observer, [&](const StepRecord& step, const Observer&) {
    if (step.t < 30.0) return;  // settled after 30 s; check the last 10 s
    for (int axis = 0; axis < 3; ++axis)
      worst_late_error[axis] = std::max(worst_late_error[axis], std::abs(step.truth[kPx + axis] - target[axis]));
    worst_late_error[3] = std::max(worst_late_error[3], std::abs(step.truth[kPsi]));
  });
  for (int loop = 0; loop < 4; ++loop) {
    EXPECT_LT(worst_late_error[loop], 1e-3 * initial_error[loop]) << "loop " << loop;
  }
}

TEST(Controller, AttitudeTargetsOfEquationThreeAtZeroYaw) {
  // At psi = 0, theta_d = (Kp ex + Kd vx)/g and phi_d = -(Kp ey + Kd vy)/g; with the attitude
  // at its target and no rates, the moments vanish and only the thrust acts.
  const VehicleParameters vehicle;
  const ControllerGains gains;
  State x = State::Zero();
  position(x) << 0.2, -0.1, -5.0;
  velocity(x) << 0.05, 0.02, 0.0;
  const double theta_d = (gains.kpa[0] * 0.2 + gains.kda[0] * 0.05) / vehicle.g;
  const double phi_d = -(gains.kpa[1] * -0.1 + gains.kda[1] * 0.02) / vehicle.g;
  x[kTheta] = theta_d;
  x[kPhi] = phi_d;
  const Input u = control(vehicle, gains, x, {Vector3(0, 0, -5), 0.0});
  EXPECT_NEAR(u[kUphi], 0.0, 1e-15);
  EXPECT_NEAR(u[kUtheta], 0.0, 1e-15);
  EXPECT_NEAR(u[kUz], vehicle.mass * vehicle.g, 1e-12);
}

TEST(Controller, YawErrorTakesTheShortWay) {
  const VehicleParameters vehicle;
  const ControllerGains gains;
  State x = State::Zero();
  x[kPsi] = std::numbers::pi - 0.1;                            // just short of +pi
  const Input u = control(vehicle, gains, x, {Vector3(0, 0, -5), -std::numbers::pi + 0.1});  // just past -pi
  EXPECT_NEAR(u[kUpsi], gains.kppsi * 0.2, 1e-12);            // +0.2 rad, not -6.08 rad
  EXPECT_NEAR(wrap_to_pi(3 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_to_pi(-std::numbers::pi), std::numbers::pi, 1e-12);
}

TEST(Angle, WrapsIntoHalfATurnEitherSideInAnyUnit) {
  EXPECT_DOUBLE_EQ(wrap_angle(190.0, 360.0), -170.0);
  EXPECT_DOUBLE_EQ(wrap_angle(-180.0, 360.0), 180.0);
  EXPECT_DOUBLE_EQ(wrap_angle(725.0, 360.0), 5.0);
  EXPECT_DOUBLE_EQ(wrap_angle(-0.25, 360.0), -0.25);
}

TEST(Angle, WrapIsTheRemainderMovedIntoTheHalfOpenRange) {
  // The definition, against which the in-range shortcut is checked bit for bit: angles in
  // range, at and next to both ends, and beyond, in radians and degrees.
  for (const double full_turn : {2.0 * std::numbers::pi, 360.0}) {
    const double half = 0.5 * full_turn;
    std::vector<double> angles = {0.0, -0.0, half, -half, 1.5 * full_turn, -2.5 * full_turn, 1e-300, -1e-300,
                                  std::nextafter(half, 0.0), std::nextafter(half, 2.0 * half),
                                  std::nextafter(-half, 0.0), std::nextafter(-half, -2.0 * half)};
    for (int i = -2000; i <= 2000; ++i) angles.push_back(i * 0.00137 * full_turn);
    for (const double angle : angles) {
      double expected = std::remainder(angle, full_turn);
      if (expected <= -half) expected += full_turn;
      EXPECT_EQ(std::bit_cast<std::uint64_t>(wrap_angle(angle, full_turn)), std::bit_cast<std::uint64_t>(expected))
          << angle << " in a turn of " << full_turn;
    }
    EXPECT_TRUE(std::isnan(wrap_angle(std::numeric_limits<double>::quiet_NaN(), full_turn)));
  }
}

}  // namespace
}  // namespace copterhealth::multicopter
