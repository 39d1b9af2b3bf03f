// PX4 topic mapping and `evaluate --input FLIGHT.ulg`: the mapping on the real logs of
// ../shared/data/flightlogs (skipped when the folder is absent), logs lacking topics, a log
// cut in the middle, random bytes and a valid header over random bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/log_flight_csv.hpp"
#include "copterhealth/io/px4_flight.hpp"
#include "copterhealth/io/ulog.hpp"
#include "support/cli.hpp"
#include "support/flightlogs.hpp"
#include "support/ulog_bytes.hpp"

namespace copterhealth {
namespace {


// --- a few ULog bytes, written by hand (layouts of the PX4 page "ULog File Format") ----------
using test_support::f32;
using test_support::le;
std::string header() { return std::string("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8) + le(1'000'000, 8); }
std::string message(char type, const std::string& payload) { return le(payload.size(), 2) + type + payload; }
std::string flag_bits() { return message('B', std::string(40, '\0')); }

/// A log with only an IMU topic (sensor_combined): GPS, barometer and magnetometer are missing.
std::string imu_only_log() {
  std::string bytes = header() + flag_bits();
  bytes += message('F', "sensor_combined:uint64_t timestamp;float[3] gyro_rad;float[3] accelerometer_m_s2;");
  bytes += message('A', std::string(1, '\0') + le(0, 2) + "sensor_combined");
  for (int k = 0; k < 20; ++k) {
    std::string sample = le(1'000'000 + 5000 * k, 8);
    for (float v : {0.f, 0.f, 0.f, 0.f, 0.f, -9.8f}) sample += f32(v);
    bytes += message('D', le(0, 2) + sample);
  }
  return bytes;
}

// --- geodesy, by hand ------------------------------------------------------------------------
TEST(Px4Flight, GeodeticToNedIsTheFlatEarthApproximation) {
  // 1e-5 deg of latitude = 6378137 * 1e-5 * pi / 180 = 1.11319 m; of longitude at 60 deg, half.
  const Vector3 ned = io::geodetic_to_ned(60.00001, 10.00001, 105.0, 60.0, 10.0, 100.0);
  EXPECT_NEAR(ned[0], 1.1131949, 1e-6);
  EXPECT_NEAR(ned[1], 0.5565975, 1e-6);
  EXPECT_NEAR(ned[2], -5.0, 1e-12);
  // ISA: 101325 Pa is 0 m; 89874.6 Pa is 1000 m (standard atmosphere table).
  EXPECT_NEAR(io::pressure_altitude(101325.0), 0.0, 1e-9);
  EXPECT_NEAR(io::pressure_altitude(89874.6), 1000.0, 1.0);
}

// --- mapping on the real logs ----------------------------------------------------------------
TEST(Px4Flight, CleanMissionMapsEverySensorTopicAndTheSetpoints) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  const auto flight = io::read_px4_flight(io::read_ulog(path));
  // Sample counts from TOPICS.md (GPS: every sample has a 3D fix, fix_type 4).
  EXPECT_EQ(flight.imu.size(), 341u);
  EXPECT_EQ(flight.gps.size(), 179u);
  EXPECT_EQ(flight.baro_altitude.size(), 110u);
  EXPECT_EQ(flight.magnetometer.size(), 117u);
  EXPECT_EQ(flight.attitude.size(), 1099u);
  EXPECT_EQ(flight.setpoint.size(), 101u);  // trajectory_setpoint
  EXPECT_EQ(flight.autopilot_status.size(), 107u);
  EXPECT_NEAR(flight.declination * 180.0 / std::numbers::pi, 2.5557, 1e-3);  // EKF2_MAG_DECL
  // Our GPS positions in the autopilot's frame agree with its own estimate to within a couple
  // of metres over the whole flight (it fuses the same GPS): an independent check of the
  // lat/lon conversion, the origin and the height alignment.
  double worst_horizontal = 0.0, worst_vertical = 0.0;
  for (const auto& g : flight.gps) {
    auto it = std::lower_bound(flight.autopilot_position.begin(), flight.autopilot_position.end(), g.t,
                               [](const auto& s, double v) { return s.t < v; });
    if (it == flight.autopilot_position.end()) continue;
    worst_horizontal = std::max(worst_horizontal, (it->value - g.position).head<2>().norm());
    worst_vertical = std::max(worst_vertical, std::abs(it->value[2] - g.position[2]));
  }
  EXPECT_LT(worst_horizontal, 2.5);  // the vehicle flies at up to 5.7 m/s; the EKF lags the fix
  EXPECT_LT(worst_vertical, 3.0);
  // The magnetometer field is the calibrated one (|B| 0.45-0.50 G in SOURCES.md).
  for (const auto& m : flight.magnetometer) EXPECT_NEAR(m.value.norm(), 0.475, 0.06);
}

TEST(LogFlightCsv, NewColumnsAreAppendedAfterTheFirstReleasesInTheirOrder) {
  // The columns of the first release, written out by hand: a contract (docs/formats.md).
  const std::vector<std::string> first = {
      "k", "t", "est_px", "est_py", "est_pz", "est_vx", "est_vy", "est_vz", "est_phi", "est_theta", "est_psi",
      "est_bax", "est_bay", "est_baz", "std_px", "std_py", "std_pz", "mu_1", "mu_2", "mu_3", "mu_4", "mode_id", "H",
      "H_threshold", "pM_x", "pM_y", "pM_z", "pM_source", "y_gps_n", "y_gps_e", "y_gps_d", "y_gps_vn", "y_gps_ve",
      "y_gps_vd", "y_baro_d", "y_heading", "y_mag_strength", "y_gps_accuracy", "y_gps_report", "y_baro_report",
      "y_mag_report", "test_ratio_gps_pos", "test_ratio_gps_vel", "test_ratio_gps_hgt", "test_ratio_baro",
      "test_ratio_mag", "test_ratio_mag_strength", "test_ratio_gps_accuracy", "px4_x", "px4_y", "px4_z",
      "px4_pos_test_ratio", "px4_vel_test_ratio", "px4_hgt_test_ratio", "px4_mag_test_ratio",
      "px4_gps_check_fail_flags"};
  const auto columns = io::log_flight_columns();
  ASSERT_GE(columns.size(), first.size());
  EXPECT_TRUE(std::equal(first.begin(), first.end(), columns.begin()));
  const std::vector<std::string> appended(columns.begin() + static_cast<std::ptrdiff_t>(first.size()), columns.end());
  EXPECT_EQ(appended, (std::vector<std::string>{"px4_position_t", "y_range_d", "test_ratio_range", "px4_nav_state",
                                                "px4_armed"}));
}

TEST(Px4Flight, CleanMissionHasADownwardRangeFinderAndTheAutopilotsSettingsForIt) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  const auto flight = io::read_px4_flight(io::read_ulog(path));
  // distance_sensor: 361 samples (TOPICS.md), all facing down (orientation 25) and inside
  // [0.05 m, 25 m]; the first, 6.22 m at 5080.853612 s, and the span 0.44-12.71 m read with
  // the topic dump.
  ASSERT_EQ(flight.range_down.size(), 361u);
  EXPECT_NEAR(flight.range_down.front().t, 5080.853612, 1e-6);
  EXPECT_NEAR(flight.range_down.front().value, 6.22, 1e-6);
  const auto [lowest, highest] = std::minmax_element(flight.range_down.begin(), flight.range_down.end(),
                                                     [](const auto& a, const auto& b) { return a.value < b.value; });
  EXPECT_NEAR(lowest->value, 0.44, 1e-6);
  EXPECT_NEAR(highest->value, 12.71, 1e-6);
  // The log's EKF2_RNG_* (its parameters, read from the file's bytes).
  EXPECT_NEAR(flight.range_finder.noise, 0.1, 1e-7);
  EXPECT_NEAR(flight.range_finder.scale_error, 0.05, 1e-7);
  EXPECT_EQ(flight.range_finder.gate, 5.0);
  EXPECT_EQ(flight.range_finder.max_height, 35.0);
  EXPECT_NE(flight.range_finder.source.find("EKF2_RNG_SFE"), std::string::npos) << flight.range_finder.source;
  // vehicle_status (36 samples): Mission (nav_state 3), Return (5) from 5098.65 s, disarmed at
  // the end (read with the topic dump).
  ASSERT_EQ(flight.flight_mode.size(), 36u);
  EXPECT_EQ(flight.flight_mode.front().value, 3.0);
  const auto rtl = std::find_if(flight.flight_mode.begin(), flight.flight_mode.end(), [](const auto& s) { return s.value == 5.0; });
  ASSERT_NE(rtl, flight.flight_mode.end());
  EXPECT_NEAR(rtl->t, 5098.65, 0.01);
  EXPECT_EQ(flight.armed.front().value, 1.0);
  EXPECT_EQ(flight.armed.back().value, 0.0);
  // The octocopter logs none.
  REQUIRE_FLIGHTLOG(octo, "px4_cubeorange_octo_flight_kill.ulg");
  const auto other = io::read_px4_flight(io::read_ulog(octo));
  EXPECT_TRUE(other.range_down.empty());
  EXPECT_TRUE(std::isnan(other.range_finder.noise));
}

TEST(Px4Flight, OctocopterUsesTheVehicleTopicsOfPx4_1_14) {
  REQUIRE_FLIGHTLOG(path, "px4_cubeorange_octo_flight_kill.ulg");
  const auto flight = io::read_px4_flight(io::read_ulog(path));
  EXPECT_GT(flight.imu.size(), 10000u);  // sensor_combined at 186 Hz
  EXPECT_EQ(flight.baro_altitude.size(), 279u);  // vehicle_air_data at 5 Hz over 55.7 s
  EXPECT_FALSE(flight.gps.empty());
  EXPECT_FALSE(flight.setpoint.empty());
  // In Altitude mode the position setpoints are NaN on x and y: kept as NaN, per axis.
  bool any_nan = false;
  for (const auto& s : flight.setpoint) any_nan |= std::isnan(s.value[0]);
  EXPECT_TRUE(any_nan);
}

TEST(EvaluateUlog, AnInjectedLogsLabelsGoWithItsOutputAndBadOnesAreRefusedFirst) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  ASSERT_EQ(testing::run_cli("inject --input '" + path + "' --fault gps.noise:std=5,start=15,duration=5 --out '" +
                             dir.file("faulty.ulg") + "'")
                .exit_code,
            0);
  const auto result = testing::run_cli("evaluate --input '" + dir.file("faulty.ulg") + "' --labels '" +
                                       dir.file("faulty.labels.json") + "' --no-figures --out '" + dir.file("out") + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_EQ(testing::read_file(dir.file("out/labels.json")), testing::read_file(dir.file("faulty.labels.json")));
  testing::write_file(dir.file("bad.json"), "{\"faults\": 3}");
  const auto bad = testing::run_cli("evaluate --input '" + dir.file("faulty.ulg") + "' --labels '" + dir.file("bad.json") +
                                    "' --no-figures --out '" + dir.file("bad-out") + "'");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("bad.json"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad-out")));
}

TEST(Px4Flight, BenchLogsWithoutGpsAreRefusedNamingTheMissingTopics) {
  REQUIRE_FLIGHTLOG(old, "px4_auavx21_bench_fmtv0.ulg");
  try {
    io::read_px4_flight(io::read_ulog(old));
    FAIL() << "expected an InputError";
  } catch (const InputError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("vehicle_gps_position or sensor_gps"), std::string::npos) << what;
    EXPECT_NE(what.find("barometer"), std::string::npos) << what;  // no barometer on that bench
    EXPECT_EQ(what.find("magnetometer"), std::string::npos) << what;  // sensor_combined.magnetometer_ga
  }
  REQUIRE_FLIGHTLOG(appended, "px4_fmuv4pro_bench_appended3.ulg");
  testing::TemporaryDirectory dir;
  const auto result = testing::run_cli("evaluate --input '" + appended + "' --out '" + dir.file("out") + "' --no-figures");
  EXPECT_EQ(result.exit_code, kExitBadInput) << result.output;
  EXPECT_NE(result.output.find("GPS (vehicle_gps_position or sensor_gps"), std::string::npos) << result.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out")));  // the refused log leaves no directory
}

// --- the CLI ---------------------------------------------------------------------------------
TEST(EvaluateUlog, LogLackingTopicsExitsTwoNamingThem) {
  testing::TemporaryDirectory dir;
  testing::write_file(dir.file("imu_only.ulg"), imu_only_log());
  const auto result = testing::run_cli("evaluate --input '" + dir.file("imu_only.ulg") + "' --out '" +
                                       dir.file("out") + "' --no-figures");
  EXPECT_EQ(result.exit_code, kExitBadInput) << result.output;
  for (const char* name : {"vehicle_gps_position", "sensor_gps", "vehicle_air_data", "sensor_baro",
                           "vehicle_magnetometer", "sensor_mag"})
    EXPECT_NE(result.output.find(name), std::string::npos) << name << " in " << result.output;
  EXPECT_EQ(result.output.find("sensor_combined with"), std::string::npos) << result.output;  // IMU present
  EXPECT_FALSE(std::filesystem::exists(dir.file("out/flight.csv")));
}

TEST(EvaluateUlog, RandomBytesAndAValidHeaderOverRandomBytesExitTwo) {
  testing::TemporaryDirectory dir;
  std::mt19937 rng(2024);
  for (int trial = 0; trial < 6; ++trial) {
    std::string noise(2000 + 3000 * trial, '\0');
    for (char& c : noise) c = static_cast<char>(rng() & 0xFF);
    for (const bool with_header : {false, true}) {
      const std::string file = dir.file("random" + std::to_string(trial) + (with_header ? "h" : "") + ".ulg");
      testing::write_file(file, with_header ? header() + noise : noise);
      const auto result = testing::run_cli("evaluate --input '" + file + "' --out '" + dir.file("out") + "' --no-figures");
      EXPECT_EQ(result.exit_code, kExitBadInput) << "trial " << trial << " header " << with_header << ": "
                                                 << result.output;
    }
  }
  // Without the extension, the magic alone selects the ULog path.
  testing::write_file(dir.file("headerless_name"), header() + "garbage");
  const auto result = testing::run_cli("evaluate --input '" + dir.file("headerless_name") + "' --out '" +
                                       dir.file("out") + "' --no-figures");
  EXPECT_EQ(result.exit_code, kExitBadInput) << result.output;
  EXPECT_NE(result.output.find("missing"), std::string::npos) << result.output;
}

/// The last `t` of a flight.csv.
double last_time(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  const auto first_comma = last.find(',');
  return std::stod(last.substr(first_comma + 1, last.find(',', first_comma + 1) - first_comma - 1));
}

/// The columns of a flight.csv by name (empty cells: NaN).
struct FlightCsv {
  std::map<std::string, std::vector<double>> columns;
  const std::vector<double>& operator[](const std::string& name) const {
    const auto it = columns.find(name);
    if (it == columns.end()) throw std::runtime_error("no column " + name);
    return it->second;
  }
  std::size_t rows() const { return columns.empty() ? 0 : columns.begin()->second.size(); }
};

FlightCsv read_flight_csv(const std::string& path) {
  std::istringstream in(testing::read_file(path));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  for (std::istringstream header(line); std::getline(header, line, ',');) names.push_back(line);
  FlightCsv csv;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string cell;
    for (const auto& name : names) {
      std::getline(row, cell, ',');
      double value = std::numeric_limits<double>::quiet_NaN();
      if (!cell.empty() && (std::isdigit(static_cast<unsigned char>(cell[0])) || cell[0] == '-' || cell[0] == '.'))
        value = std::stod(cell);
      csv.columns[name].push_back(value);
    }
  }
  return csv;
}

/// Runs `evaluate` on a shared log into `dir`/out and reads its flight.csv.
FlightCsv evaluate_log(const std::string& path, const testing::TemporaryDirectory& dir, const std::string& extra = "") {
  const auto result =
      testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("out") + "' --no-figures " + extra);
  EXPECT_EQ(result.exit_code, 0) << result.output;
  return read_flight_csv(dir.file("out/flight.csv"));
}

double fraction(const std::vector<double>& values, const std::function<bool(double)>& predicate,
                const std::function<bool(std::size_t)>& where = [](std::size_t) { return true; }) {
  long count = 0, hits = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!where(i)) continue;
    ++count;
    hits += predicate(values[i]);
  }
  return count ? static_cast<double>(hits) / count : std::numeric_limits<double>::quiet_NaN();
}

// What the evaluation must show on the shared logs (docs/real-flights.md, "Results"). The
// numbers they assert were measured with the defaults, which were partly tuned on these same
// logs.
TEST(EvaluateUlog, CleanMissionIsJudgedHealthyNearlyAllTheTime) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  const FlightCsv csv = evaluate_log(path, dir);
  // 341 IMU samples; the first 10 intervals give the median step before the first step.
  ASSERT_EQ(csv.rows(), 331u);
  const auto is = [](int id) { return [id](double v) { return v == id; }; };
  EXPECT_GE(fraction(csv["mode_id"], is(1)), 0.97);
  EXPECT_LT(fraction(csv["mode_id"], is(2)), 0.01);  // no GPS false alarm at the far turn
  EXPECT_EQ(fraction(csv["mode_id"], is(4)), 0.0);
  // No test ratio of ours above 1 on this clean flight (the autopilot's stay <= 0.13).
  for (const char* ratio : {"test_ratio_gps_pos", "test_ratio_gps_vel", "test_ratio_baro", "test_ratio_mag",
                            "test_ratio_mag_strength", "test_ratio_gps_accuracy"})
    EXPECT_EQ(fraction(csv[ratio], [](double v) { return v > 1.0; }), 0.0) << ratio;
  // What made the difference: the process noise for each step's own length. With the noise of
  // the median step (0.1 s) on the 0.2-0.4 s gaps of this 8.6 Hz IMU, the far turn is a false
  // GPS anomaly again.
  testing::TemporaryDirectory other;
  const FlightCsv fixed_q = evaluate_log(path, other, "--set noise_scales_with_step=0");
  EXPECT_LT(fraction(fixed_q["mode_id"], is(1)), 0.95);
}

TEST(EvaluateUlog, GpsRejectedLogIsAGpsAnomalyWhileTheReceiverFailsTheAutopilotsRequirements) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv5_quad_hops_gps_rejected.ulg");
  testing::TemporaryDirectory dir;
  const FlightCsv csv = evaluate_log(path, dir);
  const auto& flags = csv["px4_gps_check_fail_flags"];
  const auto& mode = csv["mode_id"];
  // The autopilot's check-fail period (3.27-6.48 s in the log, taken from its own flags here),
  // less the hard landing at 5.6 s that is out of envelope (5).
  const auto checks_failed = [&](std::size_t i) { return !std::isnan(flags[i]) && flags[i] != 0.0 && mode[i] != 5; };
  ASSERT_GT(fraction(flags, [](double) { return true; }, checks_failed), 0.0);
  EXPECT_GE(fraction(mode, [](double v) { return v == 2; }, checks_failed), 0.9);
  // The receiver reports eph 2.2-5.5 m and epv 3.8-9.4 m against the log's EKF2_REQ_EPH 3 m and
  // EKF2_REQ_EPV 5 m: every fix while the autopilot's horizontal-accuracy bit (8) was set
  // fills the GPS report row.
  const auto& report = csv["y_gps_report"];
  const auto hacc_failed = [&](std::size_t i) {
    return !std::isnan(csv["y_gps_n"][i]) && checks_failed(i) && (static_cast<long>(flags[i]) & 8) != 0;
  };
  ASSERT_GT(fraction(report, [](double) { return true; }, hacc_failed), 0.0);
  EXPECT_EQ(fraction(report, [](double v) { return v >= 1.0; }, hacc_failed), 1.0);
  // Without the report rows the check-fail period is judged healthy: the fixes themselves agree
  // with the inertial prediction.
  testing::TemporaryDirectory other;
  const FlightCsv blind = evaluate_log(path, other, "--set use_reports=0");
  EXPECT_LT(fraction(blind["mode_id"], [](double v) { return v == 2; }, checks_failed), 0.1);
}

// The octocopter's own currents move |B| with thrust (|B| and thrust correlate at r = -0.4):
// the field-strength row sees it, and its healthy std (10%, PX4 tolerates some 40%) takes it
// as the vehicle's normal, not as a compass anomaly.
TEST(EvaluateUlog, OctocopterMagnetometerDisturbanceShowsInTheFieldStrengthNotAsACompassAnomaly) {
  for (const std::string name : {"px4_cubeorange_octo_flight_kill.ulg", "px4_cubeorange_octo_lowbatt_failsafe_kill.ulg"}) {
    REQUIRE_FLIGHTLOG(path, name);
    testing::TemporaryDirectory dir;
    const FlightCsv csv = evaluate_log(path, dir);
    const auto& strength = csv["y_mag_strength"];
    const auto read = [&](std::size_t i) { return !std::isnan(strength[i]); };
    // Collective thrust (vehicle_thrust_setpoint, -z) at each step.
    const auto thrust = io::read_ulog(path).series("vehicle_thrust_setpoint", 0, "xyz[2]");
    ASSERT_TRUE(thrust.has_value());
    std::vector<double> at_step(csv.rows());
    for (std::size_t i = 0, j = 0; i < csv.rows(); ++i) {
      while (j + 1 < thrust->timestamps.size() && thrust->timestamps[j + 1] * 1e-6 <= csv["t"][i]) ++j;
      at_step[i] = -thrust->values[j];
    }
    double high = 0.0, idle = 0.0;
    long n_high = 0, n_idle = 0;
    for (std::size_t i = 0; i < csv.rows(); ++i) {
      if (!read(i)) continue;
      if (at_step[i] > 0.5) high += strength[i], ++n_high;
      if (at_step[i] < 0.3) idle += strength[i], ++n_idle;
    }
    ASSERT_GT(n_high, 0) << name;
    ASSERT_GT(n_idle, 0) << name;
    EXPECT_LT(high / n_high, idle / n_idle - 0.03) << name;  // |B| falls at high thrust
    EXPECT_GE(fraction(strength, [](double v) { return std::abs(v) > 0.1; }, read), 0.05) << name;
    EXPECT_LT(fraction(csv["mode_id"], [](double v) { return v == 4; }), 0.01) << name;
  }
  // The clean quad mission's field strength is steady (std 1.7% of |B|).
  REQUIRE_FLIGHTLOG(clean, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  const FlightCsv csv = evaluate_log(clean, dir);
  const auto& strength = csv["y_mag_strength"];
  EXPECT_EQ(fraction(strength, [](double v) { return std::abs(v) > 0.1; }, [&](std::size_t i) { return !std::isnan(strength[i]); }), 0.0);
  EXPECT_EQ(fraction(csv["mode_id"], [](double v) { return v == 4; }), 0.0);
}

TEST(EvaluateUlog, CleanMissionIsJudgedHealthyMostOfTheTime) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  const auto result = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("out") + "' --no-figures");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const std::string csv = testing::read_file(dir.file("out/flight.csv"));
  ASSERT_EQ(csv.substr(0, 4), "k,t,");
  for (const char* column : {"est_px", "est_py", "est_pz", "mode_id", "mu_1", "mu_4", ",H,", "pM_x", "pM_z",
                             "test_ratio_gps_pos", "test_ratio_baro", "test_ratio_mag", "px4_mag_test_ratio"})
    EXPECT_NE(csv.find(column), std::string::npos) << column;
  const std::string summary = testing::read_file(dir.file("out/summary.json"));
  // What it must show, in a number: healthy recognised at least 80% of the steps.
  const auto at = summary.find("\"healthy\":", summary.find("time_fraction_recognised"));
  ASSERT_NE(at, std::string::npos) << summary;
  EXPECT_GT(std::stod(summary.substr(at + 10)), 0.8) << summary;
  EXPECT_NEAR(last_time(csv), 5120.45, 0.05);  // the last sensor_combined sample
  // Every step's cost on record: the distribution and the margin against the 0.11 s IMU step
  // (a few hundred microseconds per step at most, even under a sanitizer: a margin above 1).
  for (const char* key : {"\"step_time_us\"", "\"p50\"", "\"p99\"", "\"p999\"", "\"max\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  const auto margin = summary.find("\"realtime_margin\":");
  ASSERT_NE(margin, std::string::npos);
  EXPECT_GT(std::stod(summary.substr(margin + 18)), 1.0);
  EXPECT_NE(result.output.find("real-time margin"), std::string::npos) << result.output;
}

TEST(EvaluateUlog, LogCutInTheMiddleIsEvaluatedUpToTheCut) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  const std::string bytes = testing::read_file(path);
  testing::write_file(dir.file("cut.ulg"), bytes.substr(0, bytes.size() / 2));
  const auto result = testing::run_cli("evaluate --input '" + dir.file("cut.ulg") + "' --out '" + dir.file("out") +
                                       "' --no-figures");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const double t_cut = last_time(testing::read_file(dir.file("out/flight.csv")));
  // The reader keeps every complete message before the cut: the last IMU sample in the first
  // half of the file.
  const io::ULog cut = io::ULog::parse(std::as_bytes(std::span(bytes.data(), bytes.size() / 2)), "cut");
  const auto* imu = cut.timestamps("sensor_combined");
  ASSERT_NE(imu, nullptr);
  EXPECT_NEAR(t_cut, imu->back() * 1e-6, 1e-6);
  EXPECT_GT(t_cut, 5090.0);  // well past the start (5080.9 s) ...
  EXPECT_LT(t_cut, 5115.0);  // ... and before the end (5120.5 s)
}

// Out of envelope (mode_id 5) from the moment the vehicle leaves it, at the times the logs'
// descriptions give (../shared/data/flightlogs/SOURCES.md, read off the autopilots' own
// records): the two octocopter kill switches and the ArduPilot flip; never earlier.
TEST(EvaluateUlog, KilledAndTumblingVehiclesAreOutOfEnvelopeFromTheEvent) {
  for (const auto& [name, event] : {std::pair{"px4_cubeorange_octo_flight_kill.ulg", 608.1},
                                    std::pair{"px4_cubeorange_octo_lowbatt_failsafe_kill.ulg", 1103.6},
                                    std::pair{"ardupilot_copter_log171_compass_ekf_crash.bin", 238.9}}) {
    REQUIRE_FLIGHTLOG(path, name);
    testing::TemporaryDirectory dir;
    const FlightCsv csv = evaluate_log(path, dir);
    double first = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 0; i < csv.rows() && std::isnan(first); ++i)
      if (csv["mode_id"][i] == 5) first = csv["t"][i];
    EXPECT_GE(first, event - 0.1) << name;
    EXPECT_LE(first, event + 0.6) << name;
  }
  // A clean mission never leaves it.
  REQUIRE_FLIGHTLOG(clean, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  EXPECT_EQ(fraction(evaluate_log(clean, dir)["mode_id"], [](double v) { return v == 5; }), 0.0);
}

/// The lines of a flight.csv (header included) whose time is below `before`.
std::vector<std::string> rows_before(const std::string& csv, double before) {
  std::istringstream in(csv);
  std::vector<std::string> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (rows.empty()) {  // the header
      rows.push_back(line);
      continue;
    }
    const auto first_comma = line.find(',');
    if (std::stod(line.substr(first_comma + 1, line.find(',', first_comma + 1) - first_comma - 1)) >= before) break;
    rows.push_back(line);
  }
  return rows;
}

// Causality: a log cut at time t (its file cut at a byte, as a log ends when power is lost)
// gives, byte for byte, every row more than 2 s before t of the whole log's evaluation. The
// 2 s are the look-ahead allowed for samples the logger wrote late; the leading calibration
// needs none. The whole-log calibration is not causal and fails the same check.
TEST(EvaluateUlog, ALogCutAtAnyTimeGivesTheSameRowsBeforeTheCut) {
  for (const std::string name : {"px4_fmuv3_quad_mission_rtl.ulg", "px4_cubeorange_octo_lowbatt_failsafe_kill.ulg",
                                 "px4_fmuv5_quad_hops_gps_rejected.ulg"}) {
    REQUIRE_FLIGHTLOG(path, name);
    testing::TemporaryDirectory dir;
    const std::string bytes = testing::read_file(path);
    for (const std::string calibration : {"leading", "whole-log"}) {
      const auto whole = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("whole-" + calibration) +
                                          "' --no-figures --set calibration=" + calibration);
      ASSERT_EQ(whole.exit_code, 0) << whole.output;
      const std::string whole_csv = testing::read_file(dir.file("whole-" + calibration + "/flight.csv"));
      bool all_equal = true;
      for (const double share : {0.5, 0.7, 0.9}) {
        const std::string cut = dir.file("cut.ulg"), out = dir.file("cut-" + calibration);
        testing::write_file(cut, bytes.substr(0, static_cast<std::size_t>(share * static_cast<double>(bytes.size()))));
        const auto result = testing::run_cli("evaluate --input '" + cut + "' --out '" + out +
                                             "' --no-figures --set calibration=" + calibration);
        ASSERT_EQ(result.exit_code, 0) << result.output;
        const std::string cut_csv = testing::read_file(out + "/flight.csv");
        const double before = last_time(cut_csv) - 2.0;
        const auto expected = rows_before(whole_csv, before), got = rows_before(cut_csv, before);
        ASSERT_GT(expected.size(), 10u) << name << " cut at " << share;
        if (calibration == "leading") {
          EXPECT_EQ(got, expected) << name << " cut at " << share;
        } else {
          all_equal = all_equal && got == expected;
        }
      }
      if (calibration == "whole-log") {
        EXPECT_FALSE(all_equal) << name << ": the whole-log calibration looks causal";
      }
    }
  }
}

TEST(EvaluateUlog, UnknownSettingAndCsvOnlyOptionsAreRefused) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv5_quad_hops_gps_rejected.ulg");
  testing::TemporaryDirectory dir;
  auto result = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("o") + "' --set model.nope=1");
  EXPECT_EQ(result.exit_code, kExitBadInput) << result.output;
  EXPECT_NE(result.output.find("model.nope"), std::string::npos) << result.output;
  result = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("o") + "' --estimator ekf");
  EXPECT_EQ(result.exit_code, kExitBadInput) << result.output;
  result = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("o") +
                            "' --no-figures --set health.eps=5 --set model.baro_std=2");
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(testing::read_file(dir.file("o/summary.json")).find("\"eps\": 5.0"), std::string::npos);
}

}  // namespace
}  // namespace copterhealth
