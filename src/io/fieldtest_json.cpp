#include "copterhealth/io/fieldtest_json.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/csv_reader.hpp"
#include "copterhealth/io/json_input.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

using nlohmann::json;
using nlohmann::ordered_json;
using namespace fieldtest;

namespace {

template <class T>
ordered_json optional_json(const std::optional<T>& value) {
  return value ? ordered_json(*value) : ordered_json(nullptr);
}

/// The value of `key` in `object` as a T; InputError naming the file and the key otherwise.
template <class T>
T required(const json& object, const std::string& key, const std::string& path, const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end()) throw InputError(path, 0, where + key, "missing");
  if constexpr (std::is_same_v<T, double>) {
    if (!it->is_number()) throw InputError(path, 0, where + key, "expected a number");
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!it->is_string()) throw InputError(path, 0, where + key, "expected a string");
  } else {
    if (!it->is_number_integer()) throw InputError(path, 0, where + key, "expected an integer");
  }
  return it->get<T>();
}

std::ifstream open_input(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open the file");
  return in;
}

}  // namespace

ordered_json labels_json(const FaultLabels& labels) {
  ordered_json faults = ordered_json::array();
  for (const FaultLabel& f : labels.faults) {
    ordered_json params = ordered_json::object();
    for (const auto& [key, value] : f.spec.numbers) params[key] = value;
    for (const auto& [key, value] : f.spec.words) params[key] = value;
    faults.push_back({{"sensor", spec_name(f.spec.sensor)},
                      {"kind", spec_name(f.spec.kind)},
                      {"spec", f.spec.text},
                      {"params", params},
                      {"start_boot_s", f.start_boot_s},
                      {"end_boot_s", f.end_boot_s},
                      {"start_log_s", f.start_log_s},
                      {"end_log_s", f.end_log_s},
                      {"expected_mode", f.expected_mode},
                      {"topics", f.topics},
                      {"samples", f.samples}});
  }
  ordered_json airborne = ordered_json::array();
  for (const auto& [a, b] : labels.airborne_boot_s) airborne.push_back({a, b});
  return {{"source", labels.source},     {"sha256", labels.sha256},
          {"seed", labels.seed},         {"log_start_boot_s", labels.log_start_boot_s},
          {"faults", faults},            {"airborne_boot_s", airborne},
          {"airborne_source", labels.airborne_source}};
}

FaultLabels read_labels(const std::string& path) {
  const json j = parse_json_document(read_text_file(path, kSettingsFileLimit), path);
  if (!j.is_object()) throw InputError(path, 0, "", "a labels file is a JSON object");
  FaultLabels labels;
  if (j.contains("source") && j["source"].is_string()) labels.source = j["source"];
  if (j.contains("sha256") && j["sha256"].is_string()) labels.sha256 = j["sha256"];
  const auto faults = j.find("faults");
  if (faults == j.end() || !faults->is_array()) throw InputError(path, 0, "faults", "expected a list (empty for a clean log)");
  for (std::size_t i = 0; i < faults->size(); ++i) {
    const json& f = (*faults)[i];
    const std::string where = "faults[" + std::to_string(i) + "].";
    if (!f.is_object()) throw InputError(path, 0, where, "expected an object");
    FaultLabel label;
    label.expected_mode = required<int>(f, "expected_mode", path, where);
    if (label.expected_mode < 2 || label.expected_mode > kStatusCount)
      throw InputError(path, 0, where + "expected_mode", "expected 2 .. " + std::to_string(kStatusCount));
    label.start_boot_s = required<double>(f, "start_boot_s", path, where);
    label.end_boot_s = required<double>(f, "end_boot_s", path, where);
    if (!(label.end_boot_s > label.start_boot_s)) throw InputError(path, 0, where + "end_boot_s", "must be after start_boot_s");
    if (f.contains("spec") && f["spec"].is_string()) label.spec.text = f["spec"];
    labels.faults.push_back(std::move(label));
  }
  if (const auto airborne = j.find("airborne_boot_s"); airborne != j.end()) {
    if (!airborne->is_array()) throw InputError(path, 0, "airborne_boot_s", "expected a list of [start, end]");
    for (const json& interval : *airborne) {
      if (!interval.is_array() || interval.size() != 2 || !interval[0].is_number() || !interval[1].is_number())
        throw InputError(path, 0, "airborne_boot_s", "expected a list of [start, end]");
      labels.airborne_boot_s.emplace_back(interval[0].get<double>(), interval[1].get<double>());
    }
  }
  return labels;
}

DetectorTrace read_detector_trace(const std::string& path) {
  std::ifstream in = open_input(path);
  CsvReader reader(in, path, {"pM_source"});
  const int t = reader.require("t"), mode = reader.require("mode_id");
  std::array<int, kStatusCount> mu{};
  for (int j = 0; j < kStatusCount; ++j) mu[std::size_t(j)] = reader.require("mu_" + std::to_string(j + 1));
  const auto px = reader.find("est_px"), py = reader.find("est_py"), pz = reader.find("est_pz");
  DetectorTrace trace;
  while (reader.next()) {
    const double time = reader.number(t), m = reader.number(mode);
    if (!std::isfinite(time)) reader.fail(t, "expected a time");
    if (!(m >= 0 && m < kVerdictCount && m == std::floor(m)))
      reader.fail(mode, "expected a status id 0 .. " + std::to_string(kVerdictCount - 1));
    trace.t.push_back(time);
    trace.mode_id.push_back(static_cast<int>(m));
    auto& row = trace.mu.emplace_back();
    for (int j = 0; j < kStatusCount; ++j) row[std::size_t(j)] = reader.number(mu[std::size_t(j)]);
    if (px && py && pz) trace.position.emplace_back(reader.number(*px), reader.number(*py), reader.number(*pz));
  }
  return trace;
}

ReferenceTrack read_reference_track(const std::string& path) {
  std::ifstream in = open_input(path);
  CsvReader reader(in, path, {"pM_source"});
  const int x = reader.require("px4_x"), y = reader.require("px4_y"), z = reader.require("px4_z");
  // The samples at their own log times where the file has them (px4_position_t: each row
  // holds the latest sample, which a row's time t would date up to a logging interval late).
  const int t = reader.find("px4_position_t").value_or(reader.require("t"));
  ReferenceTrack track;
  while (reader.next()) {
    const Vector3 p(reader.number(x), reader.number(y), reader.number(z));
    const double time = reader.number(t);
    if (!p.allFinite() || !std::isfinite(time) || (!track.t.empty() && time <= track.t.back())) continue;
    track.t.push_back(time);
    track.position.push_back(p);
  }
  return track;
}

namespace {

ordered_json confusion_json(const Confusion& confusion) {
  ordered_json rows = ordered_json::array();
  for (const auto& row : confusion) rows.push_back(row);
  return rows;
}

}  // namespace

ordered_json case_score_json(const CaseScore& s) {
  ordered_json faults = ordered_json::array();
  for (const FaultScore& f : s.faults)
    faults.push_back({{"expected_mode", f.expected_mode},
                      {"detected", f.detected},
                      {"delay_s", optional_json(f.delay_s)},
                      {"first_alarm_correct", f.first_alarm_correct},
                      {"dominant_mode", f.dominant_mode},
                      {"expected_share", f.expected_share},
                      {"release_s", optional_json(f.release_s)}});
  return {{"name", s.name},
          {"positive", s.positive},
          {"detected", optional_json(s.detected)},
          {"first_alarm_correct", optional_json(s.first_alarm_correct)},
          {"dominant_mode", optional_json(s.dominant_mode)},
          {"delay_s", optional_json(s.delay_s)},
          {"clean", optional_json(s.clean)},
          {"pre_onset_airborne_s", s.pre_onset_airborne_s},
          {"pre_onset_false_alarm_share", optional_json(s.pre_onset_false_alarm_share)},
          {"false_alarm_episodes", s.false_alarm_episodes},
          {"false_alarm_episodes_per_min", optional_json(s.false_alarm_episodes_per_min)},
          {"brier", optional_json(s.brier)},
          {"position_error_p95_m", optional_json(s.position_error_p95_m)},
          {"position_error_p95_aligned_m", optional_json(s.position_error_p95_aligned_m)},
          {"confusion_s", confusion_json(s.confusion_s)},
          {"faults", faults},
          {"release_s", optional_json(s.release_s)}};
}

ordered_json score_totals_json(const ScoreTotals& t) {
  return {{"cases", t.cases},
          {"positives", t.positives},
          {"negatives", t.negatives},
          {"detected", t.detected},
          {"first_alarm_correct", t.first_alarm_correct},
          {"negatives_clean", t.negatives_clean},
          {"delay_median_s", optional_json(t.delay_median_s)},
          {"delay_max_s", optional_json(t.delay_max_s)},
          {"pre_onset_false_alarm_share", optional_json(t.pre_onset_false_alarm_share)},
          {"false_alarm_episodes_per_min", optional_json(t.false_alarm_episodes_per_min)},
          {"brier_mean", optional_json(t.brier_mean)},
          {"position_error_p95_mean_m", optional_json(t.position_error_p95_mean_m)},
          {"position_error_p95_aligned_mean_m", optional_json(t.position_error_p95_aligned_mean_m)},
          {"confusion_s", confusion_json(t.confusion_s)},
          {"release_median_s", optional_json(t.release_median_s)},
          {"release_max_s", optional_json(t.release_max_s)}};
}

std::string case_name(const std::string& labels_path) {
  std::string name = std::filesystem::path(labels_path).filename().string();
  for (const std::string suffix : {".labels.json", ".json"})
    if (name.size() > suffix.size() && name.ends_with(suffix)) return name.substr(0, name.size() - suffix.size());
  return name;
}

ordered_json score_files(const std::vector<ScoreCaseFiles>& cases, const ScoreOptions& options,
                         std::vector<CaseScore>* scores_out, ScoreTotals* totals_out) {
  std::vector<CaseScore> scores;
  ordered_json list = ordered_json::array();
  for (const auto& c : cases) {
    const auto labels = read_labels(c.labels);
    const auto trace = read_detector_trace(c.flight);
    std::optional<ReferenceTrack> reference;
    if (!c.reference.empty()) reference = read_reference_track(c.reference);
    auto score = score_case(case_name(c.labels), labels, trace, reference ? &*reference : nullptr, options);
    auto j = case_score_json(score);
    j["labels"] = c.labels;
    j["flight"] = c.flight;
    list.push_back(std::move(j));
    scores.push_back(std::move(score));
  }
  const ScoreTotals totals = score_totals(scores);
  ordered_json out = {{"dwell_s", options.dwell_s}, {"error_window_s", options.error_window_s}, {"cases", list}, {"totals", score_totals_json(totals)}};
  if (scores_out) *scores_out = std::move(scores);
  if (totals_out) *totals_out = totals;
  return out;
}

}  // namespace copterhealth::io
