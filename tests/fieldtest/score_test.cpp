// The field test bench's scorer: a hand-checked case, the self-test (a perfect detector scores
// perfectly, random output badly), clean negatives, the reference position error, and SPEC parsing.
#include <gtest/gtest.h>

#include <cmath>

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/random.hpp"
#include "copterhealth/fieldtest/fault.hpp"
#include "copterhealth/fieldtest/score.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "support/cli.hpp"

namespace copterhealth::fieldtest {
namespace {

FaultLabels labels_with(std::vector<std::pair<double, double>> windows, int mode = 2) {
  FaultLabels labels;
  for (const auto& [start, end] : windows) {
    FaultLabel f;
    f.expected_mode = mode;
    f.start_boot_s = start;
    f.end_boot_s = end;
    labels.faults.push_back(f);
  }
  labels.airborne_boot_s = {{0.0, 100.0}};
  return labels;
}

std::array<double, kStatusCount> one_hot(int mode) {
  std::array<double, kStatusCount> mu{};
  if (mode >= 1) mu[std::size_t(mode - 1)] = 1.0;
  return mu;
}

DetectorTrace trace_of(const std::vector<int>& modes, double dt = 1.0) {
  DetectorTrace trace;
  for (std::size_t i = 0; i < modes.size(); ++i) {
    trace.t.push_back(double(i) * dt);
    trace.mode_id.push_back(modes[i]);
    trace.mu.push_back(one_hot(modes[i]));
  }
  return trace;
}

TEST(Score, HandCheckedCase) {
  // 1 Hz rows, t = 0..11 s; a GPS fault over [5, 9). Rows hold to the next row; the last one 1 s.
  //  t:     0 1 2 3 4 5 6 7 8 9 10 11
  //  mode:  1 3 1 1 1 1 3 2 2 2 1  1
  // - one false alarm before the onset: the baro flicker at t = 1 (1 s of 5 s airborne before
  //   the onset: share 0.2; 1 episode in 5/60 min: 12 per minute);
  // - the first alarm in the window is baro at 6 (held 1 s >= dwell 0.5): wrong;
  // - GPS from 7 to 10 (3 s): detected, delay 2 s;
  // - in the window [5, 9): healthy 1 s, baro 1 s, GPS 2 s: dominant 2, share 0.5.
  // - Brier with one-hot mu: a wrong row scores 2, a right one 0. Wrong rows: t = 1 (baro vs
  //   healthy), 5 (healthy vs GPS), 6 (baro vs GPS), 9 (GPS vs healthy): 8 / 12 s.
  // - the GPS run spans the fault's end (9 s) to 10 s: released 1 s after the end.
  const auto labels = labels_with({{5.0, 9.0}});
  const auto trace = trace_of({1, 3, 1, 1, 1, 1, 3, 2, 2, 2, 1, 1});
  const CaseScore s = score_case("hand", labels, trace, nullptr, {});
  ASSERT_TRUE(s.detected.has_value());
  EXPECT_TRUE(*s.detected);
  EXPECT_DOUBLE_EQ(*s.delay_s, 2.0);
  EXPECT_FALSE(*s.first_alarm_correct);
  EXPECT_EQ(*s.dominant_mode, 2);
  EXPECT_DOUBLE_EQ(s.faults[0].expected_share, 0.5);
  EXPECT_DOUBLE_EQ(*s.release_s, 1.0);
  EXPECT_DOUBLE_EQ(*s.faults[0].release_s, 1.0);
  // Let go at the end exactly: 0; not detected: none.
  EXPECT_DOUBLE_EQ(*score_case("on time", labels, trace_of({1, 1, 1, 1, 1, 2, 2, 2, 2, 1, 1, 1}), nullptr, {}).release_s,
                   0.0);
  EXPECT_FALSE(score_case("missed", labels, trace_of({1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1}), nullptr, {}).release_s);
  EXPECT_DOUBLE_EQ(s.pre_onset_airborne_s, 5.0);
  EXPECT_DOUBLE_EQ(*s.pre_onset_false_alarm_share, 0.2);
  EXPECT_EQ(s.false_alarm_episodes, 1u);
  EXPECT_DOUBLE_EQ(*s.false_alarm_episodes_per_min, 12.0);
  EXPECT_DOUBLE_EQ(*s.brier, 8.0 / 12.0);
  EXPECT_DOUBLE_EQ(s.confusion_s[0][1], 6.0);  // healthy reported healthy: t = 0, 2, 3, 4, 10, 11
  EXPECT_DOUBLE_EQ(s.confusion_s[0][3], 1.0);
  EXPECT_DOUBLE_EQ(s.confusion_s[0][2], 1.0);  // t = 9: GPS after the window
  EXPECT_DOUBLE_EQ(s.confusion_s[1][2], 2.0);
  EXPECT_FALSE(s.clean.has_value());

  // A longer dwell: GPS held 3 s still counts at 3 s, not at 3.5 s.
  EXPECT_TRUE(*score_case("hand", labels, trace, nullptr, {3.0}).detected);
  EXPECT_FALSE(*score_case("hand", labels, trace, nullptr, {3.5}).detected);
}

TEST(Score, SelfTestAPerfectDetectorScoresPerfectlyAndRandomOutputBadly) {
  const auto labels = labels_with({{30.0, 50.0}}, 3);
  std::vector<int> perfect, random_modes;
  Random random(5);
  for (int i = 0; i < 1000; ++i) {
    const double t = i * 0.1;
    perfect.push_back(t >= 30.0 && t < 50.0 ? 3 : 1);
    random_modes.push_back(1 + int(random.uniform() * kStatusCount));
  }
  const CaseScore good = score_case("perfect", labels, trace_of(perfect, 0.1), nullptr, {});
  EXPECT_TRUE(*good.detected);
  EXPECT_TRUE(*good.first_alarm_correct);
  EXPECT_NEAR(*good.delay_s, 0.0, 1e-12);
  EXPECT_EQ(*good.dominant_mode, 3);
  EXPECT_EQ(*good.pre_onset_false_alarm_share, 0.0);
  EXPECT_EQ(good.false_alarm_episodes, 0u);
  EXPECT_NEAR(*good.brier, 0.0, 1e-12);
  EXPECT_NEAR(*good.release_s, 0.0, 1e-9);

  DetectorTrace noisy = trace_of(random_modes, 0.1);
  for (auto& mu : noisy.mu) {  // random probabilities, normalised
    double sum = 0;
    for (auto& m : mu) sum += (m = random.uniform());
    for (auto& m : mu) m /= sum;
  }
  const CaseScore bad = score_case("random", labels, noisy, nullptr, {});
  EXPECT_LT(bad.faults[0].expected_share, 0.4);  // about 1/4 by chance
  EXPECT_GT(*bad.pre_onset_false_alarm_share, 0.6);
  EXPECT_GT(*bad.false_alarm_episodes_per_min, 100.0);
  EXPECT_GT(*bad.brier, 0.5);

  const std::array<CaseScore, 2> both = {good, bad};
  const ScoreTotals totals = score_totals(both);
  EXPECT_EQ(totals.cases, 2u);
  EXPECT_EQ(totals.positives, 2u);
  // Random output may hold the right status for the dwell by chance (it does here): detection
  // alone says little without the false alarms beside it.
  EXPECT_NEAR(*totals.brier_mean, *bad.brier / 2, 1e-12);
  EXPECT_NEAR(*totals.pre_onset_false_alarm_share, *bad.pre_onset_false_alarm_share / 2, 1e-9);
}

TEST(Score, CleanNegativesAndTheAirborneTime) {
  FaultLabels clean;
  clean.airborne_boot_s = {{2.0, 8.0}};
  // Alarms only on the ground (t < 2 and t >= 8) do not count.
  const CaseScore quiet = score_case("clean", clean, trace_of({2, 2, 1, 1, 1, 1, 1, 1, 4, 4}), nullptr, {});
  EXPECT_FALSE(quiet.positive);
  EXPECT_TRUE(*quiet.clean);
  EXPECT_FALSE(quiet.detected.has_value());
  EXPECT_DOUBLE_EQ(quiet.pre_onset_airborne_s, 6.0);
  EXPECT_EQ(*quiet.pre_onset_false_alarm_share, 0.0);
  const CaseScore noisy = score_case("alarm", clean, trace_of({1, 1, 1, 4, 4, 1, 1, 1, 1, 1}), nullptr, {});
  EXPECT_FALSE(*noisy.clean);
  EXPECT_DOUBLE_EQ(*noisy.pre_onset_false_alarm_share, 2.0 / 6.0);
}

TEST(Score, PositionErrorAgainstTheReferenceAfterOnset) {
  const auto labels = labels_with({{5.0, 9.0}});
  DetectorTrace trace = trace_of({1, 1, 1, 1, 1, 2, 2, 2, 2, 1});
  ReferenceTrack reference;
  for (int i = 0; i <= 20; ++i) {
    reference.t.push_back(i * 0.5);
    reference.position.emplace_back(i * 0.5, 0, 0);  // x = t
  }
  for (std::size_t i = 0; i < trace.t.size(); ++i)  // errors 0 before t = 5, then 1, 2, 3, 4, 5 m
    trace.position.emplace_back(trace.t[i] + (trace.t[i] >= 5 ? trace.t[i] - 4 : 0), 0, 0);
  const CaseScore s = score_case("ref", labels, trace, &reference, {});
  EXPECT_DOUBLE_EQ(*s.position_error_p95_m, 5.0);  // nearest rank of 5 values: the 5th
  ScoreOptions short_window;
  short_window.error_window_s = 3.0;  // t = 5, 6, 7: errors 1, 2, 3 m
  EXPECT_DOUBLE_EQ(*score_case("ref", labels, trace, &reference, short_window).position_error_p95_m, 3.0);
  // No offset before the onset: aligned = as is.
  EXPECT_DOUBLE_EQ(*s.position_error_p95_aligned_m, 5.0);
  // A constant offset of 2 m in z everywhere: the aligned error is the one without it.
  DetectorTrace shifted = trace;
  for (auto& p : shifted.position) p.z() += 2.0;
  const CaseScore t = score_case("ref", labels, shifted, &reference, {});
  EXPECT_DOUBLE_EQ(*t.position_error_p95_m, std::hypot(5.0, 2.0));
  EXPECT_DOUBLE_EQ(*t.position_error_p95_aligned_m, 5.0);
  DetectorTrace blind = trace_of({1, 1, 2});
  EXPECT_THROW(score_case("blind", labels, blind, &reference, {}), InputError);
}

TEST(Score, TheReferenceTrackDatesEachAutopilotSampleByItsOwnTime) {
  // flight.csv rows hold the latest autopilot sample: with px4_position_t the track has each
  // sample once, at its own time; without it, at the times of the rows.
  const testing::TemporaryDirectory directory;
  testing::write_file(directory.file("timed.csv"),
                   "t,px4_x,px4_y,px4_z,px4_position_t\n"
                   "10.0,,,,\n10.1,1,2,3,10.05\n10.2,1,2,3,10.05\n10.3,4,5,6,10.25\n");
  const ReferenceTrack timed = io::read_reference_track(directory.file("timed.csv"));
  ASSERT_EQ(timed.t.size(), 2u);
  EXPECT_EQ(timed.t[0], 10.05);
  EXPECT_EQ(timed.t[1], 10.25);
  EXPECT_EQ(timed.position[1], Vector3(4, 5, 6));
  testing::write_file(directory.file("rows.csv"), "t,px4_x,px4_y,px4_z\n10.1,1,2,3\n10.2,1,2,3\n10.3,4,5,6\n");
  const ReferenceTrack rows = io::read_reference_track(directory.file("rows.csv"));
  ASSERT_EQ(rows.t.size(), 3u);
  EXPECT_EQ(rows.t[2], 10.3);
}

TEST(Score, RefusesAnEmptyOrNonIncreasingTrace) {
  const auto labels = labels_with({{1.0, 2.0}});
  EXPECT_THROW(score_case("empty", labels, DetectorTrace{}, nullptr, {}), InputError);
  DetectorTrace backwards = trace_of({1, 1, 1});
  backwards.t[2] = 0.5;
  EXPECT_THROW(score_case("backwards", labels, backwards, nullptr, {}), InputError);
}

TEST(FaultSpec, ParsesEveryKindWithItsDefaults) {
  const FaultSpec noise = parse_fault_spec("gps.noise:std=7,start=30,duration=20");
  EXPECT_EQ(noise.sensor, Sensor::gps);
  EXPECT_EQ(noise.kind, FaultKind::noise);
  EXPECT_DOUBLE_EQ(noise.start_s, 30);
  EXPECT_DOUBLE_EQ(*noise.duration_s, 20);
  EXPECT_DOUBLE_EQ(noise.number("std_v"), 7);  // the same as std unless given
  EXPECT_EQ(noise.word("accuracy"), "keep");
  EXPECT_EQ(noise.expected_mode(), 2);
  EXPECT_EQ(parse_fault_spec("baro.stuck:start=15,duration=15").expected_mode(), 3);
  EXPECT_EQ(parse_fault_spec("mag.disturbance:gain=0.3,start=1").word("axis"), "z");
  EXPECT_EQ(parse_fault_spec("mag.disturbance:gain=0.3,start=1").expected_mode(), 4);
  EXPECT_FALSE(parse_fault_spec("gps.dropout:start=1").duration_s.has_value());
  EXPECT_DOUBLE_EQ(parse_fault_spec("gps.satellites:count=3,start=1").number("fix"), -1);
  EXPECT_DOUBLE_EQ(parse_fault_spec("gps.jamming:start=1").number("indicator"), 200);
  for (const Sensor sensor : multicopter::kSensors)
    for (const FaultKind kind : {FaultKind::stuck, FaultKind::dropout})
      EXPECT_NO_THROW(parse_fault_spec(std::string(spec_name(sensor)) + "." + std::string(spec_name(kind)) + ":start=0"));
  EXPECT_THROW(parse_fault_spec("gps"), InputError);
  EXPECT_THROW(parse_fault_spec("gps.noise:std=1,start=1,"), InputError);
  EXPECT_THROW(parse_fault_spec("gps.noise:std=nan,start=1"), InputError);
  EXPECT_THROW(parse_fault_spec("gps.satellites:count=1.5e3,start=1"), InputError);
}

}  // namespace
}  // namespace copterhealth::fieldtest
