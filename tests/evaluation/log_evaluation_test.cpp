// The log evaluation's stages (evaluation/log_evaluation.hpp) on a synthetic recorded flight: a
// vehicle hovering level at 10 m, its sensors at their usual rates with their nominal noise, and
// faults written into the readings. The real logs are tested in tests/io/px4_flight_test.cpp.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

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
  double gps_noise = 0.0;    // std of white noise added to the GPS positions there [m]
  double height_drift = 0.0;  // [m/s] GPS and barometric heights rising at this rate there
  double satellites = 12;    // the receiver's satellites used there
  bool gps_dropout = false, baro_stuck = false;
  double heading_noise = 0.0;  // [rad] the magnetometer turned about z by white noise there
  double fault_start = 20.0, fault_end = 30.0;
  /// A downward range finder at 10 Hz (0.05 m noise) over flat ground at p_D = 0, and what
  /// happens to it: one reading `range_spike` m long at range_spike_t, and the ground raised by
  /// `terrain_step` m from fault_start on.
  bool range_finder = false;
  double range_spike = 0.0, range_spike_t = 15.0, terrain_step = 0.0;
  /// A steady horizontal velocity instead of the hover [m/s], and the receiver's latency: a fix
  /// logged at t is the position at t - gps_latency [s].
  Vector3 velocity = Vector3::Zero();
  double gps_latency = 0.0;
};

/// 40 s of hover: IMU at 100 Hz, GPS at 5 Hz, barometer and magnetometer at 20 Hz, attitude at
/// 50 Hz, a position setpoint at 2 Hz equal to the hover point.
RecordedFlight hover_flight(const Faults& faults = {}, double duration = 40.0) {
  Random random(7);
  const auto noise = [&](double sigma) { return random.normal(Vector3(Vector3::Constant(sigma * sigma))); };
  RecordedFlight flight;
  flight.name = "synthetic";
  const auto in_fault = [&](double t) { return t >= faults.fault_start && t < faults.fault_end; };
  // The receiver's position error: 0.3 m per axis, correlated over 10 s (first order, as a
  // receiver's error wanders rather than jumps from fix to fix).
  Vector3 gps_error = noise(0.3);
  for (int i = 0; i <= static_cast<int>(duration * 100); ++i) {
    const double t = 100.0 + i * 0.01;  // a log's clock does not start at 0
    const Vector3 force = Vector3(0.0, 0.0, -kG) + noise(0.05);
    flight.imu.push_back({t, force, noise(0.002)});
    const bool fault = in_fault(t - 100.0);
    if (i % 20 == 10) gps_error = 0.98 * gps_error + std::sqrt(1.0 - 0.98 * 0.98) * noise(0.3);
    if (i % 20 == 10 && !(fault && faults.gps_dropout)) {
      const Vector3 position = kHover + faults.velocity * (t - 100.0 - faults.gps_latency) + gps_error;
      RecordedFlight::Gps fix{t, position, faults.velocity + noise(0.05), true, 0.6, 0.9, 0.2};
      if (fault)
        fix.position += Vector3(faults.gps_offset, 0.0, -faults.height_drift * (t - 100.0 - faults.fault_start)) +
                        noise(faults.gps_noise);
      flight.gps.push_back(fix);
      RecordedFlight::GpsReceiver report{t};
      report.satellites = fault ? faults.satellites : 12;
      report.fix_type = 3;
      report.eph = 0.6;
      report.epv = 0.9;
      flight.gps_receiver.push_back(report);
    }
    if (i % 5 == 0) {
      double baro = -kHover[2] + 0.3 * random.normal() +
                    (fault ? faults.baro_offset + faults.height_drift * (t - 100.0 - faults.fault_start) : 0.0);
      if (fault && faults.baro_stuck) baro = flight.baro_altitude.back().value;
      flight.baro_altitude.push_back({t, baro});
      const double turn = fault ? faults.heading_noise * random.normal() : 0.0;
      flight.magnetometer.push_back({t, Eigen::AngleAxisd(turn, Vector3::UnitZ()) * kField + noise(0.003)});
    }
    if (i % 2 == 0) flight.attitude.push_back({t, Vector3::Zero()});
    if (faults.range_finder && i % 10 == 0) {
      double range = -kHover[2] + 0.05 * random.normal();
      if (t - 100.0 >= faults.fault_start) range -= faults.terrain_step;
      if (std::abs(t - 100.0 - faults.range_spike_t) < 0.005) range += faults.range_spike;
      flight.range_down.push_back({t, range});
    }
    if (i % 50 == 0) {
      flight.setpoint.push_back({t, kHover + faults.velocity * (t - 100.0)});
      flight.autopilot_position.push_back({t, kHover + faults.velocity * (t - 100.0)});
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
  // The jump back at 30 s is a drift of 3 m/s to the drift check for as long as it lies in the
  // latter half of its 5 s window: GPS anomaly to about 32.5 s, healthy from a second later.
  EXPECT_GT(share_recognised(run, 2, 30.0, 32.4), 0.9);
  EXPECT_GT(share_recognised(run, 1, 33.5, 40.0), 0.9);
  EXPECT_GT(run.evaluation.summary.max_test_ratio[0], 1.0);  // gps_pos
  EXPECT_LT(run.evaluation.summary.max_test_ratio[3], 1.0);  // baro
}

// --- report evidence, verdicts and the envelope, by hand ----------------------------------

TEST(ReportMonitor, ReadingsThatStopOrRepeatAreReportedWithTheirSeverity) {
  const ReportChecks checks;  // timeout max(1.5 s, 4 intervals), stuck: 5 readings over 1 s
  ReportMonitor monitor(checks);
  double t = 0.0;
  for (int k = 0; k < 20; ++k, t += 0.1) {
    monitor.reading(t, false);
    EXPECT_TRUE(std::isnan(monitor.severity(t, true)));
  }
  // Last reading at 1.9 s; nominal interval 0.1 s, timeout 1.5 s: silent until 3.4 s, then one
  // report per 0.1 s of severity 1 + ln(age / 1.5 s).
  EXPECT_TRUE(std::isnan(monitor.severity(3.35, false)));
  EXPECT_NEAR(monitor.severity(3.9, false), 1.0 + std::log(2.0 / 1.5), 1e-12);
  EXPECT_TRUE(std::isnan(monitor.severity(3.95, false)));  // 0.05 s after the last report
  EXPECT_NEAR(monitor.severity(4.0, false), 1.0 + std::log(2.1 / 1.5), 1e-12);
  // Identical readings from 5 s at 10 Hz: stuck once they number 5 and span 1 s (at 6.0 s).
  for (t = 5.0; t < 5.95; t += 0.1) {
    monitor.reading(t, t > 5.05);
    EXPECT_EQ(monitor.repeated(), t > 5.05) << t;  // left out of the update from the first repeat
    EXPECT_FALSE(monitor.stuck()) << t;
    EXPECT_TRUE(std::isnan(monitor.severity(t, true))) << t;
  }
  monitor.reading(6.0, true);
  EXPECT_TRUE(monitor.stuck());
  EXPECT_NEAR(monitor.severity(6.0, true), 1.0 + std::log(11.0 / 5.0), 1e-12);  // 11 in a row
  monitor.reading(6.1, false);
  EXPECT_FALSE(monitor.stuck());
  EXPECT_FALSE(monitor.repeated());
}

TEST(DriftMonitor, ASteadyDriftFailsAndAJumpThatHasEndedLetsGoAfterHalfAWindow) {
  // Fixes at 5 Hz standing still (velocity 0), eph 0.5 m: the limit is max(2 x 0.1, 0.5 / 5)
  // = 0.2 m/s horizontally. Hand-derived cases.
  const RecordedFlight::GpsRequirements required;
  const ReceiverChecks checks;
  const auto fix = [](double t, double north) {
    return RecordedFlight::Gps{t, Vector3(north, 0, 0), Vector3::Zero(), true, 0.5, 0.8, 0.2};
  };
  // A steady drift of 0.5 m/s: 2.5 x the limit over the window and over its latter half.
  DriftMonitor drifting(required, checks);
  double severity = multicopter::kNaN;
  for (int i = 0; i <= 30; ++i) severity = drifting.severity(fix(0.2 * i, 0.5 * 0.2 * i));
  EXPECT_NEAR(severity, 1.0 + std::log(2.5), 1e-9);
  // Positions 3 m off for 1 s (4-5 s), then back. The whole window alone fails while they are
  // off and again at 9-10 s, when the window starts inside the jump (a lock-in a window after
  // the fault); with its latter half the check fails only while they are off.
  DriftMonitor jump(required, checks);
  std::vector<std::pair<double, double>> failing;
  for (int i = 0; i <= 60; ++i) {
    const double t = 0.2 * i;
    const double value = jump.severity(fix(t, t >= 4.0 && t < 5.0 ? 3.0 : 0.0));
    if (!std::isnan(value)) failing.emplace_back(t, value);
  }
  ASSERT_FALSE(failing.empty());
  EXPECT_GE(failing.front().first, 4.0);
  EXPECT_LT(failing.back().first, 5.0);
}

TEST(ReceiverMonitor, EveryCheckFailsAboveItsLimitWithTheLargestRatio) {
  const RecordedFlight::GpsRequirements required;  // 6 satellites, eph 3 m, epv 5 m, 0.5 m/s, PDOP 2.5
  const ReceiverChecks checks;
  ReceiverMonitor monitor(required, checks);
  RecordedFlight::GpsReceiver good{0.0, 12, 3, 0.6, 0.9, 0.2, 1.5, 4, 1, 100};
  for (int k = 0; k < checks.noise_reports; ++k) EXPECT_TRUE(std::isnan(monitor.severity(good)));
  auto with = [&](auto change) {
    RecordedFlight::GpsReceiver r = good;
    change(r);
    return monitor.severity(r);
  };
  EXPECT_NEAR(with([](auto& r) { r.satellites = 5; }), 1.0 + std::log(6.0 / 5.0), 1e-12);
  EXPECT_NEAR(with([](auto& r) { r.satellites = 0; }), 1.0 + std::log(12.0), 1e-12);
  EXPECT_DOUBLE_EQ(with([](auto& r) { r.fix_type = 2; }), 2.0);
  EXPECT_NEAR(with([](auto& r) { r.eph = 6.0; }), 1.0 + std::log(2.0), 1e-12);
  EXPECT_NEAR(with([](auto& r) { r.eph = 6.0, r.epv = 20.0; }), 1.0 + std::log(4.0), 1e-12);
  EXPECT_NEAR(with([](auto& r) { r.jamming_indicator = 160; }), 1.0 + std::log(2.0), 1e-12);
  EXPECT_DOUBLE_EQ(with([](auto& r) { r.jamming_state = 3; }), 2.0);
  // noise_per_ms against twice the median of the first 10 reports (100).
  EXPECT_NEAR(with([](auto& r) { r.noise_per_ms = 250; }), 1.0 + std::log(1.25), 1e-12);
  EXPECT_TRUE(std::isnan(with([](auto& r) { r.noise_per_ms = 199; })));
  EXPECT_TRUE(std::isnan(with([](auto& r) { r.eph = 3.0; })));  // at the limit passes
}

TEST(EnvelopeMonitor, TiltFreeFallImpactAndKilledMotorsHoldForTheirTimes) {
  const EnvelopeLimits limits;  // 60 deg for 0.3 s, < 2 m/s^2 for 0.3 s, 5 g over 50 ms, hold 2 s
  const Vector3 hover(0, 0, -9.80665);
  const double tilted = 61.0 * std::numbers::pi / 180.0;
  EnvelopeMonitor tilt(limits);
  EXPECT_FALSE(tilt.step(0.0, hover, tilted, 0.0, false));
  EXPECT_FALSE(tilt.step(0.29, hover, 0.0, tilted, false));
  EXPECT_TRUE(tilt.step(0.30, hover, 0.0, tilted, false));
  EXPECT_TRUE(tilt.step(2.30, hover, 0.0, 0.0, false));  // held 2 s after the last tilt
  EXPECT_FALSE(tilt.step(2.31, hover, 0.0, 0.0, false));
  EnvelopeMonitor fall(limits);
  for (double t = 0.0; t < 0.295; t += 0.01) EXPECT_FALSE(fall.step(t, Vector3(0, 0, -1.0), 0, 0, false)) << t;
  EXPECT_TRUE(fall.step(0.3, Vector3(0, 0, -1.0), 0, 0, false));
  EnvelopeMonitor impact(limits);
  EXPECT_FALSE(impact.step(0.00, hover, 0, 0, false));
  EXPECT_FALSE(impact.step(0.01, Vector3(0, 0, -80.0), 0, 0, false));  // mean (9.8 + 80) / 2 = 4.6 g
  EXPECT_TRUE(impact.step(0.02, Vector3(0, 0, -80.0), 0, 0, false));   // (9.8 + 160) / 3 = 5.8 g
  EnvelopeMonitor vibration(limits);
  for (int k = 0; k < 200; ++k)  // 200 Hz, an 8 g spike every fourth sample: a vibrating airframe
    EXPECT_FALSE(vibration.step(0.005 * k, Vector3(0, 0, k % 4 == 3 ? -78.0 : -2.5), 0, 0, false)) << k;
  EnvelopeMonitor killed(limits);
  EXPECT_TRUE(killed.step(0.0, hover, 0, 0, true));
}

TEST(LogEvaluation, ASatelliteLossIsAGpsAnomalyWhileThePositionsStayGood) {
  Faults faults;
  faults.satellites = 4;  // under EKF2_REQ_NSATS (6): severity 1 + ln 1.5 per fix
  const Evaluated run = evaluate(hover_flight(faults));
  EXPECT_GT(share_recognised(run, 2, 20.5, 30.0), 0.9);
  EXPECT_GT(share_recognised(run, 1, 32.0, 40.0), 0.9);
  EXPECT_GT(share_recognised(run, 1, 0.0, 20.0), 0.99);
  LogEvaluationSettings blind;
  blind.use_reports = false;
  EXPECT_GT(share_recognised(evaluate(hover_flight(faults), blind), 1, 0.0, 40.0), 0.99);
}

TEST(LogEvaluation, AGpsDropoutAndAStuckBarometerAreTheirSensorsAnomalies) {
  Faults dropout;
  dropout.gps_dropout = true;  // the last fix at 19.9 s; timeout 1 s
  const Evaluated gps = evaluate(hover_flight(dropout));
  EXPECT_GT(share_recognised(gps, 2, 21.5, 30.0), 0.9);
  EXPECT_GT(share_recognised(gps, 1, 32.0, 40.0), 0.9);
  Faults stuck;
  stuck.baro_stuck = true;  // 20 Hz: 5 identical readings spanning 1 s from 21.0 s
  const Evaluated baro = evaluate(hover_flight(stuck));
  EXPECT_GT(share_recognised(baro, 3, 21.5, 30.0), 0.9);
  EXPECT_GT(share_recognised(baro, 1, 32.0, 40.0), 0.9);
  EXPECT_LT(share_recognised(baro, 2, 0.0, 40.0), 0.01);
}

TEST(LogEvaluation, ThroughGpsNoiseThePositionStaysWithinMetresOfTheTruth) {
  Faults faults;
  faults.gps_noise = 7.0;  // [m] per axis
  const Evaluated run = evaluate(hover_flight(faults));
  EXPECT_GT(share_recognised(run, 2, 21.0, 30.0), 0.8);
  std::vector<double> errors;
  for (const LogStep& step : run.steps)
    if (step.t - 100.0 >= 20.0 && step.t - 100.0 < 30.0) errors.push_back((step.mean.head<3>() - kHover).norm());
  std::sort(errors.begin(), errors.end());
  ASSERT_FALSE(errors.empty());
  const double p95 = errors[errors.size() * 95 / 100];
  EXPECT_LT(p95, 3.0);
}

/// The mean p_D error over [from, to) s after the start.
double mean_height_error(const Evaluated& run, double from, double to) {
  double sum = 0.0;
  long n = 0;
  for (const LogStep& step : run.steps)
    if (step.t - 100.0 >= from && step.t - 100.0 < to) {
      sum += step.mean[kPd] - kHover[2];
      ++n;
    }
  return n ? sum / n : multicopter::kNaN;
}

TEST(LogEvaluation, ARangeFinderHoldsTheHeightWhileGpsAndBarometerWanderTogether) {
  // GPS and barometric heights rising together by 0.15 m/s for 10 s, too slowly for either's
  // gate: alone they take the height estimate up with them; the range finder over flat ground
  // holds it. It holds the height where it was at its first reading (the ground's height is
  // taken from the estimate there), so the test compares the error before and after. The
  // model is told the synthetic range finder's noise (0.05 m; PX4's default scale error of 5%
  // would put 0.5 m on it at 10 m, and the range would then take only 2/3 of the weight).
  Faults faults;
  faults.height_drift = 0.15;
  faults.range_finder = true;
  LogEvaluationSettings aid;
  aid.model.range_scale_error = 0.0;
  aid.model.range_noise = 0.05;
  aid.range_aid.parameters_from_log = false;
  const Evaluated aided = evaluate(hover_flight(faults), aid);
  LogEvaluationSettings no_aid;
  no_aid.range_aid.use = false;
  const Evaluated unaided = evaluate(hover_flight(faults), no_aid);
  const auto drift = [](const Evaluated& run) {
    return mean_height_error(run, 28.0, 30.0) - mean_height_error(run, 10.0, 20.0);
  };
  EXPECT_LT(std::abs(drift(aided)), 0.15);
  EXPECT_LT(drift(unaided), -0.7);  // up: p_D falls
  long readings = 0;
  for (const LogStep& step : aided.steps)
    if (!std::isnan(step.y[kRangeD])) {
      ++readings;
      EXPECT_NEAR(step.y[kRangeD], kHover[2], 1.0);  // a down position over the ground
    }
  EXPECT_GT(readings, 350);
  for (const LogStep& step : unaided.steps) EXPECT_TRUE(std::isnan(step.y[kRangeD]));
}

TEST(LogEvaluation, ARangeSpikeIsRejectedAndRaisedGroundIsTakenAnewAfterTheResetTime) {
  Faults faults;
  faults.range_finder = true;
  faults.range_spike = 6.0;      // one reading at 15 s
  faults.terrain_step = 4.0;     // the ground 4 m higher from 20 s on: 8 sigma at 10 m
  const Evaluated run = evaluate(hover_flight(faults));
  int spike_steps = 0;
  const double before = mean_height_error(run, 10.0, 14.0);
  for (const LogStep& step : run.steps) {
    const double t = step.t - 100.0;
    constexpr int kRange = kTestRatioCount - 1;  // the range group is the last
    if (std::abs(t - 15.0) < 0.005) {
      ++spike_steps;
      EXPECT_TRUE(std::isnan(step.y[kRangeD]));
      EXPECT_GT(step.test_ratio[kRange], 1.0);
    }
    // Rejected for the reset time (1 s) from the step, then fused over the new ground.
    const bool reading = !std::isnan(step.test_ratio[kRange]);
    if (reading && t >= 20.0 && t < 20.95) {
      EXPECT_TRUE(std::isnan(step.y[kRangeD])) << t;
    }
    if (reading && t >= 21.5) {
      EXPECT_FALSE(std::isnan(step.y[kRangeD])) << t;
    }
    // Neither moves the height.
    if (t >= 14.0) {
      EXPECT_LT(std::abs(step.mean[kPd] - kHover[2] - before), 0.3) << t;
    }
  }
  EXPECT_EQ(spike_steps, 1);
}

TEST(LogEvaluation, TheGpsLatencyIsMadeUpWithTheVelocity) {
  // 5 m/s north, fixes 0.2 s old when logged: without compensation the estimate trails the
  // truth by about 1 m; with gps_delay = 0.2 s it does not.
  Faults faults;
  faults.velocity = Vector3(5.0, 0.0, 0.0);
  faults.gps_latency = 0.2;
  const auto mean_trail = [&](double gps_delay) {
    LogEvaluationSettings settings;
    settings.gps_delay = gps_delay;
    const Evaluated run = evaluate(hover_flight(faults), settings);
    double sum = 0.0;
    long n = 0;
    for (const LogStep& step : run.steps)
      if (step.t - 100.0 >= 10.0) {
        sum += step.mean[kPn] - (kHover[0] + 5.0 * (step.t - 100.0));
        ++n;
      }
    return sum / static_cast<double>(n);
  };
  // The receiver's own wander (0.3 m, correlated over 10 s) is in both.
  const RecordedFlight flight = hover_flight(faults);
  double wander = 0.0;
  for (const auto& fix : flight.gps) wander += fix.position[0] - (kHover[0] + 5.0 * (fix.t - 100.0 - 0.2));
  wander /= static_cast<double>(flight.gps.size());
  EXPECT_NEAR(mean_trail(0.0), wander - 1.0, 0.1);
  EXPECT_NEAR(mean_trail(0.2), wander, 0.1);
}

TEST(LogEvaluation, ACompassStatusHoldsThroughHeavyNoiseWhileTheWindowedTestSupportsIt) {
  Faults faults;
  faults.heading_noise = 0.8;  // [rad]: most readings far off, some ordinary
  const Evaluated held = evaluate(hover_flight(faults));
  LogEvaluationSettings no_hold;
  no_hold.hold_ratio = 0.0;
  const Evaluated flickering = evaluate(hover_flight(faults), no_hold);
  const double with = share_recognised(held, 4, 20.5, 30.0), without = share_recognised(flickering, 4, 20.5, 30.0);
  EXPECT_GT(with, 0.9);
  EXPECT_GT(with, without);
  EXPECT_GT(share_recognised(held, 1, 32.0, 40.0), 0.9);  // and lets go after the fault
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
      "health.centre=mission", "estimator.policy=ignore", "health.eps=nan", "health.eps=1e999", "health.eps=",
      "reports.stuck_readings=2.5", "reports.stuck_readings=1", "reports.timeout_min=0", "receiver.drift_window=0",
      "receiver.noise_reports=0", "envelope.impact=0", "model.baro_static_pressure_coefficient=-0.1",
      "model.range_noise=0", "gates.range=0", "range_aid.max_tilt_deg=91", "range_aid.reset_time=-1",
      "use_range_aid=0.5"};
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
                               "model.initial_healthy_probability=1", "declination_deg=-180", "health.centre=autopilot",
                               "reports.stuck_readings=3", "receiver.drift_factor=3", "envelope.free_fall_time=0"})
    EXPECT_NO_THROW(io::apply_log_setting(settings, accepted)) << accepted;
  EXPECT_EQ(settings.health_set.eps, 5.0);
  EXPECT_EQ(settings.max_step, 1e-4);
  EXPECT_EQ(settings.health_set.centre, health::CentreSource::autopilot);
  EXPECT_EQ(settings.reports.stuck_readings, 3);
  EXPECT_EQ(settings.receiver.drift_factor, 3.0);
  EXPECT_FALSE(settings.input_noise_from_log);  // setting a noise turns its estimate from the log off
}

}  // namespace
}  // namespace copterhealth::evaluation
