// The field test bench's scorer: any detector's per-step output (time, status, status
// probabilities) against the labels of an injected log. The definitions of every score are in
// docs/field-test-bench.md; io/fieldtest_json.hpp reads the inputs and writes the scores.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "copterhealth/core/types.hpp"
#include "copterhealth/fieldtest/fault.hpp"

namespace copterhealth::fieldtest {

inline constexpr int kStatusCount = multicopter::kHealthStatusCount;
/// The mode_ids a trace may carry: 0 .. S + 1 (S + 1: out of envelope, neither healthy nor an
/// alarm: a tumbling vehicle blames no sensor).
inline constexpr int kVerdictCount = multicopter::kVerdictCount;

/// A detector's output, row by row (a flight.csv: t, mode_id, mu_1..mu_S, optionally est_p*).
struct DetectorTrace {
  std::vector<double> t;                                 // seconds since boot, increasing
  std::vector<int> mode_id;  // 1 healthy, 2..S a sensor, 0 no status, S + 1 out of envelope
  std::vector<std::array<double, kStatusCount>> mu;      // status probabilities
  std::vector<Vector3> position;                         // est_px..est_pz; empty when not given
};

/// The autopilot's own position estimate over the clean source flight (px4_x..px4_z).
struct ReferenceTrack {
  std::vector<double> t;
  std::vector<Vector3> position;
};

struct ScoreOptions {
  double dwell_s = 0.5;  // a status must hold this long to count as a detection or an alarm
  double error_window_s = 10.0;  // the position error is taken over this long from the onset
};

struct FaultScore {
  int expected_mode = 0;
  bool detected = false;
  std::optional<double> delay_s;  // from the fault's start to the detection
  bool first_alarm_correct = false;
  int dominant_mode = 0;          // the status reported for the longest time in the window
  double expected_share = 0.0;    // share of the window's time in the expected status
  /// Detected faults: how long the expected status is still reported after the fault's end (the
  /// run of it that spans the end; 0 when none does). nullopt when not detected or when the
  /// trace ends before the fault does.
  std::optional<double> release_s;
};

/// Seconds spent with true status i (rows) and reported mode_id j (columns 0..S + 1) while
/// airborne.
using Confusion = std::array<std::array<double, kVerdictCount>, kStatusCount>;

struct CaseScore {
  std::string name;
  bool positive = false;                   // the labels hold a fault
  std::vector<FaultScore> faults;
  // The first fault's scores (positives); nullopt for a clean negative.
  std::optional<bool> detected, first_alarm_correct;
  std::optional<int> dominant_mode;
  std::optional<double> delay_s;
  std::optional<double> release_s;         // the first fault's
  std::optional<bool> clean;               // negatives: no alarm held for the dwell while airborne
  double pre_onset_airborne_s = 0.0;       // airborne time before the first fault (all of it: negatives)
  double pre_onset_alarm_s = 0.0;
  std::optional<double> pre_onset_false_alarm_share;  // nullopt when there is no such time
  std::size_t false_alarm_episodes = 0;
  std::optional<double> false_alarm_episodes_per_min;
  std::optional<double> brier;             // time-weighted over the airborne rows
  Confusion confusion_s{};
  std::optional<double> position_error_p95_m;  // over the error window from the first fault's start
  // The same with the two frames' offset before the onset removed: the mean of est - reference
  // over the airborne rows of the error window before the first fault's start.
  std::optional<double> position_error_p95_aligned_m;
};

struct ScoreTotals {
  std::size_t cases = 0, positives = 0, negatives = 0;
  std::size_t detected = 0, first_alarm_correct = 0, negatives_clean = 0;
  std::optional<double> delay_median_s, delay_max_s;
  std::optional<double> release_median_s, release_max_s;  // over the cases with a release_s
  std::optional<double> pre_onset_false_alarm_share;  // pooled over the cases' pre-onset airborne time
  std::optional<double> false_alarm_episodes_per_min;  // pooled likewise
  std::optional<double> brier_mean;
  std::optional<double> position_error_p95_mean_m, position_error_p95_aligned_mean_m;
  Confusion confusion_s{};
};

/// Scores one case. InputError when the trace is empty or not increasing in time, or when a
/// reference is given and the trace has no position estimate.
CaseScore score_case(const std::string& name, const FaultLabels& labels, const DetectorTrace& trace,
                     const ReferenceTrack* reference, const ScoreOptions& options);
ScoreTotals score_totals(std::span<const CaseScore> cases);

}  // namespace copterhealth::fieldtest
