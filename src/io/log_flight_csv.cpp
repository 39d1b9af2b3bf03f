#include "copterhealth/io/log_flight_csv.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/flight_csv.hpp"
#include "copterhealth/io/metrics_json.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

using evaluation::LogEvaluationSettings;
using evaluation::LogStep;

namespace {

// Columns added after the first release go at the end, whatever their place in the model's
// vectors: the column list is a contract (docs/formats.md). The range finder's reading and
// test ratio are such columns.
bool appended_row(int row) { return row == multicopter::imu::kRangeD; }
bool appended_group(const evaluation::TestRatioGroup& group) { return appended_row(group.first); }

}  // namespace

std::vector<std::string> log_flight_columns(std::span<const double> horizons) {
  std::vector<std::string> columns = {
      "k", "t", "est_px", "est_py", "est_pz", "est_vx", "est_vy", "est_vz", "est_phi", "est_theta", "est_psi",
      "est_bax", "est_bay", "est_baz", "std_px", "std_py", "std_pz"};
  for (int j = 1; j <= multicopter::kHealthStatusCount; ++j) columns.push_back("mu_" + std::to_string(j));
  columns.insert(columns.end(), {"mode_id", "H", "H_threshold", "pM_x", "pM_y", "pM_z", "pM_source", "y_gps_n",
                                 "y_gps_e", "y_gps_d", "y_gps_vn", "y_gps_ve", "y_gps_vd", "y_baro_d", "y_heading",
                                 "y_mag_strength", "y_gps_accuracy", "y_gps_report", "y_baro_report",
                                 "y_mag_report"});
  for (const auto& group : evaluation::kTestRatioGroups)
    if (!appended_group(group)) columns.push_back("test_ratio_" + std::string(group.name));
  columns.insert(columns.end(), {"px4_x", "px4_y", "px4_z", "px4_pos_test_ratio", "px4_vel_test_ratio",
                                 "px4_hgt_test_ratio", "px4_mag_test_ratio", "px4_gps_check_fail_flags",
                                 "px4_position_t", "y_range_d"});
  for (const auto& group : evaluation::kTestRatioGroups)
    if (appended_group(group)) columns.push_back("test_ratio_" + std::string(group.name));
  columns.insert(columns.end(), {"px4_nav_state", "px4_armed"});
  for (auto& column : prediction_columns(horizons)) columns.push_back(column);
  return columns;
}

void write_log_flight_header(std::ostream& out, std::span<const double> horizons) {
  const auto columns = log_flight_columns(horizons);
  for (std::size_t i = 0; i < columns.size(); ++i) out << (i ? "," : "") << columns[i];
  out << '\n';
}

void write_log_flight_row(std::ostream& out, const LogStep& step, std::size_t horizons) {
  CsvLine line(out);
  line << step.k << ',' << step.t;
  for (int i = 0; i < 12; ++i) line << ',' << step.mean[i];
  for (int i = 0; i < 3; ++i) line << ',' << step.position_std[i];
  for (double mu : step.mu) line << ',' << mu;
  line << ',' << step.mode_id << ',' << step.H << ',' << step.H_threshold;
  for (int i = 0; i < 3; ++i) line << ',' << step.reference[i];
  line << ',' << step.reference_source;
  for (int row = 0; row < multicopter::imu::kMeasurementDim; ++row)
    if (!appended_row(row)) (line << ',').value_or_empty(step.y[static_cast<std::size_t>(row)]);
  for (std::size_t g = 0; g < evaluation::kTestRatioGroups.size(); ++g)
    if (!appended_group(evaluation::kTestRatioGroups[g])) (line << ',').value_or_empty(step.test_ratio[g]);
  for (int i = 0; i < 3; ++i) (line << ',').value_or_empty(step.autopilot_position[i]);
  const auto& a = step.autopilot;
  for (double v : {a.pos_test_ratio, a.vel_test_ratio, a.hgt_test_ratio, a.mag_test_ratio, a.gps_check_fail_flags})
    (line << ',').value_or_empty(v);
  (line << ',').value_or_empty(step.autopilot_position_t);
  for (int row = 0; row < multicopter::imu::kMeasurementDim; ++row)
    if (appended_row(row)) (line << ',').value_or_empty(step.y[static_cast<std::size_t>(row)]);
  for (std::size_t g = 0; g < evaluation::kTestRatioGroups.size(); ++g)
    if (appended_group(evaluation::kTestRatioGroups[g])) (line << ',').value_or_empty(step.test_ratio[g]);
  (line << ',').value_or_empty(step.flight_mode);
  (line << ',').value_or_empty(step.armed);
  write_prediction_cells(line, step.H_pred, horizons);
  line << '\n';
}

namespace {

/// A numeric setting: where it goes, and the values it may take.
struct NumericSetting {
  std::function<void(LogEvaluationSettings&, double)> set;
  double lowest;        // the smallest value allowed ...
  bool lowest_allowed;  // ... itself allowed (>=) or not (>)
  double highest = std::numeric_limits<double>::infinity();  // the largest allowed
  const char* unit = "";
  bool integer = false;  // a count: whole numbers only

  bool allows(double v) const {
    return (lowest_allowed ? v >= lowest : v > lowest) && v <= highest && (!integer || v == std::floor(v));
  }
  std::string requirement() const {
    auto number = [](double v) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", v);
      return std::string(text);
    };
    std::string text = std::string(lowest_allowed ? ">= " : "> ") + number(lowest);
    if (std::isfinite(highest))
      text = "in " + std::string(lowest_allowed ? "[" : "(") + number(lowest) + ", " + number(highest) + "]";
    if (integer) text = "an integer " + text;
    return *unit ? text + " [" + unit + "]" : text;
  }
};

const std::map<std::string, NumericSetting>& numeric_settings() {
  // Noises may be 0 (no noise); standard deviations of readings, gates, sizes and rates of
  // time must be positive: with 0 a filter's innovation covariance or a test ratio's
  // denominator could vanish.
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  static const std::map<std::string, NumericSetting> settings = {
#define COPTERHEALTH_MODEL_KEY(name, lowest, allowed, unit) \
  {"model." #name, {[](LogEvaluationSettings& s, double v) { s.model.name = v; }, lowest, allowed, kInfinity, unit}}
      COPTERHEALTH_MODEL_KEY(g, 0.0, false, "m/s^2"),
      COPTERHEALTH_MODEL_KEY(accel_noise, 0.0, true, "m/s^2"),
      COPTERHEALTH_MODEL_KEY(gyro_noise, 0.0, true, "rad/s"),
      COPTERHEALTH_MODEL_KEY(position_noise, 0.0, true, "m/sqrt(s)"),
      COPTERHEALTH_MODEL_KEY(accel_bias_noise, 0.0, true, "m/s^2/sqrt(s)"),
      COPTERHEALTH_MODEL_KEY(accel_bias_initial_std, 0.0, true, "m/s^2"),
      COPTERHEALTH_MODEL_KEY(gps_horizontal_std, 0.0, false, "m"),
      COPTERHEALTH_MODEL_KEY(gps_vertical_std, 0.0, false, "m"),
      COPTERHEALTH_MODEL_KEY(gps_velocity_std, 0.0, false, "m/s"),
      COPTERHEALTH_MODEL_KEY(baro_std, 0.0, false, "m"),
      COPTERHEALTH_MODEL_KEY(baro_static_pressure_coefficient, 0.0, true, ""),
      COPTERHEALTH_MODEL_KEY(heading_std, 0.0, false, "rad"),
      COPTERHEALTH_MODEL_KEY(range_noise, 0.0, false, "m"),
      COPTERHEALTH_MODEL_KEY(range_scale_error, 0.0, true, "m/m"),
      COPTERHEALTH_MODEL_KEY(gps_position_anomaly_variance, 0.0, true, "m^2"),
      COPTERHEALTH_MODEL_KEY(gps_velocity_anomaly_variance, 0.0, true, "(m/s)^2"),
      COPTERHEALTH_MODEL_KEY(baro_anomaly_variance, 0.0, true, "m^2"),
      COPTERHEALTH_MODEL_KEY(compass_anomaly_variance, 0.0, true, "rad^2"),
      COPTERHEALTH_MODEL_KEY(anomaly_onset_rate, 0.0, true, "1/s"),
      COPTERHEALTH_MODEL_KEY(anomaly_recovery_rate, 0.0, true, "1/s"),
      COPTERHEALTH_MODEL_KEY(anomaly_switch_rate, 0.0, true, "1/s"),
      COPTERHEALTH_MODEL_KEY(mag_strength_std, 0.0, false, ""),
      COPTERHEALTH_MODEL_KEY(mag_strength_anomaly_variance, 0.0, true, ""),
      COPTERHEALTH_MODEL_KEY(gps_eph_nominal, 0.0, false, "m"),
      COPTERHEALTH_MODEL_KEY(gps_accuracy_log_std, 0.0, false, ""),
      COPTERHEALTH_MODEL_KEY(gps_accuracy_anomaly_variance, 0.0, true, ""),
      COPTERHEALTH_MODEL_KEY(report_std, 0.0, false, ""),
      COPTERHEALTH_MODEL_KEY(report_anomaly_variance, 0.0, true, ""),
#undef COPTERHEALTH_MODEL_KEY
      {"model.initial_healthy_probability",
       {[](LogEvaluationSettings& s, double v) { s.model.initial_healthy_probability = v; }, 0.0, false, 1.0}},
      {"health.eps", {[](LogEvaluationSettings& s, double v) { s.health_set.eps = v; }, 0.0, false, kInfinity, "m"}},
      {"health.window", {[](LogEvaluationSettings& s, double v) { s.window = v; }, 0.0, false, kInfinity, "s"}},
      {"health.prediction_interval",
       {[](LogEvaluationSettings& s, double v) { s.forecast.interval = v; }, 0.0, false, kInfinity, "s"}},
      {"health.hold_std", {[](LogEvaluationSettings& s, double v) { s.hold_std = v; }, 0.0, false, kInfinity, "m"}},
      {"anomaly_variance_time",
       {[](LogEvaluationSettings& s, double v) { s.anomaly_variance_time = v; }, 0.0, false, kInfinity, "s"}},
      {"hold_ratio", {[](LogEvaluationSettings& s, double v) { s.hold_ratio = v; }, 0.0, true, kInfinity}},
      {"hold_window", {[](LogEvaluationSettings& s, double v) { s.hold_window = v; }, 0.0, false, kInfinity, "s"}},
      {"consistency_window",
       {[](LogEvaluationSettings& s, double v) { s.consistency_window = v; }, 0.0, false, kInfinity, "s"}},
      {"unexplained_ratio",
       {[](LogEvaluationSettings& s, double v) { s.unexplained_ratio = v; }, 0.0, true, kInfinity}},
      {"envelope.max_tilt_deg",
       {[](LogEvaluationSettings& s, double v) {
          s.envelope.max_tilt_deg = v;
          s.envelope.tilt_from_log = false;
        },
        0.0, false, 180.0, "deg"}},
      {"envelope.hold", {[](LogEvaluationSettings& s, double v) { s.envelope.hold = v; }, 0.0, true, kInfinity, "s"}},
      {"envelope.tilt_time", {[](LogEvaluationSettings& s, double v) { s.envelope.tilt_time = v; }, 0.0, true, kInfinity, "s"}},
      {"envelope.free_fall", {[](LogEvaluationSettings& s, double v) { s.envelope.free_fall = v; }, 0.0, true, kInfinity, "m/s^2"}},
      {"envelope.free_fall_time",
       {[](LogEvaluationSettings& s, double v) { s.envelope.free_fall_time = v; }, 0.0, true, kInfinity, "s"}},
      {"envelope.impact", {[](LogEvaluationSettings& s, double v) { s.envelope.impact = v; }, 0.0, false, kInfinity, "m/s^2"}},
      {"envelope.impact_window",
       {[](LogEvaluationSettings& s, double v) { s.envelope.impact_window = v; }, 0.0, false, kInfinity, "s"}},
      {"reports.timeout_min", {[](LogEvaluationSettings& s, double v) { s.reports.timeout_min = v; }, 0.0, false, kInfinity, "s"}},
      {"reports.timeout_intervals",
       {[](LogEvaluationSettings& s, double v) { s.reports.timeout_intervals = v; }, 0.0, false}},
      {"reports.nominal_intervals",
       {[](LogEvaluationSettings& s, double v) { s.reports.nominal_intervals = int(v); }, 1.0, true, 1e6, "", true}},
      {"reports.stuck_readings",
       {[](LogEvaluationSettings& s, double v) { s.reports.stuck_readings = int(v); }, 2.0, true, 1e6, "", true}},
      {"reports.stuck_min_s", {[](LogEvaluationSettings& s, double v) { s.reports.stuck_min_s = v; }, 0.0, true, kInfinity, "s"}},
      {"receiver.jamming_indicator",
       {[](LogEvaluationSettings& s, double v) { s.receiver.jamming_indicator = v; }, 0.0, true}},
      {"receiver.jamming_state", {[](LogEvaluationSettings& s, double v) { s.receiver.jamming_state = v; }, 0.0, false}},
      {"receiver.noise_factor", {[](LogEvaluationSettings& s, double v) { s.receiver.noise_factor = v; }, 0.0, false}},
      {"receiver.noise_reports",
       {[](LogEvaluationSettings& s, double v) { s.receiver.noise_reports = int(v); }, 1.0, true, 1e6, "", true}},
      {"receiver.drift_window",
       {[](LogEvaluationSettings& s, double v) { s.receiver.drift_window = v; }, 0.0, false, kInfinity, "s"}},
      {"receiver.drift_factor", {[](LogEvaluationSettings& s, double v) { s.receiver.drift_factor = v; }, 0.0, false}},
      {"input_noise_time",
       {[](LogEvaluationSettings& s, double v) { s.input_noise_time = v; }, 0.0, false, kInfinity, "s"}},
      {"gates.gps_position", {[](LogEvaluationSettings& s, double v) { s.gates.gps_position = v; }, 0.0, false}},
      {"gates.gps_velocity", {[](LogEvaluationSettings& s, double v) { s.gates.gps_velocity = v; }, 0.0, false}},
      {"gates.baro", {[](LogEvaluationSettings& s, double v) { s.gates.baro = v; }, 0.0, false}},
      {"gates.heading", {[](LogEvaluationSettings& s, double v) { s.gates.heading = v; }, 0.0, false}},
      {"gates.mag_strength", {[](LogEvaluationSettings& s, double v) { s.gates.mag_strength = v; }, 0.0, false}},
      {"gates.gps_accuracy", {[](LogEvaluationSettings& s, double v) { s.gates.gps_accuracy = v; }, 0.0, false}},
      {"gates.range", {[](LogEvaluationSettings& s, double v) { s.gates.range = v; }, 0.0, false}},
      {"gps_delay", {[](LogEvaluationSettings& s, double v) { s.gps_delay = v; }, 0.0, true, 1.0, "s"}},
      {"range_aid.max_height",
       {[](LogEvaluationSettings& s, double v) { s.range_aid.max_height = v; }, 0.0, true, kInfinity, "m"}},
      {"range_aid.max_tilt_deg",
       {[](LogEvaluationSettings& s, double v) { s.range_aid.max_tilt_deg = v; }, 0.0, true, 90.0, "deg"}},
      {"range_aid.reset_time",
       {[](LogEvaluationSettings& s, double v) { s.range_aid.reset_time = v; }, 0.0, true, kInfinity, "s"}},
      {"estimator.recognition_threshold",
       {[](LogEvaluationSettings& s, double v) { s.imm.recognition_threshold = v; }, 0.0, false, 1.0}},
      {"setpoint_max_age", {[](LogEvaluationSettings& s, double v) { s.setpoint_max_age = v; }, 0.0, true, kInfinity, "s"}},
      // The step the model is built for is the log's median IMU step, clamped to [1e-4 s, max_step].
      {"max_step", {[](LogEvaluationSettings& s, double v) { s.max_step = v; }, 1e-4, true, kInfinity, "s"}},
  };
  return settings;
}

}  // namespace

std::vector<std::string> log_setting_keys() {
  std::vector<std::string> keys;
  for (const auto& [key, setting] : numeric_settings()) keys.push_back(key);
  keys.emplace_back("calibration");
  keys.emplace_back("health.region");
  keys.emplace_back("health.centre");
  keys.emplace_back("health.horizons");
  keys.emplace_back("health.prediction_particles");
  keys.emplace_back("estimator.policy");
  keys.emplace_back("declination_deg");
  keys.emplace_back("tilt_from_autopilot");
  keys.emplace_back("noise_scales_with_step");
  keys.emplace_back("use_mag_strength");
  keys.emplace_back("use_gps_accuracy");
  keys.emplace_back("gps_noise_from_receiver");
  keys.emplace_back("use_reports");
  keys.emplace_back("estimate_anomaly_variance");
  keys.emplace_back("use_envelope");
  keys.emplace_back("use_range_aid");
  keys.emplace_back("mag_reference_samples");
  return keys;
}

void apply_log_setting(LogEvaluationSettings& settings, const std::string& assignment) {
  const auto equals = assignment.find('=');
  if (equals == std::string::npos) throw InputError("", 0, "--set", "expected KEY=VALUE, got '" + assignment + "'");
  apply_log_setting(settings, assignment.substr(0, equals), assignment.substr(equals + 1));
}

void apply_log_setting(LogEvaluationSettings& settings, const std::string& key, const std::string& value) {
  if (key == "calibration") {
    if (value == "leading")
      settings.calibration = evaluation::CalibrationSource::leading;
    else if (value == "whole-log")
      settings.calibration = evaluation::CalibrationSource::whole_log;
    else
      throw InputError("", 0, "--set " + key, "expected leading or whole-log");
    return;
  }
  if (key == "health.region") {
    if (!health::parse(value, settings.health_set.region))
      throw InputError("", 0, "--set " + key, "expected ball or box");
    return;
  }
  if (key == "health.centre") {
    const auto source = health::parse_centre_source(value);
    if (!source) throw InputError("", 0, "--set " + key, "expected setpoint or autopilot");
    settings.health_set.centre = *source;
    return;
  }
  if (key == "health.horizons") {  // a list in seconds: [1, 5], 1,5 or [] (none)
    std::string list = value;
    if (list.starts_with('[') && list.ends_with(']')) list = list.substr(1, list.size() - 2);
    std::vector<double> horizons;
    std::stringstream items(list);
    for (std::string item; std::getline(items, item, ',');) {
      std::size_t used = 0;
      double horizon = 0.0;
      try {
        horizon = std::stod(item, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || item.find_first_not_of(" ", used) != std::string::npos)
        throw InputError("", 0, "--set " + key, "expected a list of horizons in seconds, e.g. [1, 5], got '" + value + "'");
      horizons.push_back(horizon);
    }
    health::ForecastSettings forecast = settings.forecast;
    forecast.horizons = horizons;
    if (const auto problem = forecast.problem(multicopter::TrackingPredictor::kPredictionStep))
      throw InputError("", 0, "--set " + key, *problem);
    settings.forecast = forecast;
    return;
  }
  if (key == "estimator.policy") {
    if (!hybrid::parse(value, settings.imm.policy))
      throw InputError("", 0, "--set " + key, "expected drop, inflate or discard");
    return;
  }
  double number = 0.0;
  std::size_t used = 0;
  try {
    number = std::stod(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != value.size() || !std::isfinite(number))
    throw InputError("", 0, "--set " + key, "expected a number, got '" + value + "'");
  for (auto [name, flag] : {std::pair{"tilt_from_autopilot", &settings.tilt_from_autopilot},
                             std::pair{"noise_scales_with_step", &settings.noise_scales_with_step},
                             std::pair{"use_mag_strength", &settings.use_mag_strength},
                             std::pair{"use_gps_accuracy", &settings.use_gps_accuracy},
                             std::pair{"gps_noise_from_receiver", &settings.gps_noise_from_receiver},
                             std::pair{"use_reports", &settings.use_reports},
                             std::pair{"estimate_anomaly_variance", &settings.estimate_anomaly_variance},
                             std::pair{"use_envelope", &settings.use_envelope},
                             std::pair{"use_range_aid", &settings.range_aid.use}}) {
    if (key != name) continue;
    if (number != 0.0 && number != 1.0) throw InputError("", 0, "--set " + key, "expected 0 or 1");
    *flag = number == 1.0;
    return;
  }
  if (key == "health.prediction_particles") {
    if (number < 1.0 || number > 100000 || number != std::floor(number))
      throw InputError("", 0, "--set " + key, "expected a whole number from 1 to 100000");
    settings.forecast.particles = static_cast<int>(number);
    return;
  }
  if (key == "mag_reference_samples") {
    if (number < 1.0 || number > 1e6 || number != std::floor(number))
      throw InputError("", 0, "--set " + key, "expected a whole number from 1 to 1000000");
    settings.mag_reference_samples = static_cast<int>(number);
    return;
  }
  if (key == "declination_deg") {
    if (std::abs(number) > 180.0) throw InputError("", 0, "--set " + key, "must be in [-180, 180] [deg]");
    settings.declination_override_deg = number;
    return;
  }
  if (key == "model.accel_noise" || key == "model.gyro_noise") settings.input_noise_from_log = false;
  if (key.starts_with("range_aid.") || key == "model.range_noise" || key == "model.range_scale_error" ||
      key == "gates.range")
    settings.range_aid.parameters_from_log = false;
  const auto it = numeric_settings().find(key);
  if (it == numeric_settings().end()) {
    std::string known;
    for (const auto& k : log_setting_keys()) known += (known.empty() ? "" : ", ") + k;
    throw InputError("", 0, "--set " + key, "unknown key for a log evaluation (known: " + known + ")");
  }
  if (!it->second.allows(number)) throw InputError("", 0, "--set " + key, "must be " + it->second.requirement());
  it->second.set(settings, number);
}

nlohmann::json to_json(const evaluation::LogSummary& summary, const LogEvaluationSettings& settings) {
  const auto& m = settings.model;
  nlohmann::json time_fraction = {{"none", summary.time_fraction_recognised[0]}};
  nlohmann::json test_ratio_names = nlohmann::json::array();
  for (const auto& group : evaluation::kTestRatioGroups) test_ratio_names.push_back(std::string(group.name));
  for (const auto& info : multicopter::kStatusTable)
    time_fraction[std::string(info.name)] = summary.time_fraction_recognised[static_cast<std::size_t>(info.status)];
  const auto& envelope = multicopter::kOutOfEnvelopeInfo;
  time_fraction[std::string(envelope.name)] = summary.time_fraction_recognised[multicopter::kOutOfEnvelope];
  nlohmann::json document = {
      {"steps", summary.steps},
      {"t_start", summary.t_start},
      {"t_end", summary.t_end},
      {"nominal_dt", summary.nominal_dt},
      {"accel_noise_used", summary.accel_noise},
      {"gyro_noise_used", summary.gyro_noise},
      {"status_names", status_names_json()},
      {"statuses", statuses_json()},
      {"out_of_envelope",
       {{"id", multicopter::kOutOfEnvelope}, {"name", std::string(envelope.name)},
        {"title", std::string(envelope.title)}, {"colour", std::string(envelope.colour)}}},
      {"time_fraction_recognised", time_fraction},
      {"mean_mu", summary.mean_mu},
      {"mean_H", summary.mean_H},
      {"test_ratio_names", test_ratio_names},
      {"mag_reference_gauss", summary.mag_reference},
      {"max_test_ratio", summary.max_test_ratio},
      {"fraction_test_ratio_above_1", summary.fraction_test_ratio_above_1},
      {"reference_sources", summary.reference_sources},
      {"notes", summary.notes},
      {"settings",
       {{"eps", settings.health_set.eps},
        {"region", std::string(health::to_string(settings.health_set.region))},
        {"centre", std::string(health::to_string(settings.health_set.centre))},
        {"window", settings.window},
        {"calibration", settings.calibration == evaluation::CalibrationSource::leading ? "leading" : "whole-log"},
        {"input_noise_time", settings.input_noise_time},
        {"tilt_from_autopilot", settings.tilt_from_autopilot},
        {"noise_scales_with_step", settings.noise_scales_with_step},
        {"use_mag_strength", settings.use_mag_strength},
        {"use_gps_accuracy", settings.use_gps_accuracy},
        {"gps_noise_from_receiver", settings.gps_noise_from_receiver},
        {"use_reports", settings.use_reports},
        {"estimate_anomaly_variance", settings.estimate_anomaly_variance},
        {"anomaly_variance_time", settings.anomaly_variance_time},
        {"hold_ratio", settings.hold_ratio},
        {"hold_window", settings.hold_window},
        {"consistency_window", settings.consistency_window},
        {"unexplained_ratio", settings.unexplained_ratio},
        {"use_envelope", settings.use_envelope},
        {"envelope",
         {{"max_tilt_deg", settings.envelope.max_tilt_deg},
          {"tilt_from_log", settings.envelope.tilt_from_log},
          {"tilt_time", settings.envelope.tilt_time},
          {"free_fall", settings.envelope.free_fall},
          {"free_fall_time", settings.envelope.free_fall_time},
          {"impact", settings.envelope.impact},
          {"impact_window", settings.envelope.impact_window},
          {"motors_killed", settings.envelope.motors_killed},
          {"hold", settings.envelope.hold}}},
        {"reports",
         {{"timeout_min", settings.reports.timeout_min},
          {"timeout_intervals", settings.reports.timeout_intervals},
          {"nominal_intervals", settings.reports.nominal_intervals},
          {"stuck_readings", settings.reports.stuck_readings},
          {"stuck_min_s", settings.reports.stuck_min_s}}},
        {"receiver",
         {{"jamming_indicator", settings.receiver.jamming_indicator},
          {"jamming_state", settings.receiver.jamming_state},
          {"noise_factor", settings.receiver.noise_factor},
          {"noise_reports", settings.receiver.noise_reports},
          {"drift_window", settings.receiver.drift_window},
          {"drift_factor", settings.receiver.drift_factor}}},
        {"mag_reference_samples", settings.mag_reference_samples},
        {"policy", std::string(hybrid::to_string(settings.imm.policy))},
        {"recognition_threshold", settings.imm.recognition_threshold},
        {"gates",
         {{"gps_position", settings.gates.gps_position},
          {"gps_velocity", settings.gates.gps_velocity},
          {"baro", settings.gates.baro},
          {"heading", settings.gates.heading},
          {"mag_strength", settings.gates.mag_strength},
          {"gps_accuracy", settings.gates.gps_accuracy},
          {"range", settings.gates.range}}},
        {"gps_delay", settings.gps_delay},
        {"range_aid",
         {{"use", settings.range_aid.use},
          {"parameters_from_log", settings.range_aid.parameters_from_log},
          {"max_height", settings.range_aid.max_height},
          {"max_tilt_deg", settings.range_aid.max_tilt_deg},
          {"reset_time", settings.range_aid.reset_time}}},
        {"model",
         {{"accel_noise", m.accel_noise},
          {"gyro_noise", m.gyro_noise},
          {"position_noise", m.position_noise},
          {"accel_bias_noise", m.accel_bias_noise},
          {"accel_bias_initial_std", m.accel_bias_initial_std},
          {"input_noise_from_log", settings.input_noise_from_log},
          {"gps_horizontal_std", m.gps_horizontal_std},
          {"gps_vertical_std", m.gps_vertical_std},
          {"gps_velocity_std", m.gps_velocity_std},
          {"baro_std", m.baro_std},
          {"baro_static_pressure_coefficient", m.baro_static_pressure_coefficient},
          {"heading_std", m.heading_std},
          {"range_noise", m.range_noise},
          {"range_scale_error", m.range_scale_error},
          {"gps_position_anomaly_variance", m.gps_position_anomaly_variance},
          {"gps_velocity_anomaly_variance", m.gps_velocity_anomaly_variance},
          {"baro_anomaly_variance", m.baro_anomaly_variance},
          {"compass_anomaly_variance", m.compass_anomaly_variance},
          {"anomaly_onset_rate", m.anomaly_onset_rate},
          {"anomaly_recovery_rate", m.anomaly_recovery_rate},
          {"anomaly_switch_rate", m.anomaly_switch_rate},
          {"initial_healthy_probability", m.initial_healthy_probability},
          {"mag_strength_std", m.mag_strength_std},
          {"mag_strength_anomaly_variance", m.mag_strength_anomaly_variance},
          {"gps_eph_nominal", m.gps_eph_nominal},
          {"gps_accuracy_log_std", m.gps_accuracy_log_std},
          {"gps_accuracy_anomaly_variance", m.gps_accuracy_anomaly_variance},
          {"report_std", m.report_std},
          {"report_anomaly_variance", m.report_anomaly_variance}}}}}};
  add_step_time(document, summary.step_time);
  return document;
}

}  // namespace copterhealth::io
