// The ArduPilot DataFlash reader against the inventory of the shared crash log (TOPICS.md,
// written by a separate parser) and DroneKit-LA's numbers quoted in SOURCES.md; cut and random
// input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/dataflash.hpp"
#include "support/cli.hpp"
#include "support/flightlogs.hpp"

namespace copterhealth {
namespace {

std::string crash_log_path() { return test::flightlog_path("ardupilot_copter_log171_compass_ekf_crash.bin"); }

#define REQUIRE_CRASH_LOG(variable)                                                                   \
  const std::string variable = crash_log_path();                                                     \
  if (variable.empty()) GTEST_SKIP() << "shared ArduPilot log not found (put shared/ beside the source tree)"

TEST(DataFlash, CrashLogMatchesTheInventory) {
  REQUIRE_CRASH_LOG(path);
  const auto log = io::DataFlashLog::read(path);
  EXPECT_EQ(log.skipped_bytes(), 0u);  // TOPICS.md: "Undecodable bytes skipped: 0"
  const std::map<std::string, std::size_t> expected = {
      {"AHR2", 2359}, {"ATT", 2383},  {"BAR2", 2383}, {"BARO", 2383}, {"CTUN", 2383}, {"CURR", 2384},
      {"EKF1", 2383}, {"EKF4", 2383}, {"GPS", 1199},  {"IMU", 11916}, {"IMU3", 11916}, {"MAG", 2384},
      {"MAG3", 2383}, {"NTUN", 2018}, {"PARM", 491},  {"RCOU", 11916}, {"UBX3", 1203}, {"MODE", 3}};
  for (const auto& [name, count] : expected) EXPECT_EQ(log.count(name), count) << name;
  const auto time = log.column("ATT", "TimeMS");
  ASSERT_TRUE(time);
  EXPECT_NEAR(time->front() / 1000.0, 11.478, 5e-4);
  EXPECT_NEAR(time->back() / 1000.0, 253.981, 5e-4);
  EXPECT_FALSE(log.column("PARM", "Name"));  // text
  EXPECT_FALSE(log.column("ATT", "NoSuchColumn"));
}

TEST(DataFlash, CrashLogShowsTheFaultyThirdCompassAndTheEkfRejection) {
  REQUIRE_CRASH_LOG(path);
  const auto log = io::DataFlashLog::read(path);
  auto magnitude_range = [&](const std::string& name) {
    const auto x = *log.column(name, "MagX"), y = *log.column(name, "MagY"), z = *log.column(name, "MagZ");
    double lo = 1e300, hi = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double b = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]);
      lo = std::min(lo, b);
      hi = std::max(hi, b);
    }
    return std::pair(lo, hi);
  };
  // SOURCES.md (in flight): MAG3 |B| 171-1323 mGauss, MAG 571-632; over the whole log the
  // range can only be wider.
  const auto [lo3, hi3] = magnitude_range("MAG3");
  EXPECT_LE(lo3, 172.0);
  EXPECT_GE(hi3, 1322.0);
  const auto [lo1, hi1] = magnitude_range("MAG");
  EXPECT_LT(hi1, 1.5 * 632.0);  // the first compass stays sane
  const auto sv = *log.column("EKF4", "SV");
  EXPECT_NEAR(*std::max_element(sv.begin(), sv.end()), 3.09, 0.01);  // velocity test ratio peak
}

TEST(DataFlash, CutFileIsReadUpToTheCutAndRandomBytesAreRefused) {
  REQUIRE_CRASH_LOG(path);
  const std::string bytes = testing::read_file(path);
  const auto full = io::DataFlashLog::read(path);
  const std::string half = bytes.substr(0, bytes.size() / 2 + 7);  // mid-message
  const auto cut = io::DataFlashLog::parse(std::as_bytes(std::span(half.data(), half.size())), "cut");
  EXPECT_GT(cut.count("IMU"), full.count("IMU") / 3);
  EXPECT_LT(cut.count("IMU"), full.count("IMU"));
  std::mt19937 rng(5);
  std::string noise(100000, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xFF);
  EXPECT_THROW(io::DataFlashLog::parse(std::as_bytes(std::span(noise.data(), noise.size())), "noise"), InputError);
  // Random bytes after the real formats: read, skipped byte by byte, never out of bounds.
  const std::string mixed = bytes.substr(0, 200000) + noise;
  const auto tail = io::DataFlashLog::parse(std::as_bytes(std::span(mixed.data(), mixed.size())), "mixed");
  EXPECT_GT(tail.skipped_bytes(), 50000u);
}

TEST(DataFlash, NameRedefinedWithAnotherLayoutKeepsItsFirstLayout) {
  // The fuzzer's first find (docs/robustness.md): FMT TST "f" (columns A,B), one message, then
  // FMT TST "ff", one message. column("TST", "B") read the second field of the first row, which
  // has one, out of bounds. Now the name keeps its first layout and the wider message is skipped
  // whole. File written by tests/fuzz/make_dataflash_seed.py.
  const std::string bytes =
      testing::read_file(std::string(COPTERHEALTH_TEST_DATA_DIR) + "/dataflash/crashes/format_redefined_wider.bin");
  const auto log = io::DataFlashLog::parse(std::as_bytes(std::span(bytes.data(), bytes.size())), "redefined");
  ASSERT_EQ(log.formats().count("TST"), 1u);
  EXPECT_EQ(log.formats().at("TST").format, "f");
  EXPECT_EQ(log.count("TST"), 1u);
  EXPECT_EQ(log.skipped_bytes(), 0u);  // the second message was framed, not skipped byte by byte
  const auto a = log.column("TST", "A");
  ASSERT_TRUE(a);
  EXPECT_EQ(*a, std::vector<double>{1.0});
  EXPECT_FALSE(log.column("TST", "B"));  // a column without a format character
}

}  // namespace
}  // namespace copterhealth

namespace copterhealth {
namespace {

double compass_fraction(const std::string& summary) {
  const auto at = summary.find("\"compass\":", summary.find("time_fraction_recognised"));
  return at == std::string::npos ? -1.0 : std::stod(summary.substr(at + 10));
}

TEST(EvaluateDataFlash, FaultyThirdCompassIsRecognisedAndTheFirstIsNot) {
  REQUIRE_CRASH_LOG(path);
  testing::TemporaryDirectory dir;
  for (const std::string compass : {"MAG", "MAG3"}) {
    const auto result = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file(compass) +
                                         "' --no-figures --compass " + compass);
    ASSERT_EQ(result.exit_code, 0) << result.output;
  }
  const double first = compass_fraction(testing::read_file(dir.file("MAG/summary.json")));
  const double third = compass_fraction(testing::read_file(dir.file("MAG3/summary.json")));
  EXPECT_GE(first, 0.0);
  EXPECT_LT(first, 0.01);
  EXPECT_GT(third, 0.05);
  const auto missing = testing::run_cli("evaluate --input '" + path + "' --out '" + dir.file("x") +
                                        "' --no-figures --compass MAG9");
  EXPECT_EQ(missing.exit_code, kExitBadInput) << missing.output;
  EXPECT_NE(missing.output.find("MAG9"), std::string::npos) << missing.output;
}

}  // namespace
}  // namespace copterhealth
