// The field test bench's injector: a copy of a real PX4 ULog with sensor faults written into
// the logged samples, and the labels that say what was done where. Everything a fault does not
// touch stays byte for byte as it was; an altered sample keeps its size and format; a dropout
// removes whole 'D' messages (and moves the appended-data offsets of the flag bits with them).
// What each kind does to which topic and field: docs/field-test-bench.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "copterhealth/fieldtest/fault.hpp"

namespace copterhealth::io {

struct InjectedLog {
  std::vector<std::byte> bytes;  // the new ULog
  fieldtest::FaultLabels labels;
};

/// Applies `faults` in order to the ULog held in `source` (named `source_name` in errors and in
/// the labels). Deterministic for a given seed. InputError naming the SPEC when a fault cannot be
/// applied: a window outside the log, no topic for the sensor, no sample in the window, a
/// stuck fault with no sample before it, a rotation without attitude, a disturbance without
/// throttle.
InjectedLog inject_faults(std::span<const std::byte> source, const std::string& source_name,
                          const std::vector<fieldtest::FaultSpec>& faults, std::uint64_t seed);

/// The labels file written beside `out`: OUT.labels.json for OUT.ulg (or OUT + ".labels.json").
std::string labels_path_for(const std::string& out);

/// Reads `input`, injects, and writes `out` and its labels file; neither appears unless both are
/// complete. Returns the labels.
fieldtest::FaultLabels write_injected_log(const std::string& input, const std::vector<fieldtest::FaultSpec>& faults,
                                          std::uint64_t seed, const std::string& out);

/// The lowercase hex SHA-256 of `bytes` (OpenSSL).
std::string sha256_hex(std::span<const std::byte> bytes);

}  // namespace copterhealth::io
