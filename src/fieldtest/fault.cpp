#include "copterhealth/fieldtest/fault.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <set>

#include "copterhealth/core/error.hpp"

namespace copterhealth::fieldtest {
namespace {

constexpr std::array<std::string_view, 2> kVelocityWords = {"keep", "follow"};
constexpr std::array<std::string_view, 2> kAccuracyWords = {"keep", "degrade"};
constexpr std::array<std::string_view, 4> kDirectionWords = {"north", "east", "down", "up"};
constexpr std::array<std::string_view, 3> kAxisWords = {"z", "x", "y"};
constexpr double kNone = 0.0;  // placeholder for a required key's (unused) default

// Defaults and their sources: docs/field-test-bench.md.
constexpr FaultKey kGpsNoise[] = {{"std", "m", std::nullopt, 1e-3, 1e4},
                                  {"std_v", "m", -1.0, 0.0, 1e4},  // default -1: the same as std
                                  {"accuracy", "", kNone, 0, 0, kAccuracyWords}};
constexpr FaultKey kGpsDrift[] = {{"rate", "m/s", 0.0, -1e3, 1e3},
                                  {"offset", "m", 0.0, -1e5, 1e5},
                                  {"direction", "", kNone, 0, 0, kDirectionWords},
                                  {"velocity", "", kNone, 0, 0, kVelocityWords},
                                  {"accuracy", "", kNone, 0, 0, kAccuracyWords}};
constexpr FaultKey kGpsSatellites[] = {{"count", "", std::nullopt, 0, 255},
                                       {"fix", "", -1.0, 0, 8},    // -1: fix type left as logged
                                       {"accuracy", "", kNone, 0, 0, kAccuracyWords}};
constexpr FaultKey kGpsJamming[] = {{"indicator", "", 200.0, 0, 255},
                                    {"noise_factor", "", 3.0, 1, 1e3},
                                    {"state", "", 3.0, 0, 3},
                                    {"accuracy_factor", "", 3.0, 1, 1e3},
                                    {"std", "m", 0.0, 0, 1e4}};
constexpr FaultKey kBaroNoise[] = {{"std", "m", std::nullopt, 1e-3, 1e4}};
constexpr FaultKey kBaroDrift[] = {{"rate", "m/s", 0.0, -1e3, 1e3}, {"offset", "m", 0.0, -1e5, 1e5}};
constexpr FaultKey kMagNoise[] = {{"std", "gauss", std::nullopt, 1e-5, 100}};
constexpr FaultKey kMagBias[] = {{"x", "gauss", 0.0, -100, 100}, {"y", "gauss", 0.0, -100, 100},
                                 {"z", "gauss", 0.0, -100, 100}};
constexpr FaultKey kMagRotation[] = {{"deg", "deg", std::nullopt, -180, 180}};
constexpr FaultKey kMagDisturbance[] = {{"gain", "gauss", std::nullopt, -100, 100},
                                        {"axis", "", kNone, 0, 0, kAxisWords}};
constexpr std::span<const FaultKey> kNoKeys = {};

struct KindEntry {
  Sensor sensor;
  FaultKind kind;
  std::span<const FaultKey> keys;
};

constexpr KindEntry kKinds[] = {
    {Sensor::gps, FaultKind::noise, kGpsNoise},           {Sensor::gps, FaultKind::drift, kGpsDrift},
    {Sensor::gps, FaultKind::stuck, kNoKeys},             {Sensor::gps, FaultKind::dropout, kNoKeys},
    {Sensor::gps, FaultKind::satellites, kGpsSatellites}, {Sensor::gps, FaultKind::jamming, kGpsJamming},
    {Sensor::barometer, FaultKind::noise, kBaroNoise},    {Sensor::barometer, FaultKind::drift, kBaroDrift},
    {Sensor::barometer, FaultKind::stuck, kNoKeys},       {Sensor::barometer, FaultKind::dropout, kNoKeys},
    {Sensor::compass, FaultKind::noise, kMagNoise},       {Sensor::compass, FaultKind::bias, kMagBias},
    {Sensor::compass, FaultKind::rotation, kMagRotation}, {Sensor::compass, FaultKind::disturbance, kMagDisturbance},
    {Sensor::compass, FaultKind::stuck, kNoKeys},         {Sensor::compass, FaultKind::dropout, kNoKeys},
};

constexpr FaultKind kAllKinds[] = {FaultKind::noise,      FaultKind::drift,   FaultKind::stuck,
                                   FaultKind::dropout,    FaultKind::satellites, FaultKind::jamming,
                                   FaultKind::bias,       FaultKind::rotation, FaultKind::disturbance};

const KindEntry* find_kind(Sensor sensor, FaultKind kind) {
  for (const auto& entry : kKinds)
    if (entry.sensor == sensor && entry.kind == kind) return &entry;
  return nullptr;
}

std::string kinds_of(Sensor sensor) {
  std::string text;
  for (const auto& entry : kKinds)
    if (entry.sensor == sensor) text += (text.empty() ? "" : ", ") + std::string(spec_name(entry.kind));
  return text;
}

std::string keys_of(std::span<const FaultKey> keys) {
  std::string text = "start, duration";
  for (const auto& key : keys) text += ", " + std::string(key.name);
  return text;
}

std::optional<double> parse_number(std::string_view text) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value)) return std::nullopt;
  return value;
}

std::string number_text(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

}  // namespace

std::string_view spec_name(Sensor sensor) {
  switch (sensor) {
    case Sensor::gps: return "gps";
    case Sensor::barometer: return "baro";
    case Sensor::compass: return "mag";
  }
  return "?";
}

std::string_view spec_name(FaultKind kind) {
  switch (kind) {
    case FaultKind::noise: return "noise";
    case FaultKind::drift: return "drift";
    case FaultKind::stuck: return "stuck";
    case FaultKind::dropout: return "dropout";
    case FaultKind::satellites: return "satellites";
    case FaultKind::jamming: return "jamming";
    case FaultKind::bias: return "bias";
    case FaultKind::rotation: return "rotation";
    case FaultKind::disturbance: return "disturbance";
  }
  return "?";
}

std::span<const FaultKey> fault_keys(Sensor sensor, FaultKind kind) {
  const KindEntry* entry = find_kind(sensor, kind);
  return entry != nullptr ? entry->keys : kNoKeys;
}

std::string fault_catalogue() {
  std::string text;
  for (const Sensor sensor : multicopter::kSensors)
    text += (text.empty() ? "" : "; ") + std::string(spec_name(sensor)) + ": " + kinds_of(sensor);
  return text;
}

FaultSpec parse_fault_spec(std::string_view text) {
  const std::string spec_text(text);
  auto refuse = [&](const std::string& message) -> InputError {
    return InputError("", 0, "--fault", "'" + spec_text + "': " + message);
  };
  FaultSpec spec;
  spec.text = spec_text;
  const auto colon = text.find(':');
  const std::string_view head = text.substr(0, colon);
  const auto dot = head.find('.');
  if (dot == std::string_view::npos)
    throw refuse("expected SENSOR.KIND:key=value,... (sensors and kinds: " + fault_catalogue() + ")");
  const std::string_view sensor_name = head.substr(0, dot), kind_name = head.substr(dot + 1);
  const auto sensor = std::find_if(multicopter::kSensors.begin(), multicopter::kSensors.end(),
                                   [&](Sensor s) { return spec_name(s) == sensor_name; });
  if (sensor == multicopter::kSensors.end())
    throw refuse("unknown sensor '" + std::string(sensor_name) + "' (known: gps, baro, mag)");
  spec.sensor = *sensor;
  const auto kind = std::find_if(std::begin(kAllKinds), std::end(kAllKinds), [&](FaultKind k) {
    return spec_name(k) == kind_name && find_kind(spec.sensor, k) != nullptr;
  });
  if (kind == std::end(kAllKinds))
    throw refuse("unknown kind '" + std::string(kind_name) + "' for " + std::string(sensor_name) +
                 " (known: " + kinds_of(spec.sensor) + ")");
  spec.kind = *kind;
  const std::span<const FaultKey> keys = fault_keys(spec.sensor, spec.kind);

  std::set<std::string> seen;
  std::optional<double> start;
  std::string_view rest = colon == std::string_view::npos ? std::string_view() : text.substr(colon + 1);
  for (bool more = !rest.empty(); more;) {
    const auto comma = rest.find(',');
    const std::string_view pair = rest.substr(0, comma);
    more = comma != std::string_view::npos;
    if (more) rest = rest.substr(comma + 1);
    const auto equals = pair.find('=');
    if (equals == std::string_view::npos || equals == 0) throw refuse("'" + std::string(pair) + "' is not key=value");
    const std::string key(pair.substr(0, equals));
    const std::string_view value = pair.substr(equals + 1);
    if (!seen.insert(key).second) throw refuse("key '" + key + "' given twice");
    if (key == "start" || key == "duration") {
      const auto number = parse_number(value);
      if (!number || *number < 0 || (key == "duration" && *number <= 0))
        throw refuse(key + " = '" + std::string(value) + "': expected a number of seconds" +
                     (key == "duration" ? " > 0" : " >= 0"));
      (key == "start" ? start : spec.duration_s) = *number;
      continue;
    }
    const auto found = std::find_if(keys.begin(), keys.end(), [&](const FaultKey& k) { return k.name == key; });
    if (found == keys.end())
      throw refuse("unknown key '" + key + "' for " + std::string(head) + " (keys: " + keys_of(keys) + ")");
    if (!found->words.empty()) {
      if (std::find(found->words.begin(), found->words.end(), value) == found->words.end()) {
        std::string allowed;
        for (const auto word : found->words) allowed += (allowed.empty() ? "" : ", ") + std::string(word);
        throw refuse(key + " = '" + std::string(value) + "': expected one of " + allowed);
      }
      spec.words[key] = std::string(value);
      continue;
    }
    const auto number = parse_number(value);
    if (!number || *number < found->lowest || *number > found->highest)
      throw refuse(key + " = '" + std::string(value) + "': expected a number in [" + number_text(found->lowest) +
                   ", " + number_text(found->highest) + "]" +
                   (found->unit.empty() ? "" : " [" + std::string(found->unit) + "]"));
    spec.numbers[key] = *number;
  }
  if (!start) throw refuse("start is required (seconds since the log's first timestamp)");
  spec.start_s = *start;
  for (const auto& key : keys) {
    const std::string name(key.name);
    if (!key.words.empty()) {
      spec.words.try_emplace(name, key.words.front());
    } else if (!spec.numbers.contains(name)) {
      if (!key.default_value) throw refuse(name + " is required");
      spec.numbers[name] = *key.default_value;
    }
  }
  if (spec.sensor == Sensor::gps && spec.kind == FaultKind::noise && spec.numbers["std_v"] < 0)
    spec.numbers["std_v"] = spec.numbers["std"];
  if (spec.kind == FaultKind::drift && spec.numbers["rate"] == 0 && spec.numbers["offset"] == 0)
    throw refuse("a drift needs rate (m/s) or offset (m), or both");
  if (spec.kind == FaultKind::bias && spec.numbers["x"] == 0 && spec.numbers["y"] == 0 && spec.numbers["z"] == 0)
    throw refuse("a bias needs x, y or z (gauss)");
  return spec;
}

}  // namespace copterhealth::fieldtest
