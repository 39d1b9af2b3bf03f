// Files of the field test bench: the labels JSON written beside an injected log, a detector's
// flight.csv, the reference flight.csv, and the scores JSON (formats in docs/formats.md).
#pragma once

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "copterhealth/fieldtest/fault.hpp"
#include "copterhealth/fieldtest/score.hpp"

namespace copterhealth::io {

nlohmann::ordered_json labels_json(const fieldtest::FaultLabels& labels);
/// Reads a labels file; InputError naming the file and the key when it is not one.
fieldtest::FaultLabels read_labels(const std::string& path);

/// A detector's output: the columns t, mode_id and mu_1..mu_S (est_px..est_pz when present).
fieldtest::DetectorTrace read_detector_trace(const std::string& path);
/// The autopilot's position in a flight.csv of `evaluate` (t, px4_x, px4_y, px4_z; rows without
/// it are skipped).
fieldtest::ReferenceTrack read_reference_track(const std::string& path);

nlohmann::ordered_json case_score_json(const fieldtest::CaseScore& score);
nlohmann::ordered_json score_totals_json(const fieldtest::ScoreTotals& totals);

/// The files of one case: labels, the detector's flight.csv, optionally the clean reference.
struct ScoreCaseFiles {
  std::string labels, flight, reference;
};
/// "name" of a case: its labels file's name without ".labels.json".
std::string case_name(const std::string& labels_path);

/// Reads and scores every case: what `score --json` writes ({"dwell_s", "cases", "totals"}).
/// The scores themselves go to `scores` and `totals` when given.
nlohmann::ordered_json score_files(const std::vector<ScoreCaseFiles>& cases, const fieldtest::ScoreOptions& options,
                                   std::vector<fieldtest::CaseScore>* scores = nullptr,
                                   fieldtest::ScoreTotals* totals = nullptr);

}  // namespace copterhealth::io
