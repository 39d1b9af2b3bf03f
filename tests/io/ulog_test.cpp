// The ULog reader: synthetic logs for every message type and corner of the format, conformance
// with pyulog's reference outputs, the real flight logs against their inventory (TOPICS.md),
// robustness to cut, corrupted and random input, the `ulog` CLI verb, and read speed.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/io/ulog.hpp"
#include "support/cli.hpp"
#include "support/flightlogs.hpp"
#include "support/sanitizers.hpp"
#include "support/ulog_bytes.hpp"

namespace copterhealth {
namespace {

using io::ULog;

// ---------------------------------------------------------------------------------------------
// Helpers

using test_support::f32;
using test_support::f64;
using test_support::le;

using test_support::ULogWriter;

/// A minimal log: one format with a timestamp and one float, subscribed as msg_id 0.
ULogWriter simple_log() {
  ULogWriter w;
  w.flag_bits(0, 0).format("pos:uint64_t timestamp;float x;").subscribe(0, 0, "pos");
  return w;
}

std::string sample(std::uint64_t t, float x) { return le(t, 8) + f32(x); }

using test::flightlog_dir;
using test::flightlog_path;

/// Parsed logs are cached: several tests look at the same file.
const ULog& cached_log(const std::string& path) {
  static std::map<std::string, ULog> cache;
  auto found = cache.find(path);
  if (found == cache.end()) found = cache.emplace(path, ULog::read(path)).first;
  return found->second;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> split(const std::string& text, const std::string& separator) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto end = text.find(separator, start);
    parts.push_back(text.substr(start, end - start));
    if (end == std::string::npos) return parts;
    start = end + separator.size();
  }
}

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(' ');
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(' ') - first + 1);
}

std::string fixed3(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", seconds);
  return text;
}

// ---------------------------------------------------------------------------------------------
// Synthetic logs: each message type and each corner of the format

TEST(ULogSynthetic, HeaderVersionAndStartTimestamp) {
  const ULog log = ULogWriter(1, 123456789).parse();
  EXPECT_EQ(log.version(), 1);
  EXPECT_EQ(log.start_timestamp_us(), 123456789u);
  EXPECT_FALSE(log.flag_bits().has_value());
  EXPECT_EQ(log.total_samples(), 0u);
  EXPECT_EQ(log.warning_count(), 0u);
}

TEST(ULogSynthetic, NewerFormatVersionIsReadWithAWarning) {
  ULogWriter w(2);
  w.format("pos:uint64_t timestamp;float x;").subscribe(0, 0, "pos").data(0, sample(5, 1.5f));
  const ULog log = w.parse();
  EXPECT_EQ(log.version(), 2);
  EXPECT_EQ(log.total_samples(), 1u);
  ASSERT_FALSE(log.warnings().empty());
  EXPECT_NE(log.warnings()[0].message.find("version 2"), std::string::npos);
}

TEST(ULogSynthetic, NestedFormatsArraysAndPaddingFlattenLikePyulog) {
  ULogWriter w;
  w.flag_bits(0, 0)
      // `outer` uses `inner` before it is defined (allowed: docs/ulog.md, "Supported").
      .format("outer:uint64_t timestamp;inner[2] pair;int16_t a;inner single;char[3] tag;bool ok;"
              "uint8_t[1] one;uint8_t[2] _padding0;")
      .format("inner:float[2] v;uint8_t flag;uint8_t[3] _padding0;")
      .subscribe(0, 7, "outer");
  const auto inner = [](float a, float b, std::uint8_t flag) {
    return f32(a) + f32(b) + char(flag) + std::string(3, '\x55');
  };
  const std::string record = le(100, 8) + inner(1, 2, 3) + inner(4, 5, 6) + le(std::uint16_t(-300), 2) +
                             inner(7, 8, 9) + "xyz" + char(1) + char(42) + std::string(2, '\0');
  w.data(7, record);
  w.data(7, record.substr(0, record.size() - 2));  // trailing padding left out, as the logger does
  const ULog log = w.parse();
  EXPECT_EQ(log.warning_count(), 0u) << log.warnings()[0].message;
  const std::vector<std::string> expected = {
      "timestamp",    "pair[0].v[0]", "pair[0].v[1]", "pair[0].flag", "pair[1].v[0]", "pair[1].v[1]",
      "pair[1].flag", "a",            "single.v[0]",  "single.v[1]",  "single.flag",  "tag[0]",
      "tag[1]",       "tag[2]",       "ok",           "one"};
  EXPECT_EQ(log.field_names("outer", 0), expected);
  const auto* subscription = log.subscription("outer", 0);
  ASSERT_NE(subscription, nullptr);
  EXPECT_EQ(subscription->record_size, 8u + 3 * 12 + 2 + 3 + 1 + 1 + 2);
  EXPECT_EQ(subscription->logged_size, subscription->record_size - 2);
  EXPECT_EQ(subscription->data_size, 8u + 3 * 9 + 2 + 3 + 1 + 1);  // padding excluded
  EXPECT_EQ(subscription->samples, 2u);
  const std::map<std::string, double> values = {
      {"pair[0].v[0]", 1}, {"pair[0].v[1]", 2}, {"pair[0].flag", 3}, {"pair[1].v[0]", 4}, {"pair[1].flag", 6},
      {"a", -300},         {"single.v[1]", 8},  {"single.flag", 9},  {"tag[1]", 'y'},      {"ok", 1},
      {"one", 42},         {"one[0]", 42},      {"timestamp", 100}};
  for (const auto& [field, value] : values) {
    const auto series = log.series("outer", 0, field);
    ASSERT_TRUE(series.has_value()) << field;
    ASSERT_EQ(series->values.size(), 2u);
    EXPECT_EQ(series->values[0], value) << field;
    EXPECT_EQ(series->values[1], value) << field;
    EXPECT_EQ(series->timestamps, (std::vector<std::uint64_t>{100, 100}));
  }
  // Not numbers, out of range or not fields: no series.
  for (const char* field : {"pair", "pair[2].flag", "pair.flag", "pair[0]", "single", "v", "tag", "tag[3]",
                            "_padding0", "pair[0]._padding0", "one[1]", "a[0]", "a.b", "", "pair[0].v[x]"})
    EXPECT_FALSE(log.series("outer", 0, field).has_value()) << field;
  EXPECT_FALSE(log.series("outer", 1, "a").has_value());
  EXPECT_FALSE(log.series("inner", 0, "flag").has_value());
}

TEST(ULogSynthetic, EveryNumericTypeDecodes) {
  ULogWriter w;
  w.format("all:uint64_t timestamp;int8_t i8;uint8_t u8;int16_t i16;uint16_t u16;int32_t i32;uint32_t u32;"
           "int64_t i64;uint64_t u64;float f;double d;bool b;char c;")
      .subscribe(0, 1, "all");
  w.data(1, le(1, 8) + le(0x80, 1) + le(0xFF, 1) + le(0x8000, 2) + le(0xFFFF, 2) + le(0x80000000u, 4) +
                le(0xFFFFFFFFu, 4) + le(0x8000000000000000ull, 8) + le(0xFFFFFFFFFFFFFFFFull, 8) + f32(-0.1f) +
                f64(1e300) + char(1) + 'A');
  const ULog log = w.parse();
  const std::map<std::string, double> expected = {
      {"i8", -128},   {"u8", 255},         {"i16", -32768},    {"u16", 65535},     {"i32", -2147483648.0},
      {"u32", 4294967295.0}, {"i64", -9223372036854775808.0}, {"u64", 18446744073709551615.0},
      {"f", double(-0.1f)},  {"d", 1e300}, {"b", 1}, {"c", 'A'}};
  for (const auto& [field, value] : expected) {
    const auto series = log.series("all", 0, field);
    ASSERT_TRUE(series) << field;
    EXPECT_EQ(series->values.at(0), value) << field;
  }
  // The CSV keeps 64-bit integers exact, which a double cannot.
  std::ostringstream csv;
  io::write_ulog_csv(log, *log.subscription("all"), csv);
  EXPECT_EQ(csv.str(),
            "timestamp,i8,u8,i16,u16,i32,u32,i64,u64,f,d,b,c\n"
            "1,-128,255,-32768,65535,-2147483648,4294967295,-9223372036854775808,18446744073709551615,"
            "-0.10000000149011612,1e+300,1,65\n");
}

TEST(ULogSynthetic, InfoMultiInfoParametersAndDefaults) {
  ULogWriter w;
  w.flag_bits(1, 0)
      .info("char[3] sys_name", "PX4")
      .info("uint32_t ver_sw_release", le(0x010E00FF, 4))
      .info("int32_t time_ref_utc", le(std::uint32_t(-3600), 4))
      .info("float f", f32(0.5f))
      .info("double d", f64(-2.25))
      .info("uint8_t[3] bytes", std::string("\x01\x02\x03", 3))
      .info("int32_t short", "ab")  // value size does not match the type
      .multi(false, "char[5] perf", "line1")
      .multi(true, "char[5] perf", "line2")
      .multi(false, "char[5] perf", "again")
      .multi(true, "char[5] boot", "cont.")  // a continuation without a start begins a list
      .parameter("int32_t SYS_AUTOSTART", le(4001, 4))
      .parameter("float MC_ROLL_P", f32(6.5f))
      .default_parameter(1, "int32_t SYS_AUTOSTART", le(0, 4))
      .default_parameter(2, "float MC_ROLL_P", f32(6.0f))
      .format("pos:uint64_t timestamp;float x;")
      .subscribe(0, 0, "pos")
      .data(0, sample(2'000'000, 1))
      .parameter("float MC_ROLL_P", f32(7.0f))  // changed in flight
      .parameter("int32_t NEW_PARAM", le(3, 4))
      .data(0, sample(3'000'000, 1))
      .info("char[1] late", "z");  // info may come in the data section too
  const ULog log = w.parse();
  EXPECT_EQ(log.warning_count(), 0u);
  const auto& info = log.info();
  EXPECT_EQ(info.at("sys_name").text(), "PX4");
  EXPECT_EQ(info.at("sys_name").type, "char[3]");
  EXPECT_EQ(std::get<std::uint64_t>(info.at("ver_sw_release").value), 0x010E00FFu);
  EXPECT_EQ(std::get<std::int64_t>(info.at("time_ref_utc").value), -3600);
  EXPECT_EQ(info.at("time_ref_utc").text(), "-3600");
  EXPECT_EQ(info.at("f").number(), 0.5);
  EXPECT_EQ(info.at("d").text(), "-2.25");
  EXPECT_EQ(info.at("bytes").text(), "[1, 2, 3]");
  EXPECT_FALSE(info.at("bytes").number().has_value());
  EXPECT_TRUE(std::holds_alternative<std::monostate>(info.at("short").value));
  EXPECT_EQ(info.at("short").text(), "6162");
  EXPECT_EQ(info.at("late").text(), "z");
  const auto& perf = log.multi_info().at("perf");
  ASSERT_EQ(perf.size(), 2u);
  ASSERT_EQ(perf[0].size(), 2u);
  EXPECT_EQ(perf[0][0].text() + perf[0][1].text(), "line1line2");
  EXPECT_EQ(perf[1].at(0).text(), "again");
  EXPECT_EQ(log.multi_info().at("boot").size(), 1u);
  EXPECT_EQ(log.parameters().at("SYS_AUTOSTART").number(), 4001);
  EXPECT_EQ(log.parameters().at("MC_ROLL_P").number(), 6.5);  // the value when logging started
  EXPECT_EQ(log.parameters().at("NEW_PARAM").number(), 3);
  ASSERT_EQ(log.changed_parameters().size(), 2u);
  EXPECT_EQ(log.changed_parameters()[0].name, "MC_ROLL_P");
  EXPECT_EQ(log.changed_parameters()[0].value.number(), 7.0);
  EXPECT_EQ(log.changed_parameters()[0].timestamp_us, 2'000'000u);
  ASSERT_EQ(log.default_parameters().size(), 2u);
  EXPECT_EQ(log.default_parameters()[1].default_types, 2);
  EXPECT_EQ(log.default_parameters()[1].name, "MC_ROLL_P");
  EXPECT_EQ(log.default_parameters()[1].value.number(), 6.0);
  EXPECT_EQ(log.flag_bits()->compat[0], 1);
}

TEST(ULogSynthetic, MultiInstanceSubscriptionsLoggingSyncDropoutAndUnsubscribe) {
  ULogWriter w = simple_log();
  w.subscribe(1, 5, "pos")
      .data(0, sample(10, 1))
      .data(5, sample(11, -1))
      .log('6', 12, "hello")
      .sync()
      .tagged('3', 77, 13, "tagged")
      .data(0, sample(20, 2))
      .dropout(42)
      .unsubscribe(5)
      .data(5, sample(21, -2));
  const ULog log = w.parse();
  EXPECT_EQ(log.warning_count(), 0u);
  ASSERT_EQ(log.subscriptions().size(), 2u);
  EXPECT_EQ(log.subscriptions()[1].instance, 1);
  EXPECT_EQ(log.subscriptions()[1].msg_id, 5);
  EXPECT_TRUE(log.subscriptions()[1].removed);
  EXPECT_EQ(log.series("pos", 0, "x")->values, (std::vector<double>{1, 2}));
  EXPECT_EQ(log.series("pos", 1, "x")->values, (std::vector<double>{-1, -2}));
  EXPECT_EQ(log.series("pos", 1, "x")->timestamps, (std::vector<std::uint64_t>{11, 21}));
  ASSERT_EQ(log.logged_messages().size(), 2u);
  EXPECT_EQ(log.logged_messages()[0].text, "hello");
  EXPECT_EQ(io::ulog_level_name(log.logged_messages()[0].level), "INFO");
  EXPECT_FALSE(log.logged_messages()[0].tag.has_value());
  EXPECT_EQ(log.logged_messages()[1].tag, 77);
  EXPECT_EQ(log.logged_messages()[1].timestamp_us, 13u);
  EXPECT_EQ(io::ulog_level_name(log.logged_messages()[1].level), "ERROR");
  EXPECT_EQ(log.sync_count(), 1u);
  ASSERT_EQ(log.dropouts().size(), 1u);
  EXPECT_EQ(log.dropouts()[0].duration_ms, 42);
  EXPECT_EQ(log.dropouts()[0].timestamp_us, 20u);
  EXPECT_EQ(log.last_timestamp_us(), 21u);
  EXPECT_EQ(log.message_counts().at('D'), 4u);
  EXPECT_EQ(log.message_counts().at('A'), 2u);
}

TEST(ULogSynthetic, SubscriptionWithoutSamplesGivesEmptySeries) {
  const ULog log = simple_log().parse();
  const auto series = log.series("pos", 0, "x");
  ASSERT_TRUE(series.has_value());
  EXPECT_TRUE(series->values.empty());
  EXPECT_TRUE(series->timestamps.empty());
  std::ostringstream csv;
  io::write_ulog_csv(log, *log.subscription("pos"), csv);
  EXPECT_EQ(csv.str(), "timestamp,x\n");
}

TEST(ULogSynthetic, UnknownMessageTypesAreSkipped) {
  ULogWriter w = simple_log();
  w.message('Z', "future message").message('q', "").data(0, sample(1, 3));
  const ULog log = w.parse();
  EXPECT_EQ(log.series("pos", 0, "x")->values, std::vector<double>{3});
  EXPECT_EQ(log.message_counts().at('Z'), 1u);
  EXPECT_EQ(log.warning_count(), 2u);  // once per unknown type
}

TEST(ULogSynthetic, MessageCutAtTheEndIsDroppedAndTheRestKept) {
  ULogWriter w = simple_log();
  w.data(0, sample(1, 1)).data(0, sample(2, 2));
  const std::string whole = w.bytes();
  for (std::size_t cut = 1; cut < 3 + 2 + 12; ++cut) {  // inside the last message
    const ULog log = ULogWriter::parse_bytes(whole.substr(0, whole.size() - cut));
    EXPECT_EQ(log.series("pos", 0, "x")->values, std::vector<double>{1}) << cut;
    ASSERT_EQ(log.warning_count(), 1u) << cut;
    EXPECT_EQ(log.warnings()[0].offset, whole.size() - 17);
  }
  // A length field that runs far past the end.
  const ULog log = ULogWriter::parse_bytes(whole + le(60000, 2) + "D" + le(0, 2) + "xx");
  EXPECT_EQ(log.total_samples(), 2u);
  EXPECT_NE(log.warnings().at(0).message.find("runs past"), std::string::npos);
}

TEST(ULogSynthetic, ShortLongAndEmptyMessagesAreHandled) {
  ULogWriter w;
  w.format("pad:uint64_t timestamp;uint8_t v;uint8_t[7] _padding0;")
      .subscribe(0, 0, "pad")
      .data(0, le(1, 8) + char(5))                       // trailing padding left out: kept
      .data(0, le(2, 8))                                 // shorter than the data: skipped
      .data(0, le(3, 8) + char(6) + std::string(7, 0) + "extra")  // longer: extra ignored
      .message('D', "")                                  // too short for a msg_id
      .message('L', "3")                                 // too short for a timestamp
      .message('A', "")
      .message('O', "")
      .message('I', "")
      .message('I', std::string("\x09") + "short")       // key runs past the message
      .message('I', std::string("\x03") + "key")         // key without a type
      .message('F', "no colon")
      .message('F', "bad:float")                         // field without a name
      .message('F', "bad2:float[0] x;")                  // zero-length array
      .message('F', "bad3:float[70000] x;")              // impossible array
      .message('S', "short");                            // sync without the magic
  const ULog log = w.parse();
  EXPECT_EQ(log.series("pad", 0, "v")->values, (std::vector<double>{5, 6}));
  EXPECT_EQ(log.formats().count("bad"), 0u);
  EXPECT_EQ(log.formats().count("bad2"), 0u);
  EXPECT_EQ(log.formats().count("bad3"), 0u);
  EXPECT_EQ(log.sync_count(), 1u);
  EXPECT_GE(log.warning_count(), 13u);
}

TEST(ULogSynthetic, UndecodableFormatsAreReportedNotFatal) {
  ULogWriter w;
  w.format("loop_a:uint64_t timestamp;loop_b b;")
      .format("loop_b:loop_a a;")
      .format("self:uint64_t timestamp;self s;")
      .format("unknown_inner:uint64_t timestamp;no_such_type t;")
      .format("big:uint8_t[60000] x;")
      .format("huge:uint64_t timestamp;big[2] twice;")  // 120008 bytes: no message can hold it
      .format("no_stamp:float x;")
      .format("ok:uint64_t timestamp;float x;")
      .subscribe(0, 1, "loop_a")
      .subscribe(0, 2, "self")
      .subscribe(0, 3, "unknown_inner")
      .subscribe(0, 4, "huge")
      .subscribe(0, 5, "no_stamp")
      .subscribe(0, 6, "never_defined")
      .subscribe(0, 7, "ok");
  for (std::uint16_t id = 1; id <= 7; ++id) w.data(id, le(9, 8) + f32(1.25f));
  w.data(99, "no subscription");
  const ULog log = w.parse();
  for (const char* topic : {"loop_a", "self", "unknown_inner", "huge", "no_stamp", "never_defined"}) {
    const auto* subscription = log.subscription(topic);
    ASSERT_NE(subscription, nullptr) << topic;
    EXPECT_FALSE(subscription->problem.empty()) << topic;
    EXPECT_EQ(subscription->samples, 0u) << topic;
    EXPECT_TRUE(log.field_names(topic).empty()) << topic;
  }
  EXPECT_NE(log.subscription("loop_a")->problem.find("loop"), std::string::npos);
  EXPECT_NE(log.subscription("unknown_inner")->problem.find("no_such_type"), std::string::npos);
  EXPECT_NE(log.subscription("huge")->problem.find("larger"), std::string::npos);
  EXPECT_NE(log.formats().at("self").problem.find("loop"), std::string::npos);
  EXPECT_EQ(log.formats().at("big").size, 60000u);
  EXPECT_EQ(log.series("ok", 0, "x")->values, std::vector<double>{1.25});
  EXPECT_EQ(log.total_samples(), 1u);
}

TEST(ULogSynthetic, DeepNestingIsBounded) {
  ULogWriter w;
  // t0 -> t1 -> ... -> t99: deeper than any real log; refused as too deep, never a stack overflow.
  for (int i = 0; i < 100; ++i) w.format("t" + std::to_string(i) + ":uint64_t timestamp;t" + std::to_string(i + 1) + " n;");
  w.format("t100:uint8_t x;").subscribe(0, 0, "t0").subscribe(0, 1, "t90");
  const ULog log = w.parse();
  EXPECT_NE(log.subscription("t0")->problem.find("nested more than"), std::string::npos);
  EXPECT_TRUE(log.subscription("t90")->problem.empty());
  EXPECT_EQ(log.field_names("t90").size(), 11u);
}

TEST(ULogSynthetic, CorruptFramingResynchronisesOnTheNextSyncMessage) {
  ULogWriter w = simple_log();
  w.data(0, sample(1, 1)).raw(std::string("\x05\x00\x01garbage", 10)).data(0, sample(2, 2)).sync().data(0, sample(3, 3));
  const ULog with_sync = w.parse();
  EXPECT_EQ(with_sync.series("pos", 0, "x")->values, (std::vector<double>{1, 3}));
  EXPECT_EQ(with_sync.sync_count(), 1u);
  EXPECT_NE(with_sync.warnings().at(0).message.find("sync message"), std::string::npos);

  ULogWriter no_sync = simple_log();
  no_sync.data(0, sample(1, 1)).raw(std::string(64, '\0')).data(0, sample(2, 2));
  const ULog log = no_sync.parse();
  EXPECT_EQ(log.series("pos", 0, "x")->values, std::vector<double>{1});
  EXPECT_NE(log.warnings().at(0).message.find("dropped"), std::string::npos);
}

TEST(ULogSynthetic, AppendedDataSectionsAreRead) {
  // The main stream is cut inside a message at the first appended offset, as when the logger
  // appends a crash dump after the log was closed.
  ULogWriter w;
  w.flag_bits(0, 1, {0, 0, 0}).format("pos:uint64_t timestamp;float x;").subscribe(0, 0, "pos").data(0, sample(1, 1));
  std::string bytes = w.bytes();
  bytes += (ULogWriter().data(0, sample(2, 2)).bytes()).substr(16, 9);  // a message cut after 9 bytes
  const std::size_t first = bytes.size();
  bytes += ULogWriter().multi(false, "char[5] hardfault_plain", "dump1").data(0, sample(3, 3)).bytes().substr(16);
  const std::size_t second = bytes.size();
  bytes += ULogWriter().multi(false, "char[5] hardfault_plain", "dump2").bytes().substr(16);
  const std::size_t offsets_at = 16 + 3 + 16;
  bytes.replace(offsets_at, 16, le(first, 8) + le(second, 8));
  const ULog log = ULogWriter::parse_bytes(bytes);
  EXPECT_EQ(log.series("pos", 0, "x")->values, (std::vector<double>{1, 3}));
  const auto& dumps = log.multi_info().at("hardfault_plain");
  ASSERT_EQ(dumps.size(), 2u);
  EXPECT_EQ(dumps[0][0].text(), "dump1");
  EXPECT_EQ(dumps[1][0].text(), "dump2");
  ASSERT_EQ(log.warning_count(), 1u);  // the message cut at the first offset
  EXPECT_EQ(log.flag_bits()->appended_offsets[0], first);

  // Offsets beyond the file or out of order are ignored, not followed.
  std::string bad = bytes;
  bad.replace(offsets_at, 24, le(second, 8) + le(first, 8) + le(1u << 30, 8));
  const ULog ignored = ULogWriter::parse_bytes(bad);
  EXPECT_EQ(ignored.multi_info().at("hardfault_plain").size(), 1u);
  EXPECT_EQ(ignored.warning_count(), 3u);
}

TEST(ULogSynthetic, UnknownIncompatibleFlagsAreRefused) {
  for (const auto& [byte, value] : std::vector<std::pair<int, char>>{{0, 2}, {0, char(0x81)}, {7, 1}}) {
    ULogWriter w;
    std::string payload(40, '\0');
    payload[8 + byte] = value;
    w.message('B', payload);
    try {
      w.parse();
      ADD_FAILURE() << "accepted incompat byte " << byte;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "test.ulg");
      EXPECT_NE(std::string(e.what()).find("byte " + std::to_string(16 + 3 + 8 + byte) + ": unknown incompatible"),
                std::string::npos)
          << e.what();
    }
  }
  // Unknown compat bits are fine, and so is the appended-data bit alone.
  EXPECT_NO_THROW(ULogWriter().flag_bits(0xFF, 1).parse());
}

TEST(ULogSynthetic, ShortOrMisplacedFlagBitsMessages) {
  ULogWriter too_short;  // cannot even hold the incompat flags: ignored
  too_short.message('B', std::string(10, '\x01')).format("pos:uint64_t timestamp;float x;").subscribe(0, 0, "pos");
  too_short.data(0, sample(1, 1));
  const ULog a = too_short.parse();
  EXPECT_FALSE(a.flag_bits().has_value());
  EXPECT_EQ(a.total_samples(), 1u);
  EXPECT_EQ(a.warning_count(), 1u);

  ULogWriter no_offsets;  // flags but no room for the appended offsets
  no_offsets.message('B', std::string(20, '\0'));
  const ULog b = no_offsets.parse();
  ASSERT_TRUE(b.flag_bits().has_value());
  EXPECT_EQ(b.warning_count(), 1u);

  ULogWriter cut;  // a 'B' message running past the end of the file
  cut.raw(le(40, 2) + "B" + std::string(10, '\0'));
  EXPECT_EQ(cut.parse().warning_count(), 1u);

  ULogWriter misplaced = simple_log();
  misplaced.flag_bits(0, 0xFF);  // not at byte 16: ignored, so its incompat bits are too
  const ULog c = misplaced.parse();
  EXPECT_EQ(c.flag_bits()->incompat[0], 0);
  EXPECT_NE(c.warnings().at(0).message.find("not at byte 16"), std::string::npos);
}

TEST(ULogSynthetic, NothingReadableIsRefusedWithTheByteOffset) {
  const auto message_of = [](const std::string& bytes) {
    try {
      ULogWriter::parse_bytes(bytes, "x.ulg");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message_of(""), "x.ulg: byte 0: empty file, not a ULog log");
  EXPECT_EQ(message_of("ULog\x01\x12\x36rest of it"),
            "x.ulg: byte 6: not a ULog file (the file does not start with the ULog magic bytes)");
  EXPECT_EQ(message_of("hello"), "x.ulg: byte 0: not a ULog file (the file does not start with the ULog magic bytes)");
  const std::string header = ULogWriter().bytes();
  for (std::size_t n = 1; n < 16; ++n)
    EXPECT_EQ(message_of(header.substr(0, n)), "x.ulg: byte " + std::to_string(n) +
                                                   ": file cut inside the 16-byte ULog header (" + std::to_string(n) +
                                                   " bytes)");
}

// ---------------------------------------------------------------------------------------------
// Conformance with pyulog's reference outputs (shared/data/flightlogs/*.pyulog_*.txt)

std::string hms(std::uint64_t microseconds) {  // pyulog's h:mm:ss of whole seconds
  const std::uint64_t s = microseconds / 1'000'000;
  char text[32];
  std::snprintf(text, sizeof text, "%d:%02d:%02d", int(s / 3600), int(s / 60 % 60), int(s % 60));
  return text;
}

/// Python's repr() of a str, as pyulog prints multi-info values.
std::string python_repr(const std::string& text) {
  const bool single = text.find('\'') != std::string::npos, double_quote = text.find('"') != std::string::npos;
  const char quote = single && !double_quote ? '"' : '\'';
  std::string out(1, quote);
  for (const char c : text) {
    const auto b = static_cast<unsigned char>(c);
    if (c == quote || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (b < 0x20 || b == 0x7f) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\x%02x", b);
      out += escape;
    } else {
      out += c;
    }
  }
  return out + quote;
}

/// Checks every item of pyulog's `ulog_info -v` and `ulog_messages` outputs against the reader.
void expect_pyulog_conformance(const std::string& stem) {
  const std::string dir = *flightlog_dir();
  const ULog& log = cached_log(dir + "/" + stem + ".ulg");
  const auto info_lines = lines_of(testing::read_file(dir + "/" + stem + ".pyulog_info.txt"));
  ASSERT_GT(info_lines.size(), 4u);
  std::size_t checked = 0;

  // "Logging start time: 0:01:52, duration: 0:01:08"
  EXPECT_EQ(info_lines[0], "Logging start time: " + hms(log.start_timestamp_us()) +
                               ", duration: " + hms(log.last_timestamp_us() - log.start_timestamp_us()));
  ++checked;

  // "Dropouts: count: 4, total duration: 0.1 s, max: 62 ms, mean: 29 ms" or "No Dropouts"
  if (log.dropouts().empty()) {
    EXPECT_EQ(info_lines[1], "No Dropouts");
  } else {
    std::uint64_t total = 0, longest = 0;
    for (const auto& d : log.dropouts()) {
      total += d.duration_ms;
      longest = std::max<std::uint64_t>(longest, d.duration_ms);
    }
    char text[160];
    std::snprintf(text, sizeof text, "Dropouts: count: %zu, total duration: %.1f s, max: %llu ms, mean: %llu ms",
                  log.dropouts().size(), double(total) / 1000.0, static_cast<unsigned long long>(longest),
                  static_cast<unsigned long long>(total / log.dropouts().size()));
    EXPECT_EQ(info_lines[1], text);
  }
  ++checked;

  std::size_t line = 2;
  ASSERT_EQ(info_lines[line++], "Info Messages:");
  std::set<std::string> info_keys_seen;
  for (; line < info_lines.size() && info_lines[line].starts_with(" "); ++line) {
    const std::string& text = info_lines[line];
    const auto colon = text.find(": ");
    ASSERT_NE(colon, std::string::npos) << text;
    const std::string key = text.substr(1, colon - 1);
    ASSERT_TRUE(log.info().contains(key)) << key;
    EXPECT_EQ(log.info().at(key).text(), text.substr(colon + 2)) << key;
    info_keys_seen.insert(key);
    ++checked;
  }
  EXPECT_EQ(info_keys_seen.size(), log.info().size());  // pyulog lists them all, and so do we

  if (line < info_lines.size() && info_lines[line] == "Info Multiple Messages:") {
    ++line;
    std::size_t keys = 0;
    for (; line < info_lines.size() && info_lines[line].starts_with(" "); ++line, ++keys) {
      const std::string& text = info_lines[line];
      const auto colon = text.find(": ");
      const std::string key = text.substr(1, colon - 1);
      ASSERT_TRUE(log.multi_info().contains(key)) << key;
      std::string repr = "[";
      for (std::size_t i = 0; const auto& list : log.multi_info().at(key)) {
        repr += (i++ ? ", [" : "[");
        for (std::size_t j = 0; const auto& value : list) repr += (j++ ? ", " : "") + python_repr(value.text());
        repr += "]";
      }
      repr += "]";
      EXPECT_EQ(repr, text.substr(colon + 2)) << key;
      ++checked;
    }
    EXPECT_EQ(keys, log.multi_info().size());
  }

  // The topic table: " name (multi_id, message size)   samples   total bytes"
  while (line < info_lines.size() && !info_lines[line].starts_with("Name (multi id")) ++line;
  ASSERT_LT(line, info_lines.size());
  std::set<std::pair<std::string, unsigned>> listed;
  for (++line; line < info_lines.size(); ++line) {
    std::istringstream row(info_lines[line]);
    std::string name, multi, size;
    std::size_t samples = 0, total = 0;
    row >> name >> multi >> size >> samples >> total;
    ASSERT_TRUE(row) << info_lines[line];
    const unsigned instance = std::stoul(multi.substr(1));
    const unsigned message_size = std::stoul(size);
    const auto* subscription = log.subscription(name, instance);
    ASSERT_NE(subscription, nullptr) << name;
    EXPECT_EQ(subscription->data_size, message_size) << name;
    EXPECT_EQ(subscription->samples, samples) << name;
    EXPECT_EQ(std::size_t(subscription->data_size) * subscription->samples, total) << name;
    listed.insert({name, instance});
    ++checked;
  }
  std::set<std::pair<std::string, unsigned>> with_data;
  for (const auto& s : log.subscriptions())
    if (s.samples > 0) with_data.insert({s.topic, s.instance});
  EXPECT_EQ(listed, with_data);

  // ulog_messages: "0:02:38 ERROR: [sensors] no barometer found on /dev/baro0 (2)"
  const auto message_lines = lines_of(testing::read_file(dir + "/" + stem + ".pyulog_messages.txt"));
  std::vector<std::string> ours;
  for (const auto& m : log.logged_messages())
    if (!m.tag) ours.push_back(hms(m.timestamp_us) + " " + std::string(io::ulog_level_name(m.level)) + ": " + m.text);
  EXPECT_EQ(ours, message_lines);
  checked += message_lines.size();
  ::testing::Test::RecordProperty("items_checked", std::to_string(checked));
  std::cout << "[          ] " << stem << ": " << checked << " pyulog items compared\n";
}

void expect_timestamps_never_decrease(const ULog& log, const std::set<std::string>& exceptions = {});

TEST(ULogConformance, BenchLogWithFormatVersion0MatchesPyulog) {
  REQUIRE_FLIGHTLOG(path, "px4_auavx21_bench_fmtv0.ulg");
  expect_pyulog_conformance("px4_auavx21_bench_fmtv0");
  const ULog& log = cached_log(path);
  EXPECT_EQ(log.version(), 0);
  EXPECT_FALSE(log.flag_bits().has_value());
  EXPECT_EQ(log.warning_count(), 0u);
}

TEST(ULogConformance, BenchLogWithThreeAppendedCrashDumpsMatchesPyulog) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv4pro_bench_appended3.ulg");
  expect_pyulog_conformance("px4_fmuv4pro_bench_appended3");
  const ULog& log = cached_log(path);
  ASSERT_TRUE(log.flag_bits().has_value());
  EXPECT_EQ(log.flag_bits()->incompat[0], 1);
  EXPECT_EQ(log.flag_bits()->appended_offsets, (std::array<std::uint64_t, 3>{434369, 451825, 469281}));
  EXPECT_EQ(log.multi_info().at("hardfault_plain").size(), 3u);  // one per appended section
  EXPECT_EQ(log.warning_count(), 0u);
  expect_timestamps_never_decrease(log);
}

// ---------------------------------------------------------------------------------------------
// Every PX4 log against its inventory in TOPICS.md (written with an independent throwaway parser)

struct Inventory {
  std::map<std::string, std::string> facts;  // "- Key: value" lines
  struct Row {
    std::string topic;
    unsigned instance, msg_id, payload;
    std::size_t samples;
    std::string first, last;
  };
  std::vector<Row> rows;
  std::vector<std::string> without_data;
};

std::map<std::string, Inventory> read_inventory() {
  std::map<std::string, Inventory> inventory;
  Inventory* current = nullptr;
  for (const std::string& line : lines_of(testing::read_file(*flightlog_dir() + "/TOPICS.md"))) {
    if (line.starts_with("## ")) {
      current = &inventory[line.substr(3)];
    } else if (current == nullptr) {
      continue;
    } else if (line.starts_with("- ")) {
      const auto colon = line.find(": ");
      if (colon != std::string::npos) current->facts[line.substr(2, colon - 2)] = line.substr(colon + 2);
    } else if (line.starts_with("Subscribed (A) but no data (D): ")) {
      for (const auto& topic : split(line.substr(32), ", ")) current->without_data.push_back(trim(topic));
    } else if (line.starts_with("| ") && !line.starts_with("| topic") && !line.starts_with("| message")) {
      const auto cells = split(line.substr(2), " | ");
      if (cells.size() < 8) continue;
      current->rows.push_back({trim(cells[0]), unsigned(std::stoul(cells[1])), unsigned(std::stoul(cells[2])),
                               unsigned(std::stoul(cells[3])), std::stoul(cells[4]), trim(cells[5]), trim(cells[6])});
    }
  }
  return inventory;
}

class ULogInventory : public ::testing::TestWithParam<std::string> {};

TEST_P(ULogInventory, EveryTopicCountAndTimeMatchesTopicsMd) {
  REQUIRE_FLIGHTLOG(path, GetParam());
  const ULog& log = cached_log(path);
  const auto inventory = read_inventory();
  ASSERT_TRUE(inventory.contains(GetParam()));
  const Inventory& expected = inventory.at(GetParam());

  // "ULog format version byte: 1; header timestamp: 5076.515 s; last data timestamp: 5120.481 s; ..."
  const auto header = split(expected.facts.at("ULog format version byte"), "; ");
  EXPECT_EQ(header[0], std::to_string(log.version()));
  EXPECT_EQ(header[1], "header timestamp: " + fixed3(log.start_timestamp_us() / 1e6) + " s");
  EXPECT_EQ(header[2], "last data timestamp: " + fixed3(log.last_timestamp_us() / 1e6) + " s");

  // "Message-type counts: A=35, B=1, D=8200, ..."
  std::string counts;
  for (const auto& [type, count] : log.message_counts())
    counts += (counts.empty() ? "" : ", ") + std::string(1, char(type)) + "=" + std::to_string(count);
  EXPECT_EQ(counts, expected.facts.at("Message-type counts"));

  if (expected.facts.contains("Flag bits (B)")) {
    ASSERT_TRUE(log.flag_bits().has_value());
    const auto hex = [](const std::array<std::uint8_t, 8>& bytes) {
      std::string text;
      char two[3];
      for (auto b : bytes) std::snprintf(two, sizeof two, "%02x", b), text += two;
      return text;
    };
    const auto& offsets = log.flag_bits()->appended_offsets;
    EXPECT_EQ(expected.facts.at("Flag bits (B)"), "compat=" + hex(log.flag_bits()->compat) + " incompat=" +
                                                      hex(log.flag_bits()->incompat) + " appended_offsets=[" +
                                                      std::to_string(offsets[0]) + ", " + std::to_string(offsets[1]) +
                                                      ", " + std::to_string(offsets[2]) + "]");
  } else {
    EXPECT_FALSE(log.flag_bits().has_value());
  }
  if (expected.facts.contains("Dropouts (O)")) {
    std::uint64_t total = 0;
    for (const auto& d : log.dropouts()) total += d.duration_ms;
    EXPECT_EQ(expected.facts.at("Dropouts (O)"),
              std::to_string(log.dropouts().size()) + ", total " + std::to_string(total) + " ms");
  }
  // "Info: sys_name=PX4, ver_hw=PX4_FMU_V3, ver_sw_release=0x1090080, ..."
  for (const auto& item : split(expected.facts.at("Info"), ", ")) {
    const auto equals = item.find('=');
    const std::string key = item.substr(0, equals), value = item.substr(equals + 1);
    ASSERT_TRUE(log.info().contains(key)) << key;
    if (value.starts_with("0x"))
      EXPECT_EQ(std::get<std::uint64_t>(log.info().at(key).value), std::stoull(value, nullptr, 16)) << key;
    else
      EXPECT_EQ(log.info().at(key).text(), value) << key;
  }
  for (const auto& item : split(expected.facts.at("Params"), ", ")) {
    const auto equals = item.find('=');
    const std::string key = item.substr(0, equals);
    ASSERT_TRUE(log.parameters().contains(key)) << key;
    EXPECT_EQ(log.parameters().at(key).text(), item.substr(equals + 1)) << key;
  }

  // The table: one row per (topic, multi_id) with data.
  std::size_t with_data = 0;
  for (const auto& s : log.subscriptions()) with_data += s.samples > 0;
  EXPECT_EQ(expected.rows.size(), with_data);
  for (const auto& row : expected.rows) {
    const auto* s = log.subscription(row.topic, row.instance);
    ASSERT_NE(s, nullptr) << row.topic << " " << row.instance;
    EXPECT_EQ(s->msg_id, row.msg_id) << row.topic;
    EXPECT_EQ(s->logged_size, row.payload) << row.topic;
    EXPECT_EQ(s->samples, row.samples) << row.topic;
    const auto* stamps = log.timestamps(row.topic, row.instance);
    ASSERT_NE(stamps, nullptr);
    EXPECT_EQ(fixed3(stamps->front() / 1e6), row.first) << row.topic;
    EXPECT_EQ(fixed3(stamps->back() / 1e6), row.last) << row.topic;
  }
  std::set<std::string> empty_topics;  // topics none of whose instances has data
  for (const auto& s : log.subscriptions()) empty_topics.insert(s.topic);
  for (const auto& s : log.subscriptions())
    if (s.samples > 0) empty_topics.erase(s.topic);
  EXPECT_EQ(std::vector<std::string>(empty_topics.begin(), empty_topics.end()), expected.without_data);
  EXPECT_EQ(log.warning_count(), 0u);
}

INSTANTIATE_TEST_SUITE_P(SharedFlightLogs, ULogInventory,
                         ::testing::Values("px4_fmuv3_quad_mission_rtl.ulg", "px4_cubeorange_octo_lowbatt_failsafe_kill.ulg",
                                           "px4_cubeorange_octo_flight_kill.ulg", "px4_fmuv5_quad_hops_gps_rejected.ulg",
                                           "px4_auavx21_bench_fmtv0.ulg", "px4_fmuv4pro_bench_appended3.ulg"),
                         [](const auto& info) {
                           std::string name = info.param.substr(4, info.param.size() - 8);
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

// ---------------------------------------------------------------------------------------------
// The flight logs make physical sense: right offsets and types give plausible numbers

std::size_t samples_of(const ULog& log, const std::string& topic, unsigned instance = 0) {
  const auto* subscription = log.subscription(topic, instance);
  return subscription == nullptr ? 0 : subscription->samples;
}

double median(std::vector<double> values) {
  if (values.empty()) return NAN;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

/// Median of |(x, y, z)| over the samples of three fields.
double median_norm(const ULog& log, const std::string& topic, unsigned instance, const std::string& base) {
  const auto x = log.series(topic, instance, base + "[0]"), y = log.series(topic, instance, base + "[1]"),
             z = log.series(topic, instance, base + "[2]");
  if (!x || !y || !z) return NAN;
  std::vector<double> norms;
  for (std::size_t i = 0; i < x->values.size(); ++i)
    norms.push_back(std::sqrt(x->values[i] * x->values[i] + y->values[i] * y->values[i] + z->values[i] * z->values[i]));
  return median(norms);
}

void expect_timestamps_never_decrease(const ULog& log, const std::set<std::string>& exceptions) {
  for (const auto& s : log.subscriptions()) {
    if (log.subscription(s.topic, s.instance) != &s || exceptions.contains(s.topic)) continue;
    const auto* stamps = log.timestamps(s.topic, s.instance);
    ASSERT_NE(stamps, nullptr) << s.topic;
    EXPECT_TRUE(std::is_sorted(stamps->begin(), stamps->end())) << s.topic << " instance " << unsigned(s.instance);
  }
}

TEST(ULogFlightLogs, MissionRtlHasTheSensorAndEstimatorTopicsWithPlausibleValues) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  const ULog& log = cached_log(path);
  for (const char* topic : {"vehicle_gps_position", "vehicle_air_data", "vehicle_magnetometer", "sensor_combined",
                            "vehicle_attitude", "vehicle_local_position", "vehicle_global_position", "estimator_status",
                            "ekf2_innovations", "trajectory_setpoint", "vehicle_local_position_setpoint",
                            "position_setpoint_triplet", "vehicle_land_detected", "vehicle_status", "wind_estimate",
                            "esc_status", "distance_sensor"})
    EXPECT_GT(samples_of(log, topic), 0u) << topic;
  EXPECT_EQ(samples_of(log, "actuator_outputs", 2), 366u);
  expect_timestamps_never_decrease(log);
  // This airframe vibrates (single logged samples have |a| from 4 to 23 m/s^2), so check the mean
  // vertical specific force, which is gravity plus a little rectification.
  const auto az = log.series("sensor_combined", 0, "accelerometer_m_s2[2]");
  ASSERT_TRUE(az);
  double mean_az = 0;
  for (const double a : az->values) mean_az += a / double(az->values.size());
  EXPECT_NEAR(mean_az, -9.8, 1.2);
  EXPECT_NEAR(median_norm(log, "vehicle_magnetometer", 0, "magnetometer_ga"), 0.47, 0.05);  // SOURCES.md: 0.45-0.50 G
  const auto fix = log.series("vehicle_gps_position", 0, "fix_type");
  ASSERT_TRUE(fix);
  EXPECT_EQ(*std::min_element(fix->values.begin(), fix->values.end()), 4);  // DGPS the whole time
  const auto alt = log.series("vehicle_local_position", 0, "z");
  ASSERT_TRUE(alt);
  const double highest = -*std::min_element(alt->values.begin(), alt->values.end());
  EXPECT_GT(highest, 12);  // it climbs to about 16.7 m
  EXPECT_LT(highest, 25);
  // Attitude quaternions are unit length.
  const auto q0 = log.series("vehicle_attitude", 0, "q[0]"), q3 = log.series("vehicle_attitude", 0, "q[3]");
  ASSERT_TRUE(q0 && q3);
  for (std::size_t i = 0; i < q0->values.size(); i += 50) {
    double norm = 0;
    for (int k = 0; k < 4; ++k) norm += std::pow(log.series("vehicle_attitude", 0, "q[" + std::to_string(k) + "]")->values[i], 2);
    EXPECT_NEAR(norm, 1.0, 1e-3);
  }
  // Nested arrays of structures, flattened like pyulog.
  const auto names = log.field_names("esc_status");
  EXPECT_NE(std::find(names.begin(), names.end(), "esc[0].esc_rpm"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "esc[7].esc_rpm"), names.end());
  EXPECT_TRUE(log.series("esc_status", 0, "esc[3].esc_rpm").has_value());
}

TEST(ULogFlightLogs, GpsRejectedLogHasFourEkfLanesAndTwoOfEachSensor) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv5_quad_hops_gps_rejected.ulg");
  const ULog& log = cached_log(path);
  for (unsigned lane = 0; lane < 4; ++lane) {
    EXPECT_EQ(samples_of(log, "estimator_status", lane), 46u) << lane;
    EXPECT_TRUE(log.series("estimator_status", lane, "pos_test_ratio").has_value());
  }
  for (const char* topic : {"sensor_accel", "sensor_gyro", "sensor_mag", "vehicle_magnetometer", "vehicle_imu"})
    EXPECT_GT(samples_of(log, topic, 1), 0u) << topic;
  for (const char* topic : {"sensor_gps", "vehicle_gps_position", "sensor_baro", "vehicle_air_data", "sensor_combined",
                            "vehicle_attitude", "estimator_status_flags", "estimator_innovation_test_ratios"})
    EXPECT_GT(samples_of(log, topic), 0u) << topic;
  expect_timestamps_never_decrease(log);
  EXPECT_NEAR(median_norm(log, "sensor_combined", 0, "accelerometer_m_s2"), 9.8, 0.8);
  // The 'Q' default parameters and the tagged/untagged console messages are there.
  EXPECT_EQ(log.default_parameters().size(), 80u);
  EXPECT_EQ(log.logged_messages().size(), 14u);
  EXPECT_EQ(log.sync_count(), 18u);
}

TEST(ULogFlightLogs, OctocopterLogsHaveMagnetometersGpsAndEstimatorLanes) {
  for (const char* name : {"px4_cubeorange_octo_lowbatt_failsafe_kill.ulg", "px4_cubeorange_octo_flight_kill.ulg"}) {
    REQUIRE_FLIGHTLOG(path, name);
    const ULog& log = cached_log(path);
    for (const char* topic : {"vehicle_magnetometer", "sensor_mag", "sensor_gps", "vehicle_gps_position", "vehicle_air_data",
                              "sensor_combined", "vehicle_attitude", "estimator_status", "actuator_outputs",
                              "vehicle_local_position", "battery_status"})
      EXPECT_GT(samples_of(log, topic), 0u) << name << " " << topic;
    expect_timestamps_never_decrease(log);
    EXPECT_NEAR(median_norm(log, "sensor_combined", 0, "accelerometer_m_s2"), 9.8, 1.0) << name;
    const double field = median_norm(log, "vehicle_magnetometer", 0, "magnetometer_ga");
    EXPECT_GT(field, 0.2) << name;  // the Earth's field is 0.25-0.65 G
    EXPECT_LT(field, 0.8) << name;
    const auto lat = log.series("vehicle_gps_position", 0, "lat");
    ASSERT_TRUE(lat) << name;
    EXPECT_LE(std::abs(median(lat->values)), 90e7);
    EXPECT_GT(log.logged_messages().size(), 10u);
    EXPECT_GT(log.multi_info().size(), 3u);
  }
}

TEST(ULogFlightLogs, OldBenchLogHasConstantAndZeroTimestampsWhereExpected) {
  REQUIRE_FLIGHTLOG(path, "px4_auavx21_bench_fmtv0.ulg");
  const ULog& log = cached_log(path);
  // In this old firmware these topics log timestamp 0 or a constant (docs/ulog.md).
  for (const char* topic : {"ekf2_innovations", "sensor_preflight", "commander_state"}) {
    const auto* stamps = log.timestamps(topic);
    ASSERT_NE(stamps, nullptr);
    EXPECT_EQ(stamps->front(), stamps->back()) << topic;
  }
  EXPECT_EQ(log.subscription("commander_state")->record_size, 16u);  // logged as 9 bytes
  EXPECT_EQ(log.subscription("commander_state")->logged_size, 9u);
  expect_timestamps_never_decrease(log);
  // 2016-era logs carry the barometer inside sensor_combined; this bench board had none.
  EXPECT_TRUE(log.series("sensor_combined", 0, "baro_alt_meter").has_value());
  EXPECT_NEAR(median_norm(log, "sensor_combined", 0, "accelerometer_m_s2"), 9.8, 0.5);
  EXPECT_EQ(log.changed_parameters().size(), 6u);
}

TEST(ULogFlightLogs, ReadingTheFourMegabyteLogTakesWellUnderASecond) {
  REQUIRE_FLIGHTLOG(path, "px4_auavx21_bench_fmtv0.ulg");
  const std::string bytes = testing::read_file(path);
  const auto start = std::chrono::steady_clock::now();
  const ULog log = ULogWriter::parse_bytes(bytes);
  const double parse_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::size_t values = 0;
  for (const auto& s : log.subscriptions())
    for (const auto& field : log.field_names(s.topic, s.instance)) values += log.series(s.topic, s.instance, field)->values.size();
  const double all_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[          ] parse " << bytes.size() << " bytes: " << parse_seconds * 1e3 << " ms; every series ("
            << values << " values): " << all_seconds * 1e3 << " ms\n";
  RecordProperty("parse_ms", std::to_string(parse_seconds * 1e3));
#if defined(COPTERHEALTH_SANITIZED)
  GTEST_SKIP() << "timing not asserted under sanitizers";
#endif
  EXPECT_LT(parse_seconds, 0.5);
  EXPECT_LT(all_seconds, 1.0);
}

// ---------------------------------------------------------------------------------------------
// Robustness: cut, corrupted and random input never crash

/// The samples read from a cut file are a prefix of those of the whole file.
void expect_prefix_of(const ULog& cut, const ULog& whole, std::size_t at) {
  for (const auto& s : cut.subscriptions()) {
    const auto* full = whole.subscription(s.topic, s.instance);
    ASSERT_NE(full, nullptr) << "cut at " << at << ": " << s.topic;
    ASSERT_LE(s.samples, full->samples);
    if (s.samples == 0) continue;
    const auto* a = cut.timestamps(s.topic, s.instance);
    const auto* b = whole.timestamps(s.topic, s.instance);
    ASSERT_TRUE(std::equal(a->begin(), a->end(), b->begin())) << "cut at " << at << ": " << s.topic;
  }
}

TEST(ULogRobustness, FileCutAnywhereIsReadUpToTheCut) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  const std::string bytes = testing::read_file(path);
  const ULog& whole = cached_log(path);
  for (std::size_t cut = 0; cut < 16; ++cut)
    EXPECT_THROW(ULogWriter::parse_bytes(bytes.substr(0, cut)), InputError) << cut;
  std::vector<std::size_t> cuts;
  for (std::size_t cut = 16; cut < 65536; cut += 997) cuts.push_back(cut);
  for (std::size_t k = 1; k < 8; ++k) cuts.push_back(bytes.size() * k / 8 + k);
  cuts.push_back(bytes.size() - 1);
  std::size_t previous_samples = 0;
  for (const std::size_t cut : cuts) {
    std::optional<ULog> log;
    ASSERT_NO_THROW(log.emplace(ULogWriter::parse_bytes(bytes.substr(0, cut)))) << cut;
    expect_prefix_of(*log, whole, cut);
    EXPECT_GE(log->total_samples(), previous_samples);
    previous_samples = log->total_samples();
    EXPECT_LE(log->warning_count(), 1u) << cut;  // at most the message cut at the end
  }
  EXPECT_GT(previous_samples, whole.total_samples() - 2);
}

TEST(ULogRobustness, AppendedLogCutBeforeOrInsideItsAppendedSections) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv4pro_bench_appended3.ulg");
  const std::string bytes = testing::read_file(path);
  const ULog& whole = cached_log(path);
  for (const std::size_t cut : {std::size_t(434000), std::size_t(434369), std::size_t(440000), std::size_t(451825 + 3),
                                std::size_t(470000)}) {
    const ULog log = ULogWriter::parse_bytes(bytes.substr(0, cut));
    expect_prefix_of(log, whole, cut);
    const std::size_t dumps = log.multi_info().contains("hardfault_plain") ? log.multi_info().at("hardfault_plain").size() : 0;
    EXPECT_EQ(dumps, cut >= 469281 ? 2u : cut >= 451825 ? 1u : 0u) << cut;
  }
}

TEST(ULogRobustness, RandomBytesAreRefused) {
  std::mt19937_64 random(20240607);
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes(std::uniform_int_distribution<std::size_t>(1, 5000)(random), '\0');
    for (char& c : bytes) c = static_cast<char>(random());
    EXPECT_THROW(ULogWriter::parse_bytes(bytes), InputError) << trial;
  }
}

TEST(ULogRobustness, ValidHeaderOverRandomBytesIsRefusedOrReadsAsAnEmptyLog) {
  std::mt19937_64 random(7);
  const std::string header = ULogWriter().bytes();
  for (int trial = 0; trial < 300; ++trial) {
    std::string body(std::uniform_int_distribution<std::size_t>(0, 20000)(random), '\0');
    for (char& c : body) c = static_cast<char>(random());
    if (trial % 3 == 0 && body.size() > 3) body[2] = "FIMPQADLCSO"[trial % 11];  // a plausible first type
    try {
      const ULog log = ULogWriter::parse_bytes(header + body);
      EXPECT_EQ(log.total_samples(), 0u) << trial;
    } catch (const InputError&) {
      // refused: fine too (e.g. random incompat bits in a 'B' message)
    }
  }
}

TEST(ULogRobustness, RealLogWithRandomlyCorruptedBytesNeverCrashes) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv5_quad_hops_gps_rejected.ulg");
  const std::string original = testing::read_file(path);
  std::mt19937_64 random(99);
  for (int trial = 0; trial < 40; ++trial) {
    std::string bytes = original;
    const int flips = 1 + trial * 5;
    for (int i = 0; i < flips; ++i) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(16, bytes.size() - 1)(random);
      bytes[at] = static_cast<char>(random());
    }
    try {
      const ULog log = ULogWriter::parse_bytes(bytes);
      for (const auto& s : log.subscriptions())
        for (const auto& field : log.field_names(s.topic, s.instance))
          ASSERT_TRUE(log.series(s.topic, s.instance, field).has_value()) << field;
    } catch (const InputError&) {
    }
  }
}

TEST(ULogRobustness, ZeroLengthAndMissingFilesAreRefused) {
  testing::TemporaryDirectory dir;
  testing::write_file(dir.file("empty.ulg"), "");
  try {
    io::read_ulog(dir.file("empty.ulg"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir.file("empty.ulg"));
    EXPECT_NE(std::string(e.what()).find("byte 0: empty file"), std::string::npos);
  }
  EXPECT_THROW(io::read_ulog(dir.file("missing.ulg")), InputError);
  EXPECT_THROW(io::read_ulog(dir.path().string()), InputError);
}

TEST(ULogRobustness, FuzzerCrashRegressionInputsParse) {
  const std::filesystem::path dir = COPTERHEALTH_TEST_DATA_DIR "/ulog/crashes";
  ASSERT_TRUE(std::filesystem::is_directory(dir));
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file() || entry.path().filename() == "README.md") continue;
    ++files;
    const std::string bytes = testing::read_file(entry.path().string());
    try {
      const ULog log = ULogWriter::parse_bytes(bytes);
      for (const auto& s : log.subscriptions())
        for (const auto& field : log.field_names(s.topic, s.instance)) log.series(s.topic, s.instance, field);
    } catch (const InputError&) {
    }
  }
  RecordProperty("regression_inputs", std::to_string(files));
}

// ---------------------------------------------------------------------------------------------
// The CLI verb

TEST(ULogCommand, InfoPrintsVersionDurationTopicsInfoMessagesAndDropouts) {
  REQUIRE_FLIGHTLOG(path, "px4_auavx21_bench_fmtv0.ulg");
  const auto result = testing::run_cli("ulog info '" + path + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  for (const char* expected :
       {"ULog format version: 0", "logging start: 112.500 s", "duration: 68.993 s", "flag bits: none",
        "  ver_hw: AUAV_X21", "logged messages: 4 (ERROR 4)", "dropouts: 4 (total 119 ms, longest 62 ms)",
        "topics (43 subscriptions, 64542 samples)", "warnings: 0"})
    EXPECT_NE(result.output.find(expected), std::string::npos) << expected << "\n" << result.output;
  bool found = false;
  for (const auto& line : lines_of(result.output)) {
    std::istringstream row(line);
    std::string topic, first, last;
    unsigned instance, msg_id;
    std::size_t samples;
    if ((row >> topic >> instance >> msg_id >> samples >> first >> last) && topic == "sensor_combined") {
      EXPECT_EQ(samples, 17070u);
      EXPECT_EQ(first, "112.614");
      EXPECT_EQ(last, "181.494");
      found = true;
    }
  }
  EXPECT_TRUE(found) << result.output;
}

TEST(ULogCommand, DumpWritesEveryFlattenedFieldWithNumbersThatRoundTrip) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv5_quad_hops_gps_rejected.ulg");
  const ULog& log = cached_log(path);
  testing::TemporaryDirectory dir;
  const auto result = testing::run_cli("ulog dump '" + path + "' --topic estimator_status --instance 2 --out '" +
                                       dir.file("status.csv") + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto lines = lines_of(testing::read_file(dir.file("status.csv")));
  const auto names = log.field_names("estimator_status", 2);
  ASSERT_EQ(lines.size(), log.subscription("estimator_status", 2)->samples + 1);
  const auto header = split(lines[0], ",");
  ASSERT_EQ(header[0], "timestamp");
  ASSERT_EQ(header.size(), names.size());  // the timestamp column replaces the timestamp field
  for (std::size_t column = 1; column < header.size(); ++column) {
    const auto series = log.series("estimator_status", 2, header[column]);
    ASSERT_TRUE(series) << header[column];
    for (std::size_t row = 1; row < lines.size(); ++row) {
      const std::string cell = split(lines[row], ",").at(column);
      const double value = series->values[row - 1];
      if (std::isnan(value)) {
        EXPECT_EQ(cell, "");
      } else {
        EXPECT_EQ(std::stod(cell), value) << header[column] << " row " << row;
      }
      EXPECT_EQ(split(lines[row], ",")[0], std::to_string(series->timestamps[row - 1]));
    }
  }
}

TEST(ULogCommand, BadInputExitsWithCodeTwoNamingTheFileAndByteOffset) {
  testing::TemporaryDirectory dir;
  std::mt19937_64 random(3);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(random());
  testing::write_file(dir.file("random.ulg"), garbage);
  testing::write_file(dir.file("header_then_random.ulg"), ULogWriter().bytes() + garbage);
  testing::write_file(dir.file("empty.ulg"), "");
  testing::write_file(dir.file("cut_header.ulg"), ULogWriter().bytes().substr(0, 11));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"random.ulg", "byte 0: not a ULog file"},
      {"header_then_random.ulg", "byte 16: no data could be read"},
      {"empty.ulg", "byte 0: empty file"},
      {"cut_header.ulg", "byte 11: file cut inside the 16-byte ULog header"},
      {"missing.ulg", "cannot open file"}};
  for (const auto& [name, message] : cases) {
    for (const std::string verb : {"info", "dump"}) {
      const std::string extra = verb == "dump" ? " --topic x --out '" + dir.file(name + ".csv") + "'" : "";
      const auto result = testing::run_cli("ulog " + verb + " '" + dir.file(name) + "'" + extra);
      EXPECT_EQ(result.exit_code, 2) << name << ": " << result.output;
      EXPECT_NE(result.output.find(dir.file(name) + ": " + message), std::string::npos) << result.output;
      EXPECT_FALSE(std::filesystem::exists(dir.file(name + ".csv")));
    }
  }
}

TEST(ULogCommand, DumpOfAnUnknownTopicExitsTwoAndWritesNothing) {
  REQUIRE_FLIGHTLOG(path, "px4_fmuv3_quad_mission_rtl.ulg");
  testing::TemporaryDirectory dir;
  for (const std::string args : {"--topic no_such_topic", "--topic sensor_combined --instance 3", "--topic home_position"}) {
    const auto result = testing::run_cli("ulog dump '" + path + "' " + args + " --out '" + dir.file("x.csv") + "'");
    EXPECT_EQ(result.exit_code, 2) << result.output;
    EXPECT_NE(result.output.find(path), std::string::npos) << result.output;
    EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << args;
  }
}

}  // namespace
}  // namespace copterhealth
