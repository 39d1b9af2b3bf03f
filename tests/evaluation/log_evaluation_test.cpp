// The log evaluation's stages (evaluation/log_evaluation.hpp) on a synthetic recorded flight: a
// vehicle hovering level at 10 m, its sensors at their usual rates with their nominal noise, and
// faults written into the readings. The real logs are tested in tests/io/px4_flight_test.cpp.
#include <gtest/gtest.h>

#include <cmath>

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/random.hpp"
#include "copterhealth/evaluation/log_evaluation.hpp"
#include "copterhealth/io/log_flight_csv.hpp"

namespace copterhealth::evaluation {
namespace {

using multicopter::RecordedFlight;
using namespace multicopter::imu;

constexpr double kG = 9.80665;
const Vector3 kHover(3.0, -2.0, -10.0);  // NED [m]
const Vector3 kField(0.21, 0.0, 0.42);    // body field at zero attitude [gauss]: heading 0

struct Faults {
  double gps_offset = 0.0;  // added to the GPS north position in [fault_start, fault_end) [m]
  double baro_offset = 0.0;  // added to the barometric altitude in the same window [m]
  double fault_start = 20.0, fault_end = 30.0;
};

/// 40 s of hover: IMU at 100 Hz, GPS at 5 Hz, barometer and magnetometer at 20 Hz, attitude at
/// 50 Hz, a position setpoint at 2 Hz equal to the hover point.
RecordedFlight hover_flight(const Faults& faults = {}, double duration = 40.0) {
  Random random(7);
  const auto noise = [&](double sigma) { return random.normal(Vector3(Vector3::Constant(sigma * sigma))); };
  RecordedFlight flight;
  flight.name = "synthetic";
  const auto in_fault = [&](double t) { return t >= faults.fault_start && t < faults.fault_end; };
  for (int i = 0; i <= static_cast<int>(duration * 100); ++i) {
    const double t = 100.0 + i * 0.01;  // a log's clock does not start at 0
    const Vector3 force = Vector3(0.0, 0.0, -kG) + noise(0.05);
    flight.imu.push_back({t, force, noise(0.002)});
    if (i % 20 == 10) {
      const Vector3 position = kHover + noise(0.3);
      RecordedFlight::Gps fix{t, position, noise(0.05), true, 0.6, 0.9, 0.2};
      if (in_fault(t - 100.0)) fix.position[0] += faults.gps_offset;
      flight.gps.push_back(fix);
    }
    if (i % 5 == 0) {
      const double baro = -kHover[2] + 0.3 * random.normal() + (in_fault(t - 100.0) ? faults.baro_offset : 0.0);
      flight.baro_altitude.push_back({t, baro});
      flight.magnetometer.push_back({t, kField + noise(0.003)});
    }
    if (i % 2 == 0) flight.attitude.push_back({t, Vector3::Zero()});
    if (i % 50 == 0) {
      flight.setpoint.push_back({t, kHover});
      flight.autopilot_position.push_back({t, kHover});
    }
  }
  return flight;
}

struct Evaluated {
  LogEvaluation evaluation;
  std::vector<LogStep> steps;
};

Evaluated evaluate(const RecordedFlight& flight, const LogEvaluationSettings& settings = {}) {
  Evaluated run;
  run.evaluation = evaluate_recorded_flight(flight, settings, [&](const LogStep& step) { run.steps.push_back(step); });
  return run;
}

/// The share of steps in [from, to) s after the start with status `status` recognised.
double share_recognised(const Evaluated& run, int status, double from, double to) {
  long steps = 0, recognised = 0;
  for (const LogStep& step : run.steps) {
    const double t = step.t - 100.0;
    if (t < from || t >= to) continue;
    ++steps;
    recognised += step.mode_id == status;
  }
  return steps ? static_cast<double>(recognised) / steps : 0.0;
}

TEST(LogCalibration, StartsAtTheFirstFixWithTheBarometerAndFieldOfTheStart) {
  const RecordedFlight flight = hover_flight();
  const LogCalibration calibration = calibrate(flight, {});
  // The first fix is at 100.1 s: the first IMU sample at or after it.
  EXPECT_EQ(calibration.first_imu, 10u);
  EXPECT_NEAR(calibration.model.nominal_dt, 0.01, 1e-12);
  EXPECT_EQ(calibration.x0.segment<3>(kPn), flight.gps.front().position);
  // p_D(0) is the fix's; the barometer's first reading maps onto it.
  EXPECT_DOUBLE_EQ(calibration.baro_offset - flight.baro_altitude[2].value, calibration.x0[kPd]);
  EXPECT_NEAR(calibration.mag_reference, kField.norm(), 0.01);
  EXPECT_EQ(calibration.notes.back(), "initial attitude: vehicle_attitude");
}

TEST(LogCalibration, RefusesAFlightWithoutASensorNamingIt) {
  RecordedFlight flight = hover_flight();
  flight.magnetometer.clear();
  try {
    calibrate(flight, {});
    FAIL() << "no magnetometer accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("magnetometer"), std::string::npos) << e.what();
  }
}

TEST(LogStepAssembler, EachStepCarriesTheReadingsThatArrivedSinceTheLast) {
  const RecordedFlight flight = hover_flight({}, 2.0);
  LogEvaluationSettings settings;
  settings.use_gps_accuracy = true;  // off by default
  const LogCalibration calibration = calibrate(flight, settings);
  LogStepAssembler assembler(flight, calibration, settings);
  LogReadings readings;
  long steps = 0, gps = 0, baro = 0, heading = 0;
  while (assembler.next(calibration.x0, readings)) {
    ++steps;
    EXPECT_NEAR(readings.u.dt, 0.01, 1e-9);
    gps += !std::isnan(readings.y[kGpsN]);
    baro += !std::isnan(readings.y[kBaroD]);
    heading += !std::isnan(readings.y[kHeading]);
    if (!std::isnan(readings.y[kGpsN])) {
      ASSERT_NE(readings.gps, nullptr);
      EXPECT_EQ(readings.gps->t, readings.t);
      EXPECT_NEAR(readings.y[kGpsAccuracy], std::log(0.6 / 0.7), 1e-12);
    }
    if (!std::isnan(readings.y[kHeading])) {
      EXPECT_NEAR(readings.y[kHeading], 0.0, 0.05);
    }
    // Sensors that report on time, with fresh values, and no receiver reports: nothing to report.
    EXPECT_TRUE(std::isnan(readings.y[kGpsReport]) && std::isnan(readings.y[kBaroReport]) &&
                std::isnan(readings.y[kMagReport]));
  }
  // 100.10 .. 102.00 s: 191 IMU samples. Readings before the start initialised the filter and
  // are not steps' readings; those from the start on are: the fixes at 100.1, 100.3 .. 101.9 s,
  // the barometer and magnetometer every 0.05 s from 100.1 s.
  EXPECT_EQ(steps, 191);
  EXPECT_EQ(gps, 10);
  EXPECT_EQ(baro, 39);
  EXPECT_EQ(heading, 39);
  EXPECT_DOUBLE_EQ(assembler.last_time(), flight.imu.back().t);
}

TEST(LogReference, FollowsTheSetpointElseTheAutopilotElseTheStart) {
  RecordedFlight flight = hover_flight({}, 4.0);
  flight.setpoint.resize(2);            // setpoints until 100.5 s only
  flight.autopilot_position.resize(4);  // the autopilot's estimate until 101.5 s
  LogEvaluationSettings settings;
  const LogCalibration calibration = calibrate(flight, settings);
  LogReference reference(flight, calibration, settings);
  std::string sources;
  reference.advance(101.0);
  EXPECT_EQ(reference.centre(sources), kHover);
  EXPECT_EQ(sources, "SSS");
  reference.advance(102.0);  // the setpoint is 1.5 s old
  EXPECT_EQ(reference.centre(sources), kHover);
  EXPECT_EQ(sources, "AAA");
  reference.advance(103.0);
  EXPECT_EQ(reference.centre(sources), calibration.x0.segment<3>(kPn));
  EXPECT_EQ(sources, "HHH");
  settings.health_set.centre = health::CentreSource::autopilot;
  LogReference autopilot(flight, calibration, settings);
  autopilot.advance(101.0);
  autopilot.centre(sources);
  EXPECT_EQ(sources, "AAA");
}

TEST(LogEvaluation, CleanHoverIsHealthyInsideItsHealthSet) {
  const Evaluated run = evaluate(hover_flight());
  const LogSummary& summary = run.evaluation.summary;
  ASSERT_EQ(summary.steps, static_cast<long>(run.steps.size()));
  EXPECT_EQ(summary.steps, 3991);
  EXPECT_GT(summary.time_fraction_recognised[1], 0.99);
  EXPECT_GT(summary.mean_H, 0.99);
  double shares = 0.0, probabilities = 0.0;
  for (double share : summary.time_fraction_recognised) shares += share;
  for (double mu : summary.mean_mu) probabilities += mu;
  EXPECT_NEAR(shares, 1.0, 1e-12);
  EXPECT_NEAR(probabilities, 1.0, 1e-9);
  EXPECT_EQ(summary.reference_sources, "SSS 100%");
  // The windows tile the evaluated time: 39.9 s in 5 s windows, the last one partial.
  ASSERT_EQ(run.evaluation.interval_health.size(), 8u);
  EXPECT_GT(run.evaluation.interval_health.front().health, 0.99);
  for (const LogStep& step : run.steps) {
    EXPECT_GE(step.H, 0.0);
    EXPECT_LE(step.H, 1.0);
  }
  // No test ratio near its gate on clean data.
  for (double largest : summary.max_test_ratio) EXPECT_LT(largest, 1.0);
}

TEST(LogEvaluation, AGpsJumpIsAGpsAnomalyAndItsTestRatioPassesTheGate) {
  Faults faults;
  faults.gps_offset = 15.0;
  const Evaluated run = evaluate(hover_flight(faults));
  EXPECT_GT(share_recognised(run, 2, 21.0, 30.0), 0.9);
  EXPECT_GT(share_recognised(run, 1, 35.0, 40.0), 0.9);
  EXPECT_GT(run.evaluation.summary.max_test_ratio[0], 1.0);  // gps_pos
  EXPECT_LT(run.evaluation.summary.max_test_ratio[3], 1.0);  // baro
}

TEST(LogEvaluation, ABarometerJumpIsABarometerAnomaly) {
  Faults faults;
  faults.baro_offset = 12.0;
  const Evaluated run = evaluate(hover_flight(faults));
  EXPECT_GT(share_recognised(run, 3, 21.0, 30.0), 0.9);
  EXPECT_LT(share_recognised(run, 2, 0.0, 40.0), 0.01);
}

TEST(LogEvaluation, TheSummaryAgreesWithItsSteps) {
  Faults faults;
  faults.gps_offset = 15.0;
  const Evaluated run = evaluate(hover_flight(faults));
  const LogSummary& summary = run.evaluation.summary;
  double H = 0.0;
  std::array<long, multicopter::kHealthStatusCount + 1> recognised{};
  TestRatios largest{};
  for (const LogStep& step : run.steps) {
    H += step.H;
    ++recognised[static_cast<std::size_t>(step.mode_id)];
    for (int r = 0; r < kTestRatioCount; ++r)
      if (!std::isnan(step.test_ratio[r])) largest[r] = std::max(largest[r], step.test_ratio[r]);
  }
  const double n = static_cast<double>(run.steps.size());
  EXPECT_DOUBLE_EQ(summary.mean_H, H / n);
  for (std::size_t s = 0; s < recognised.size(); ++s) EXPECT_DOUBLE_EQ(summary.time_fraction_recognised[s], recognised[s] / n);
  EXPECT_EQ(summary.max_test_ratio, largest);
  EXPECT_DOUBLE_EQ(summary.t_start, run.steps.front().t);
  EXPECT_DOUBLE_EQ(summary.t_end, run.steps.back().t);
}

TEST(LogSettings, ImpossibleValuesAreRefusedNamingTheKey) {
  const std::vector<std::string> refused = {
      "health.eps=0", "health.eps=-2", "health.window=0", "max_step=0", "max_step=1e-5", "setpoint_max_age=-1",
      "model.g=0", "model.accel_noise=-0.1", "model.baro_std=0", "model.mag_strength_std=0",
      "model.gps_eph_nominal=0", "model.gps_accuracy_log_std=0", "model.anomaly_onset_rate=-1",
      "model.initial_healthy_probability=0", "model.initial_healthy_probability=1.5",
      "estimator.recognition_threshold=0", "estimator.recognition_threshold=2", "gates.baro=0",
      "declination_deg=181", "mag_reference_samples=0", "use_mag_strength=2", "health.region=sphere",
      "health.centre=mission", "estimator.policy=ignore", "health.eps=nan", "health.eps=1e999", "health.eps="};
  for (const std::string& assignment : refused) {
    LogEvaluationSettings settings;
    try {
      io::apply_log_setting(settings, assignment);
      ADD_FAILURE() << assignment << " was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--set " + assignment.substr(0, assignment.find('='))) << assignment;
    }
  }
  LogEvaluationSettings settings;
  for (const char* accepted : {"health.eps=5", "max_step=1e-4", "model.accel_noise=0", "setpoint_max_age=0",
                               "model.initial_healthy_probability=1", "declination_deg=-180", "health.centre=autopilot"})
    EXPECT_NO_THROW(io::apply_log_setting(settings, accepted)) << accepted;
  EXPECT_EQ(settings.health_set.eps, 5.0);
  EXPECT_EQ(settings.max_step, 1e-4);
  EXPECT_EQ(settings.health_set.centre, health::CentreSource::autopilot);
  EXPECT_FALSE(settings.input_noise_from_log);  // setting a noise turns its estimate from the log off
}

}  // namespace
}  // namespace copterhealth::evaluation
