// Sensor faults for the field test bench: what a fault SPEC such as
// `gps.noise:std=7,start=30,duration=20` asks for, and the labels written beside an injected log.
// Parsing only: no files and no log topics here (io/ulog_injection.hpp applies a fault to a
// ULog). The kinds, their keys, units and defaults are in docs/field-test-bench.md.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "copterhealth/multicopter/health_status.hpp"

namespace copterhealth::fieldtest {

using multicopter::Sensor;

enum class FaultKind { noise, drift, stuck, dropout, satellites, jamming, bias, rotation, disturbance };

/// The name of a sensor in a SPEC ("gps", "baro", "mag") and of a kind ("noise", ...).
std::string_view spec_name(Sensor sensor);
std::string_view spec_name(FaultKind kind);

/// One key a fault kind takes: numeric (with its range) or one of a few words.
struct FaultKey {
  std::string_view name;
  std::string_view unit;                // "m", "m/s", "gauss", "s", "" for a count or a word
  std::optional<double> default_value;  // numeric keys; nullopt: required (or, for drift, see check)
  double lowest = 0.0, highest = 1e9;   // numeric range, inclusive
  std::span<const std::string_view> words = {};  // word keys: the allowed values, the first is the default
};

/// A parsed fault: every key of its kind with its value (defaults filled in), start and duration.
struct FaultSpec {
  std::string text;                    // as given on the command line
  Sensor sensor = Sensor::gps;
  FaultKind kind = FaultKind::noise;
  double start_s = 0.0;                // since the log's first timestamp (its header)
  std::optional<double> duration_s;    // nullopt: to the end of the log
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> words;

  double number(const std::string& key) const { return numbers.at(key); }
  const std::string& word(const std::string& key) const { return words.at(key); }
  /// The health status a detector should report during the fault (2 GPS, 3 barometer, 4 compass).
  int expected_mode() const { return static_cast<int>(multicopter::status_of(sensor)); }
};

/// The keys of a sensor's kind besides start and duration; empty when the sensor has no such kind.
std::span<const FaultKey> fault_keys(Sensor sensor, FaultKind kind);
/// "gps: noise, drift, ...; baro: ...": every sensor's kinds, for messages and --help.
std::string fault_catalogue();

/// Parses `SENSOR.KIND:key=value,...`; InputError naming the SPEC and what is wrong (unknown
/// sensor, kind or key, a value out of range, a missing required key).
FaultSpec parse_fault_spec(std::string_view text);

/// One fault as the labels file records it.
struct FaultLabel {
  FaultSpec spec;
  int expected_mode = 0;                        // the status a detector should report
  double start_boot_s = 0.0, end_boot_s = 0.0;  // ULog data timestamps [s since boot]
  double start_log_s = 0.0, end_log_s = 0.0;    // since the log's first timestamp
  std::vector<std::string> topics;              // the topics altered (name or name/instance)
  std::size_t samples = 0;                      // samples altered (dropout: removed)
};

/// What `inject` writes beside the log: the source, the seed, the faults (empty: a clean
/// negative) and the airborne intervals the scorer counts false alarms in.
struct FaultLabels {
  std::string source;   // file name of the source log
  std::string sha256;   // of the source log's bytes
  std::uint64_t seed = 0;
  double log_start_boot_s = 0.0;
  std::vector<FaultLabel> faults;
  std::vector<std::pair<double, double>> airborne_boot_s;  // [start, end); none: all of the flight
  std::string airborne_source;                            // how they were found
};

}  // namespace copterhealth::fieldtest
