// The health statuses of the multicopter (paper section 2.2.2, Assumption 2): healthy, and one
// anomaly status for each sensor. kStatusTable is the one place that lists them: the model's
// modes, every per-status array, the CSV columns mu_1..mu_S, the JSON keys and the reports'
// legends and colours are sized and named from it. Adding a status is a row here, plus its
// rows in each model's observation (the log model: imu_model.cpp).
#pragma once

#include <algorithm>
#include <array>
#include <optional>
#include <span>
#include <string_view>

#include "copterhealth/multicopter/state.hpp"

namespace copterhealth::multicopter {

/// The sensors whose anomalies the statuses describe.
enum class Sensor { gps, barometer, compass };

/// The discrete states q1..qS, numbered from 1 as in the paper (1: healthy), and the verdict
/// beyond them: out of envelope (no estimator mode; kOutOfEnvelope below).
enum class HealthStatus : int { healthy = 1, gps = 2, barometer = 3, compass = 4, out_of_envelope = 5 };

namespace detail {
inline constexpr std::array<StateIndex, 2> kGpsRows = {kPx, kPy};
inline constexpr std::array<StateIndex, 1> kBarometerRows = {kPz};
inline constexpr std::array<StateIndex, 1> kCompassRows = {kPsi};
}  // namespace detail

/// One health status.
struct StatusInfo {
  HealthStatus status;
  std::string_view name;          // JSON keys, CSV labels, scenario keys: "gps"
  std::string_view title;         // for people: "GPS anomaly"
  std::string_view colour;        // the reports' colour of the status
  std::optional<Sensor> sensor;   // the sensor at fault; none for healthy
  /// The rows of y = C x (eq. 5) the sensor produces, which C_j removes in this status
  /// (eq. 9-10): the paper model's suspect rows.
  std::span<const StateIndex> rows;
  /// The stuck-aware model gives the status a second mode, its sensor stuck
  /// (docs/stuck-sensors.md).
  bool stuck_variant;
  /// Default anomaly variance V of the suspect rows [unit^2] ([choice]: the big-noise variances
  /// of Table 5; scenario key estimator.anomaly_variance.<name>).
  double anomaly_variance;
  /// The drift-aware model gives the status a third mode, its sensor drifting (docs/drift.md),
  /// whose bias's rate may reach drift_rate [unit/s] within a second ([choice]: the fastest slow
  /// drift of interest; scenario key estimator.drift_rate.<name>).
  bool drift_variant;
  double drift_rate;
};

inline constexpr std::array<StatusInfo, 4> kStatusTable = {{
    {HealthStatus::healthy, "healthy", "healthy", "#2ca02c", std::nullopt, {}, false, 0.0, false, 0.0},
    {HealthStatus::gps, "gps", "GPS anomaly", "#9467bd", Sensor::gps, detail::kGpsRows, true, 2.2, true, 0.2},
    {HealthStatus::barometer, "baro", "barometer anomaly", "#8c564b", Sensor::barometer, detail::kBarometerRows,
     true, 2.2, true, 0.1},
    {HealthStatus::compass, "compass", "compass anomaly", "#e377c2", Sensor::compass, detail::kCompassRows, true,
     0.3, false, 0.0},
}};

/// S, the number of statuses; the sensors are the S - 1 anomaly statuses' sensors, in table order.
inline constexpr int kHealthStatusCount = static_cast<int>(kStatusTable.size());
inline constexpr int kSensorCount = kHealthStatusCount - 1;

/// A verdict beyond the statuses: the vehicle is outside the envelope the models hold in
/// (tumbling, falling freely, hitting the ground), where no sensor is to blame. It has no mode
/// and no mu column; flight.csv's mode_id carries it as S + 1.
inline constexpr StatusInfo kOutOfEnvelopeInfo = {
    HealthStatus::out_of_envelope, "envelope", "out of envelope", "#000000", std::nullopt, {}, false, 0.0, false,
    0.0};
inline constexpr int kOutOfEnvelope = static_cast<int>(kStatusTable.size()) + 1;
static_assert(static_cast<int>(HealthStatus::out_of_envelope) == kOutOfEnvelope);

/// The verdicts a mode_id can carry: 0 none, 1..S the statuses, S + 1 out of envelope.
inline constexpr int kVerdictCount = kOutOfEnvelope + 1;

/// The entry of a status (1-based, as HealthStatus).
constexpr const StatusInfo& status_info(HealthStatus status) {
  return kStatusTable[static_cast<std::size_t>(static_cast<int>(status) - 1)];
}
constexpr const StatusInfo& status_info(int status) { return kStatusTable[static_cast<std::size_t>(status - 1)]; }
/// The entry of a verdict 1..S + 1.
constexpr const StatusInfo& verdict_info(int verdict) {
  return verdict == kOutOfEnvelope ? kOutOfEnvelopeInfo : status_info(verdict);
}

/// The 0-based index of a sensor among the sensors (the order of kStatusTable).
constexpr int sensor_index(Sensor sensor) {
  int index = 0;
  for (const StatusInfo& info : kStatusTable) {
    if (info.sensor == sensor) return index;
    index += info.sensor.has_value();
  }
  return -1;
}

/// The sensors, in table order.
inline constexpr std::array<Sensor, kSensorCount> kSensors = [] {
  std::array<Sensor, kSensorCount> sensors{};
  std::size_t s = 0;
  for (const StatusInfo& info : kStatusTable)
    if (info.sensor) sensors[s++] = *info.sensor;
  return sensors;
}();

/// The status whose anomaly is an anomaly of `sensor` (GPS -> q2, barometer -> q3, compass -> q4).
constexpr HealthStatus status_of(Sensor sensor) {
  for (const StatusInfo& info : kStatusTable)
    if (info.sensor == sensor) return info.status;
  return HealthStatus::healthy;
}

/// The measurement rows a sensor produces (eq. 9-10: the rows C_j removes).
constexpr std::span<const StateIndex> rows_of(Sensor sensor) { return status_info(status_of(sensor)).rows; }

/// The most rows any sensor produces.
inline constexpr std::size_t kMaxSensorRows = [] {
  std::size_t most = 0;
  for (const StatusInfo& info : kStatusTable) most = std::max(most, info.rows.size());
  return most;
}();

/// An estimator's verdict on the health status: the probability of each status (q1..qS, in
/// table order; with the stuck branch a status's two modes count together) and the status
/// recognised (Table 2 step 3.3: 1..S, or 0 when no status reaches mu_T; a log evaluation may
/// say kOutOfEnvelope).
struct StatusEstimate {
  Vector<kHealthStatusCount> probabilities = Vector<kHealthStatusCount>::Zero();
  int recognised = 0;
};

/// The number of statuses with a stuck variant.
inline constexpr int kStuckVariantCount = [] {
  int count = 0;
  for (const StatusInfo& info : kStatusTable) count += info.stuck_variant;
  return count;
}();

/// The number of statuses with a drift variant.
inline constexpr int kDriftVariantCount = [] {
  int count = 0;
  for (const StatusInfo& info : kStatusTable) count += info.drift_variant;
  return count;
}();

}  // namespace copterhealth::multicopter
