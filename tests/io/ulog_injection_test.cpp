// The field test bench's injector: every topic of the injected log is compared with the source
// (only the fields and the window a SPEC names may differ), the altered values against hand
// derivations, dropouts and appended data, determinism, refusals, and the shared flight logs.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>

#include "copterhealth/core/error.hpp"
#include "copterhealth/fieldtest/fault.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "copterhealth/io/px4_flight.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/io/ulog.hpp"
#include "copterhealth/io/ulog_injection.hpp"
#include "support/cli.hpp"
#include "support/flightlogs.hpp"
#include "support/ulog_bytes.hpp"

namespace copterhealth {
namespace {

using fieldtest::parse_fault_spec;
using io::ULog;
using test_support::f32;
using test_support::le;
using test_support::ULogWriter;

constexpr std::uint64_t kStart = 1'000'000;  // header timestamp [µs]

/// A synthetic flight of 20 s at 10 Hz with every topic the injector edits, a topic it never
/// touches, messages and parameters; `appended` adds an appended-data section at the end.
std::string synthetic_log(bool appended = false) {
  ULogWriter w(1, kStart);
  w.flag_bits(0, appended ? 1 : 0)
      .format("vehicle_gps_position:uint64_t timestamp;uint64_t time_utc_usec;int32_t lat;int32_t lon;int32_t alt;"
              "float eph;float epv;float vel_n_m_s;float vel_e_m_s;float vel_d_m_s;uint8_t fix_type;"
              "uint8_t satellites_used;uint8_t[2] _padding0;")
      .format("vehicle_air_data:uint64_t timestamp;float baro_alt_meter;float baro_pressure_pa;")
      .format("vehicle_magnetometer:uint64_t timestamp;float[3] magnetometer_ga;")
      .format("vehicle_attitude:uint64_t timestamp;float[4] q;")
      .format("vehicle_thrust_setpoint:uint64_t timestamp;float[3] xyz;")
      .format("vehicle_land_detected:uint64_t timestamp;bool landed;")
      .format("other:uint64_t timestamp;float x;")
      .info("char[3] sys_name", "PX4")
      .parameter("float EKF2_MAG_DECL", f32(0.0f))
      .subscribe(0, 0, "vehicle_gps_position")
      .subscribe(0, 1, "vehicle_air_data")
      .subscribe(0, 2, "vehicle_magnetometer")
      .subscribe(0, 3, "vehicle_attitude")
      .subscribe(0, 4, "vehicle_thrust_setpoint")
      .subscribe(0, 5, "vehicle_land_detected")
      .subscribe(0, 6, "other");
  const float yaw = 0.5f;  // level, heading 0.5 rad
  for (int k = 0; k <= 200; ++k) {
    const std::uint64_t t = kStart + std::uint64_t(k) * 100'000;
    if (k == 0 || k == 5) w.data(5, le(t, 8) + char(k == 0));  // airborne from 0.5 s
    w.data(0, le(t, 8) + le(1'700'000'000'000'000ull + t, 8) + le(std::uint32_t(473'565'765 + k), 4) +
                  le(85'189'121, 4) + le(428'924, 4) + f32(0.5f) + f32(0.8f) + f32(0.1f) + f32(0.0f) + f32(0.0f) +
                  char(3) + char(14));  // trailing padding left out, as the logger does
    w.data(1, le(t, 8) + f32(275.0f + 0.01f * float(k)) + f32(98061.0f));
    w.data(2, le(t, 8) + f32(0.2f * std::cos(yaw)) + f32(-0.2f * std::sin(yaw)) + f32(0.4f));
    w.data(3, le(t, 8) + f32(std::cos(yaw / 2)) + f32(0.0f) + f32(0.0f) + f32(std::sin(yaw / 2)));
    w.data(4, le(t, 8) + f32(0.0f) + f32(0.0f) + f32(-0.5f));
    w.data(6, le(t, 8) + f32(float(k)));
    if (k % 50 == 0) w.log('6', t, "a logged message");
    if (k % 20 == 0) w.sync();
  }
  std::string bytes = w.bytes();
  if (appended) {
    const std::size_t offset = bytes.size();
    bytes += ULogWriter().multi(false, "char[5] hardfault_plain", "dump1").bytes().substr(16);
    bytes.replace(16 + 3 + 16, 8, le(offset, 8));
  }
  return bytes;
}

io::InjectedLog inject(const std::string& bytes, const std::vector<std::string>& specs, std::uint64_t seed = 1) {
  std::vector<fieldtest::FaultSpec> faults;
  for (const auto& s : specs) faults.push_back(parse_fault_spec(s));
  return io::inject_faults(std::as_bytes(std::span(bytes.data(), bytes.size())), "synthetic.ulg", faults, seed);
}

ULog parse(const std::vector<std::byte>& bytes) { return ULog::parse(bytes, "injected.ulg"); }

/// The values of one field as bytes, for comparisons that treat NaN like any value.
std::vector<std::uint64_t> field_bits(const ULog& log, const std::string& topic, unsigned instance,
                                      const std::string& field) {
  const auto series = log.series(topic, instance, field);
  std::vector<std::uint64_t> bits(series->values.size());
  if (!bits.empty()) std::memcpy(bits.data(), series->values.data(), bits.size() * sizeof(double));
  return bits;
}

/// Everything but (`topic`, `fields`) inside [from_us, to_us) is the same in both logs: header,
/// definitions, info, parameters, messages, every other topic and every other sample. With
/// `dropped`, the samples of the altered topics inside the window are gone instead.
void expect_only_window_changed(const ULog& source, const ULog& injected, const std::set<std::string>& topics,
                                const std::set<std::string>& fields, std::uint64_t from_us, std::uint64_t to_us,
                                bool dropped = false) {
  EXPECT_EQ(injected.warning_count(), 0u) << (injected.warnings().empty() ? "" : injected.warnings()[0].message);
  EXPECT_EQ(injected.start_timestamp_us(), source.start_timestamp_us());
  ASSERT_EQ(injected.formats().size(), source.formats().size());
  for (const auto& [name, format] : source.formats()) EXPECT_EQ(injected.formats().at(name).size, format.size) << name;
  EXPECT_EQ(injected.info().size(), source.info().size());
  for (const auto& [key, value] : source.info()) EXPECT_EQ(injected.info().at(key).bytes, value.bytes) << key;
  for (const auto& [key, value] : source.parameters()) EXPECT_EQ(injected.parameters().at(key).bytes, value.bytes) << key;
  EXPECT_EQ(injected.multi_info().size(), source.multi_info().size());
  ASSERT_EQ(injected.logged_messages().size(), source.logged_messages().size());
  for (std::size_t i = 0; i < source.logged_messages().size(); ++i)
    EXPECT_EQ(injected.logged_messages()[i].text, source.logged_messages()[i].text);
  ASSERT_EQ(injected.subscriptions().size(), source.subscriptions().size());
  for (const auto& s : source.subscriptions()) {
    if (!s.problem.empty()) continue;
    const auto& before = *source.timestamps(s.topic, s.instance);
    const auto& after = *injected.timestamps(s.topic, s.instance);
    // Topics as the labels name them: "name" for instance 0, "name/N" for the others.
    const bool altered = topics.contains(s.instance == 0 ? s.topic : s.topic + "/" + std::to_string(s.instance));
    std::vector<std::size_t> kept;  // sample index in the source of each injected sample
    for (std::size_t i = 0; i < before.size(); ++i)
      if (!(dropped && altered && before[i] >= from_us && before[i] < to_us)) kept.push_back(i);
    ASSERT_EQ(after.size(), kept.size()) << s.topic;
    for (const auto& field : source.field_names(s.topic, s.instance)) {
      const auto was = field_bits(source, s.topic, s.instance, field), is = field_bits(injected, s.topic, s.instance, field);
      for (std::size_t j = 0; j < kept.size(); ++j) {
        const std::size_t i = kept[j];
        const bool may_differ = altered && fields.contains(field) && before[i] >= from_us && before[i] < to_us;
        if (!may_differ) {
          ASSERT_EQ(is[j], was[i]) << s.topic << "." << field << " sample " << i;
        }
      }
    }
  }
}

constexpr std::uint64_t at(double seconds_since_start) { return kStart + std::uint64_t(seconds_since_start * 1e6 + 0.5); }

struct KindCase {
  const char* spec;
  std::set<std::string> topics, fields;
  bool dropped = false;
};

class InjectionKinds : public ::testing::TestWithParam<KindCase> {};

TEST_P(InjectionKinds, OnlyTheNamedFieldsChangeAndOnlyInTheWindow) {
  const auto& c = GetParam();
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const auto injected = inject(bytes, {c.spec});
  const ULog log = parse(injected.bytes);
  expect_only_window_changed(source, log, c.topics, c.fields, at(5), at(12), c.dropped);
  ASSERT_EQ(injected.labels.faults.size(), 1u);
  EXPECT_EQ(injected.labels.faults[0].samples, 70u);  // 5.0 .. 11.9 s at 10 Hz
  if (c.dropped) {
    EXPECT_LT(injected.bytes.size(), bytes.size());
  } else {
    EXPECT_EQ(injected.bytes.size(), bytes.size());
  }
  EXPECT_EQ(std::set<std::string>(injected.labels.faults[0].topics.begin(), injected.labels.faults[0].topics.end()), c.topics);
}

const std::set<std::string> kGps = {"vehicle_gps_position"}, kBaro = {"vehicle_air_data"}, kMag = {"vehicle_magnetometer"};
const std::set<std::string> kPosition = {"lat", "lon", "alt"}, kMagField = {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]"};
const std::set<std::string> kGpsAll = {"time_utc_usec", "lat", "lon", "alt", "eph", "epv", "vel_n_m_s", "vel_e_m_s",
                                       "vel_d_m_s", "fix_type", "satellites_used"};

INSTANTIATE_TEST_SUITE_P(
    EveryKind, InjectionKinds,
    ::testing::Values(
        KindCase{"gps.noise:std=3,start=5,duration=7", kGps, kPosition},
        KindCase{"gps.noise:std=3,std_v=1,accuracy=degrade,start=5,duration=7", kGps, {"lat", "lon", "alt", "eph", "epv"}},
        KindCase{"gps.drift:rate=1,start=5,duration=7", kGps, kPosition},
        KindCase{"gps.drift:rate=1,velocity=follow,start=5,duration=7", kGps,
                 {"lat", "lon", "alt", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s"}},
        KindCase{"gps.stuck:start=5,duration=7", kGps, kGpsAll},
        KindCase{"gps.dropout:start=5,duration=7", kGps, {}, true},
        KindCase{"gps.satellites:count=3,start=5,duration=7", kGps, {"satellites_used"}},
        KindCase{"gps.satellites:count=4,fix=2,accuracy=degrade,start=5,duration=7", kGps,
                 {"satellites_used", "fix_type", "eph", "epv"}},
        KindCase{"gps.jamming:start=5,duration=7", kGps, {"eph", "epv"}},
        KindCase{"baro.noise:std=2,start=5,duration=7", kBaro, {"baro_alt_meter", "baro_pressure_pa"}},
        KindCase{"baro.drift:rate=0.5,start=5,duration=7", kBaro, {"baro_alt_meter", "baro_pressure_pa"}},
        KindCase{"baro.stuck:start=5,duration=7", kBaro, {"baro_alt_meter", "baro_pressure_pa"}},
        KindCase{"baro.dropout:start=5,duration=7", kBaro, {}, true},
        KindCase{"mag.noise:std=0.05,start=5,duration=7", kMag, kMagField},
        KindCase{"mag.bias:x=0.1,z=-0.2,start=5,duration=7", kMag, kMagField},
        KindCase{"mag.rotation:deg=30,start=5,duration=7", kMag, kMagField},
        KindCase{"mag.disturbance:gain=0.3,start=5,duration=7", kMag, kMagField},
        KindCase{"mag.stuck:start=5,duration=7", kMag, kMagField},
        KindCase{"mag.dropout:start=5,duration=7", kMag, {}, true}));

// ---- the altered values, derived by hand -------------------------------------------------------

double value(const ULog& log, const std::string& topic, const std::string& field, std::size_t i) {
  return log.series(topic, 0, field)->values[i];
}

TEST(Injection, GpsDriftMovesThePositionTheReaderSeesByRateTimesTime) {
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const ULog log = parse(inject(bytes, {"gps.drift:rate=2,offset=1,direction=east,start=5,duration=7"}).bytes);
  for (std::size_t i : {60u, 100u, 115u}) {  // 6.0, 10.0, 11.5 s: 1 + 2 (t - 5) m east
    const double lat = value(source, "vehicle_gps_position", "lat", i) * 1e-7;
    const auto ned = io::geodetic_to_ned(value(log, "vehicle_gps_position", "lat", i) * 1e-7,
                                         value(log, "vehicle_gps_position", "lon", i) * 1e-7, 0, lat,
                                         value(source, "vehicle_gps_position", "lon", i) * 1e-7, 0);
    const double expected = 1.0 + 2.0 * (double(i) / 10.0 - 5.0);
    EXPECT_NEAR(ned[1], expected, 0.012) << i;  // lon is stored in 1e-7 deg: 8 mm at this latitude
    EXPECT_NEAR(ned[0], 0.0, 1e-9);
  }
  EXPECT_EQ(value(log, "vehicle_gps_position", "lat", 150), value(source, "vehicle_gps_position", "lat", 150));
}

TEST(Injection, GpsNoiseHasTheRequestedSpread) {
  // 70 fixes; the sample std of N(0, 5^2) draws is within 30% of 5 with overwhelming probability.
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const ULog log = parse(inject(bytes, {"gps.noise:std=5,std_v=1,start=5,duration=7"}).bytes);
  double north = 0, down = 0;
  for (std::size_t i = 50; i < 120; ++i) {
    const double dn = (value(log, "vehicle_gps_position", "lat", i) - value(source, "vehicle_gps_position", "lat", i)) *
                      1e-7 * std::numbers::pi / 180 * 6378137.0;
    const double dd = -(value(log, "vehicle_gps_position", "alt", i) - value(source, "vehicle_gps_position", "alt", i)) * 1e-3;
    north += dn * dn;
    down += dd * dd;
  }
  EXPECT_NEAR(std::sqrt(north / 70), 5.0, 1.5);
  EXPECT_NEAR(std::sqrt(down / 70), 1.0, 0.3);
}

TEST(Injection, BaroDriftKeepsPressureAndAltitudeConsistent) {
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const ULog log = parse(inject(bytes, {"baro.drift:rate=0.5,start=5,duration=7"}).bytes);
  for (std::size_t i : {50u, 80u, 119u}) {
    const double dh = 0.5 * (double(i) / 10.0 - 5.0);
    EXPECT_NEAR(value(log, "vehicle_air_data", "baro_alt_meter", i) - value(source, "vehicle_air_data", "baro_alt_meter", i),
                dh, 1e-4);
    const double moved = io::pressure_altitude(value(log, "vehicle_air_data", "baro_pressure_pa", i)) -
                         io::pressure_altitude(value(source, "vehicle_air_data", "baro_pressure_pa", i));
    EXPECT_NEAR(moved, dh, 0.01) << i;  // float pressure: 0.008 Pa ~ 1 mm
  }
}

TEST(Injection, MagRotationTurnsTheHeadingAndDisturbanceFollowsTheThrottle) {
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const ULog rotated = parse(inject(bytes, {"mag.rotation:deg=30,start=5,duration=7"}).bytes);
  const ULog disturbed = parse(inject(bytes, {"mag.disturbance:gain=0.3,start=5,duration=7"}).bytes);
  auto heading = [](const ULog& log, std::size_t i) {  // level vehicle: psi = atan2(-m_y, m_x)
    return std::atan2(-value(log, "vehicle_magnetometer", "magnetometer_ga[1]", i),
                      value(log, "vehicle_magnetometer", "magnetometer_ga[0]", i));
  };
  EXPECT_NEAR(heading(source, 70), 0.5, 1e-6);
  EXPECT_NEAR(heading(rotated, 70), 0.5 + 30 * std::numbers::pi / 180, 1e-6);
  EXPECT_NEAR(value(rotated, "vehicle_magnetometer", "magnetometer_ga[2]", 70), 0.4, 1e-6);
  // Throttle |xyz[2]| = 0.5: 0.15 gauss along body z.
  EXPECT_NEAR(value(disturbed, "vehicle_magnetometer", "magnetometer_ga[2]", 70), 0.55, 1e-6);
  EXPECT_EQ(value(disturbed, "vehicle_magnetometer", "magnetometer_ga[0]", 70),
            value(source, "vehicle_magnetometer", "magnetometer_ga[0]", 70));
}

TEST(Injection, StuckRepeatsTheLastSampleBeforeTheWindowAndSatellitesFall) {
  const std::string bytes = synthetic_log();
  const ULog source = ULogWriter::parse_bytes(bytes);
  const ULog stuck = parse(inject(bytes, {"gps.stuck:start=5,duration=7"}).bytes);
  for (std::size_t i = 50; i < 120; ++i) {
    EXPECT_EQ(value(stuck, "vehicle_gps_position", "lat", i), value(source, "vehicle_gps_position", "lat", 49));
    EXPECT_EQ(value(stuck, "vehicle_gps_position", "time_utc_usec", i), value(source, "vehicle_gps_position", "time_utc_usec", 49));
    EXPECT_EQ(stuck.timestamps("vehicle_gps_position")->at(i), source.timestamps("vehicle_gps_position")->at(i));
  }
  const ULog few = parse(inject(bytes, {"gps.satellites:count=4,accuracy=degrade,start=5,duration=7"}).bytes);
  EXPECT_EQ(value(few, "vehicle_gps_position", "satellites_used", 60), 4);
  EXPECT_NEAR(value(few, "vehicle_gps_position", "eph", 60), 0.5 * std::sqrt(14.0 / 4.0), 1e-6);
}

TEST(Injection, DropoutMovesTheAppendedOffsetsAndTheAppendedDataIsStillRead) {
  const std::string bytes = synthetic_log(true);
  const ULog source = ULogWriter::parse_bytes(bytes);
  ASSERT_EQ(source.multi_info().at("hardfault_plain").size(), 1u);
  const auto injected = inject(bytes, {"gps.dropout:start=5,duration=7", "mag.dropout:start=5,duration=7"});
  const ULog log = parse(injected.bytes);
  EXPECT_EQ(log.warning_count(), 0u);
  EXPECT_EQ(log.multi_info().at("hardfault_plain").size(), 1u);
  EXPECT_EQ(log.flag_bits()->appended_offsets[0], source.flag_bits()->appended_offsets[0] - (bytes.size() - injected.bytes.size()));
  EXPECT_EQ(log.subscription("vehicle_gps_position")->samples, 201u - 70u);
  EXPECT_EQ(log.subscription("vehicle_magnetometer")->samples, 201u - 70u);
  EXPECT_EQ(log.sync_count(), source.sync_count());
}

TEST(Injection, IsDeterministicForASeedAndLabelsTheFaults) {
  const std::string bytes = synthetic_log();
  const std::vector<std::string> specs = {"gps.noise:std=3,start=5,duration=7", "baro.noise:std=1,start=2"};
  const auto a = inject(bytes, specs, 7), b = inject(bytes, specs, 7), c = inject(bytes, specs, 8);
  EXPECT_EQ(a.bytes, b.bytes);
  EXPECT_NE(a.bytes, c.bytes);
  const auto& labels = a.labels;
  EXPECT_EQ(labels.source, "synthetic.ulg");
  EXPECT_EQ(labels.sha256, io::sha256_hex(std::as_bytes(std::span(bytes.data(), bytes.size()))));
  ASSERT_EQ(labels.faults.size(), 2u);
  EXPECT_EQ(labels.faults[0].expected_mode, 2);
  EXPECT_EQ(labels.faults[1].expected_mode, 3);
  EXPECT_DOUBLE_EQ(labels.faults[0].start_boot_s, 6.0);
  EXPECT_DOUBLE_EQ(labels.faults[0].end_boot_s, 13.0);
  EXPECT_DOUBLE_EQ(labels.faults[1].end_log_s, 20.0);  // no duration: to the end of the log
  EXPECT_EQ(labels.faults[1].samples, 181u);           // 2.0 .. 20.0 s, the last sample included
  ASSERT_EQ(labels.airborne_boot_s.size(), 1u);
  EXPECT_DOUBLE_EQ(labels.airborne_boot_s[0].first, 1.5);
  // The SHA-256 of "abc" (FIPS 180-2, appendix B.1).
  const std::string abc = "abc";
  EXPECT_EQ(io::sha256_hex(std::as_bytes(std::span(abc.data(), abc.size()))),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Injection, LabelsRoundTripThroughTheirJson) {
  const auto injected = inject(synthetic_log(), {"mag.bias:x=0.1,start=3,duration=4"});
  const auto path = std::filesystem::temp_directory_path() / "copterhealth-labels-roundtrip.labels.json";
  {
    io::AtomicOutputFile out(path);
    out.stream() << io::labels_json(injected.labels).dump(2);
    out.commit();
  }
  const auto read = io::read_labels(path.string());
  std::filesystem::remove(path);
  ASSERT_EQ(read.faults.size(), 1u);
  EXPECT_EQ(read.faults[0].expected_mode, 4);
  EXPECT_DOUBLE_EQ(read.faults[0].start_boot_s, 4.0);
  EXPECT_DOUBLE_EQ(read.faults[0].end_boot_s, 8.0);
  EXPECT_EQ(read.airborne_boot_s, injected.labels.airborne_boot_s);
}

TEST(Injection, RefusesWhatItCannotDoNamingTheSpec) {
  const std::string bytes = synthetic_log();
  auto message = [&](const std::vector<std::string>& specs) -> std::string {
    try {
      inject(bytes, specs);
    } catch (const InputError& e) {
      return e.what();
    }
    return "accepted";
  };
  EXPECT_NE(message({"gps.noise:std=3,start=15,duration=10"}).find("outside the log"), std::string::npos);
  EXPECT_NE(message({"gps.noise:std=3,start=25"}).find("outside the log"), std::string::npos);
  EXPECT_NE(message({"gps.stuck:start=0,duration=1"}).find("before the window"), std::string::npos);
  EXPECT_NE(message({"lidar.noise:std=1,start=1"}).find("unknown sensor 'lidar'"), std::string::npos);
  EXPECT_NE(message({"baro.satellites:count=1,start=1"}).find("unknown kind 'satellites' for baro"), std::string::npos);
  EXPECT_NE(message({"gps.noise:sigma=1,start=1"}).find("unknown key 'sigma'"), std::string::npos);
  EXPECT_NE(message({"gps.noise:std=1"}).find("start is required"), std::string::npos);
  EXPECT_NE(message({"gps.noise:start=1"}).find("std is required"), std::string::npos);
  EXPECT_NE(message({"gps.noise:std=-1,start=1"}).find("std = '-1'"), std::string::npos);
  EXPECT_NE(message({"gps.noise:std=1,start=1,duration=0"}).find("duration"), std::string::npos);
  EXPECT_NE(message({"gps.drift:start=1"}).find("needs rate"), std::string::npos);
  EXPECT_NE(message({"gps.drift:rate=1,direction=west,start=1"}).find("north, east, down, up"), std::string::npos);
  EXPECT_NE(message({"gps.noise:std=1,std=2,start=1"}).find("given twice"), std::string::npos);

  // A log without the sensor's topics.
  ULogWriter w(1, kStart);
  w.flag_bits(0, 0).format("other:uint64_t timestamp;float x;").subscribe(0, 0, "other");
  for (int k = 0; k < 50; ++k) w.data(0, le(kStart + std::uint64_t(k) * 100'000, 8) + f32(1.0f));
  const std::string none = w.bytes();
  try {
    io::inject_faults(std::as_bytes(std::span(none.data(), none.size())), "none.ulg",
                      {parse_fault_spec("baro.noise:std=1,start=1")}, 1);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no vehicle_air_data or sensor_baro samples"), std::string::npos) << e.what();
  }
}

// ---- the shared PX4 flight logs -----------------------------------------------------------------

struct SharedCase {
  const char* spec;
  std::set<std::string> topics, fields;
  bool dropped = false;
};

TEST(InjectionOnSharedLogs, EveryKindOnTheOctocopterChangesOnlyWhatItNames) {
  const std::string path = test::flightlog_path("px4_cubeorange_octo_lowbatt_failsafe_kill.ulg");
  if (path.empty()) GTEST_SKIP() << "shared flight logs not found";
  const std::string bytes = io::read_text_file(path);
  const ULog source = ULogWriter::parse_bytes(bytes);
  const std::set<std::string> gps = {"vehicle_gps_position", "sensor_gps"};
  const std::set<std::string> gps_position = {"lat", "lon", "alt", "alt_ellipsoid"};
  const std::set<std::string> baro = {"vehicle_air_data", "sensor_baro"};
  const std::set<std::string> baro_fields = {"baro_alt_meter", "baro_pressure_pa", "pressure"};
  const std::set<std::string> mag_fields = {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]", "x", "y", "z"};
  std::set<std::string> gps_all, baro_all, mag_all;
  for (const auto& t : gps)
    for (const auto& f : source.field_names(t)) gps_all.insert(f);
  for (const auto& t : baro)
    for (const auto& f : source.field_names(t)) baro_all.insert(f);
  for (const auto& t : {"vehicle_magnetometer", "sensor_mag"})
    for (const auto& f : source.field_names(t)) mag_all.insert(f);
  gps_all.erase("timestamp");
  gps_all.erase("timestamp_sample");
  baro_all.erase("timestamp");
  baro_all.erase("timestamp_sample");
  mag_all.erase("timestamp");
  mag_all.erase("timestamp_sample");
  const std::vector<SharedCase> cases = {
      {"gps.noise:std=5,start=30,duration=20", gps, gps_position},
      {"gps.drift:rate=0.5,velocity=follow,accuracy=degrade,start=30,duration=20", gps,
       {"lat", "lon", "alt", "alt_ellipsoid", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s", "vel_m_s", "cog_rad", "eph", "epv"}},
      {"gps.stuck:start=30,duration=20", gps, gps_all},
      {"gps.dropout:start=30,duration=20", gps, {}, true},
      {"gps.satellites:count=3,fix=2,accuracy=degrade,start=30,duration=20", gps,
       {"satellites_used", "fix_type", "eph", "epv", "hdop", "vdop", "s_variance_m_s"}},
      {"gps.jamming:std=2,start=30,duration=20", gps,
       {"lat", "lon", "alt", "alt_ellipsoid", "jamming_indicator", "jamming_state", "noise_per_ms", "eph", "epv",
        "s_variance_m_s"}},
      {"baro.noise:std=1,start=30,duration=20", baro, baro_fields},
      {"baro.drift:rate=0.1,start=30,duration=20", baro, baro_fields},
      {"baro.stuck:start=30,duration=20", baro, baro_all},
      {"baro.dropout:start=30,duration=20", baro, {}, true},
      {"mag.noise:std=0.05,start=30,duration=20", {"vehicle_magnetometer", "sensor_mag/1"}, mag_fields},
      {"mag.bias:x=0.2,start=30,duration=20", {"vehicle_magnetometer"}, mag_fields},
      {"mag.rotation:deg=45,start=30,duration=20", {"vehicle_magnetometer"}, mag_fields},
      {"mag.disturbance:gain=0.3,start=30,duration=20", {"vehicle_magnetometer"}, mag_fields},
      {"mag.stuck:start=30,duration=20", {"vehicle_magnetometer", "sensor_mag/1"}, mag_all},
      {"mag.dropout:start=30,duration=20", {"vehicle_magnetometer", "sensor_mag/1"}, {}, true},
  };
  const std::uint64_t from = source.start_timestamp_us() + 30'000'000, to = from + 20'000'000;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.spec);
    const auto injected = io::inject_faults(std::as_bytes(std::span(bytes.data(), bytes.size())), path,
                                            {parse_fault_spec(c.spec)}, 3);
    const ULog log = parse(injected.bytes);
    expect_only_window_changed(source, log, c.topics, c.fields, from, to, c.dropped);
    const auto& altered = injected.labels.faults.at(0).topics;
    EXPECT_EQ(std::set<std::string>(altered.begin(), altered.end()), c.topics);
    // The evaluator still reads the injected log.
    EXPECT_NO_THROW(io::read_px4_flight(log));
  }
}

// ---- the CLI and the development suite ---------------------------------------------------------

TEST(InjectCli, RefusesABadSpecWritingNothingAndScoresWhatItWrites) {
  testing::TemporaryDirectory dir;
  const std::string log = (dir.path() / "synthetic.ulg").string(), out = (dir.path() / "out" / "f.ulg").string();
  {
    std::ofstream file(log, std::ios::binary);
    const std::string bytes = synthetic_log();
    file.write(bytes.data(), std::streamsize(bytes.size()));
  }
  auto bad = testing::run_cli("inject --input '" + log + "' --fault gps.nois:std=1,start=1 --out '" + out + "'");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("unknown kind 'nois' for gps"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "out"));
  bad = testing::run_cli("inject --input '" + log + "' --fault gps.noise:std=1,start=30 --out '" + out + "'");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("outside the log"), std::string::npos) << bad.output;

  const auto good = testing::run_cli("inject --input '" + log + "' --fault baro.drift:offset=5,start=5,duration=7 --out '" + out + "'");
  ASSERT_EQ(good.exit_code, 0) << good.output;
  const auto labels = io::read_labels((dir.path() / "out" / "f.labels.json").string());
  ASSERT_EQ(labels.faults.size(), 1u);
  EXPECT_EQ(labels.faults[0].expected_mode, 3);
  // A detector's output written by hand: baro from 5.5 s on.
  const std::string flight = (dir.path() / "flight.csv").string();
  {
    std::ofstream csv(flight);
    csv << "t,mode_id,mu_1,mu_2,mu_3,mu_4\n";
    for (int k = 0; k < 200; ++k) {
      const double t = 1.0 + 0.1 * k;
      const bool baro = t >= 6.5 && t < 13.0;
      csv << t << "," << (baro ? 3 : 1) << "," << (baro ? 0 : 1) << ",0," << (baro ? 1 : 0) << ",0\n";
    }
  }
  const auto scored = testing::run_cli("score --labels '" + (dir.path() / "out" / "f.labels.json").string() +
                                       "' --flight '" + flight + "' --json '" + (dir.path() / "s.json").string() + "'");
  ASSERT_EQ(scored.exit_code, 0) << scored.output;
  const auto json = nlohmann::json::parse(io::read_text_file((dir.path() / "s.json").string()));
  EXPECT_TRUE(json["cases"][0]["detected"].get<bool>());
  EXPECT_NEAR(json["cases"][0]["delay_s"].get<double>(), 0.5, 1e-9);
  const auto unpaired = testing::run_cli("score --labels a.json --labels b.json --flight '" + flight + "'");
  EXPECT_EQ(unpaired.exit_code, 2) << unpaired.output;
}

TEST(FieldSuite, TheSubsetCiScoresRunsEndToEnd) {
  const auto logs = test::flightlog_dir();
  if (!logs || test::flightlog_path("px4_fmuv3_quad_mission_rtl.ulg").empty()) GTEST_SKIP() << "shared flight logs not found";
  testing::TemporaryDirectory dir;
  const std::string script = std::string(COPTERHEALTH_TEST_DATA_DIR) + "/../../scripts/field_suite.py";
  const std::string command = "python3 '" + script + "' --subset --cli '" COPTERHEALTH_CLI "' --logs '" + *logs +
                              "' --out '" + dir.path().string() + "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const auto scores = nlohmann::json::parse(io::read_text_file((dir.path() / "scores.json").string()));
  ASSERT_EQ(scores["cases"].size(), 4u);
  std::map<std::string, nlohmann::json> cases;
  for (const auto& c : scores["cases"]) cases[c["name"].get<std::string>()] = c;
  // The clean quad mission is a clean negative for today's evaluator, and a 5 m barometer step
  // is found within a second (docs/real-flights.md).
  EXPECT_TRUE(cases.at("quad-clean")["clean"].get<bool>());
  EXPECT_TRUE(cases.at("quad-baro-step-5m")["detected"].get<bool>());
  EXPECT_LT(cases.at("quad-baro-step-5m")["delay_s"].get<double>(), 1.0);
  EXPECT_TRUE(cases.at("quad-gps-drift-1")["position_error_p95_m"].is_number());
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "table.md"));
}

}  // namespace
}  // namespace copterhealth
