#include "copterhealth/io/ulog_injection.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <set>

#include <Eigen/Geometry>
#include <openssl/evp.h>

#include "copterhealth/core/error.hpp"
#include "copterhealth/core/random.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "copterhealth/io/px4_flight.hpp"
#include "copterhealth/io/text_file.hpp"
#include "copterhealth/io/ulog.hpp"

namespace copterhealth::io {

using fieldtest::FaultKind;
using fieldtest::FaultLabel;
using fieldtest::FaultSpec;
using multicopter::Sensor;

namespace {

constexpr std::size_t kMessageHeader = 3;   // uint16_t size, uint8_t type
constexpr std::size_t kMsgIdSize = 2;       // a 'D' payload starts with its msg_id
constexpr std::size_t kAppendedOffsets = 16 + kMessageHeader + 16;  // in the 'B' message at byte 16
constexpr double kEarthRadius = 6378137.0;  // the spherical Earth of geodetic_to_ned, so the reader inverts it
constexpr double kDeg = std::numbers::pi / 180.0;

double seconds(std::uint64_t us) { return static_cast<double>(us) * 1e-6; }

/// One subscription being edited: its fields, samples and where they are in the file.
struct Topic {
  std::string topic;
  unsigned instance = 0;
  std::vector<ULogFlatField> fields;
  const std::vector<std::uint64_t>* timestamps = nullptr;
  const std::vector<std::size_t>* offsets = nullptr;

  const ULogFlatField* field(std::string_view name) const {
    const auto it = std::find_if(fields.begin(), fields.end(), [&](const ULogFlatField& f) { return f.name == name; });
    return it == fields.end() ? nullptr : &*it;
  }
  std::string label() const { return instance == 0 ? topic : topic + "/" + std::to_string(instance); }
};

/// The log's bytes, read and written field by field; messages marked removed are left out.
class LogEditor {
 public:
  LogEditor(std::span<const std::byte> source, const ULog& log) : bytes_(source.begin(), source.end()), log_(log) {}

  std::optional<Topic> topic(const std::string& name, unsigned instance) const {
    const ULogSubscription* s = log_.subscription(name, instance);
    if (s == nullptr || !s->problem.empty() || s->samples == 0) return std::nullopt;
    return Topic{name, instance, log_.flattened_fields(name, instance), log_.timestamps(name, instance),
                 log_.message_offsets(name, instance)};
  }

  /// The byte offset of a field of sample `i`, checked against the message's length.
  std::size_t at(const Topic& t, std::size_t i, const ULogFlatField& f) const {
    const std::size_t message = (*t.offsets)[i];
    const std::size_t payload = std::size_t(std::to_integer<unsigned>(bytes_[message])) |
                                std::size_t(std::to_integer<unsigned>(bytes_[message + 1])) << 8;
    const std::size_t offset = message + kMessageHeader + kMsgIdSize + f.offset;
    if (f.offset + ulog_type_size(f.type) > payload - kMsgIdSize)
      throw InputError(log_.source_name(), 0, t.topic, "byte " + std::to_string(message) + ": sample shorter than field " + f.name);
    return offset;
  }

  double get(const Topic& t, std::size_t i, const ULogFlatField& f) const {
    const std::byte* p = bytes_.data() + at(t, i, f);
    switch (f.type) {
      case ULogType::Int8: return load<std::int8_t>(p);
      case ULogType::UInt8: case ULogType::Bool: case ULogType::Char: return load<std::uint8_t>(p);
      case ULogType::Int16: return load<std::int16_t>(p);
      case ULogType::UInt16: return load<std::uint16_t>(p);
      case ULogType::Int32: return load<std::int32_t>(p);
      case ULogType::UInt32: return load<std::uint32_t>(p);
      case ULogType::Int64: return static_cast<double>(load<std::int64_t>(p));
      case ULogType::UInt64: return static_cast<double>(load<std::uint64_t>(p));
      case ULogType::Float: return load<float>(p);
      case ULogType::Double: return load<double>(p);
      case ULogType::Nested: break;
    }
    return std::numeric_limits<double>::quiet_NaN();
  }

  /// Writes `value` in the field's own type: integers rounded and clamped to the type's range.
  void set(const Topic& t, std::size_t i, const ULogFlatField& f, double value) {
    std::byte* p = bytes_.data() + at(t, i, f);
    switch (f.type) {
      case ULogType::Int8: store<std::int8_t>(p, value); break;
      case ULogType::UInt8: case ULogType::Bool: case ULogType::Char: store<std::uint8_t>(p, value); break;
      case ULogType::Int16: store<std::int16_t>(p, value); break;
      case ULogType::UInt16: store<std::uint16_t>(p, value); break;
      case ULogType::Int32: store<std::int32_t>(p, value); break;
      case ULogType::UInt32: store<std::uint32_t>(p, value); break;
      case ULogType::Int64: store<std::int64_t>(p, value); break;
      case ULogType::UInt64: store<std::uint64_t>(p, value); break;
      case ULogType::Float: store<float>(p, value); break;
      case ULogType::Double: store<double>(p, value); break;
      case ULogType::Nested: break;
    }
  }

  /// Sample `i` takes every field of sample `from` except its timestamps.
  void copy_sample(const Topic& t, std::size_t from, std::size_t i) {
    for (const auto& f : t.fields)
      if (f.name != "timestamp" && f.name != "timestamp_sample")
        std::memcpy(bytes_.data() + at(t, i, f), bytes_.data() + at(t, from, f), ulog_type_size(f.type));
  }

  void remove(const Topic& t, std::size_t i) { removed_.insert((*t.offsets)[i]); }

  /// The edited file: removed messages left out, appended-data offsets moved to match.
  std::vector<std::byte> finish() && {
    if (removed_.empty()) return std::move(bytes_);
    std::vector<std::pair<std::size_t, std::size_t>> cuts;  // [begin, end) of each removed message
    for (const std::size_t offset : removed_) {
      const std::size_t size = std::to_integer<std::size_t>(bytes_[offset]) | std::to_integer<std::size_t>(bytes_[offset + 1]) << 8;
      cuts.emplace_back(offset, offset + kMessageHeader + size);
    }
    auto removed_before = [&](std::uint64_t offset) {
      std::uint64_t total = 0;
      for (const auto& [begin, end] : cuts)
        if (end <= offset) total += end - begin;
      return total;
    };
    if (const auto& flags = log_.flag_bits()) {
      for (std::size_t i = 0; i < 3; ++i) {
        const std::uint64_t offset = flags->appended_offsets[i];
        if (offset == 0) continue;
        const std::uint64_t moved = offset - removed_before(offset);
        for (std::size_t b = 0; b < 8; ++b)
          bytes_[kAppendedOffsets + 8 * i + b] = std::byte((moved >> (8 * b)) & 0xFF);
      }
    }
    std::vector<std::byte> out;
    out.reserve(bytes_.size());
    std::size_t position = 0;
    for (const auto& [begin, end] : cuts) {
      out.insert(out.end(), bytes_.begin() + std::ptrdiff_t(position), bytes_.begin() + std::ptrdiff_t(begin));
      position = end;
    }
    out.insert(out.end(), bytes_.begin() + std::ptrdiff_t(position), bytes_.end());
    return out;
  }

 private:
  template <class T>
  static T load(const std::byte* p) {
    T v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  template <class T>
  static void store(std::byte* p, double value) {
    T v;
    if constexpr (std::is_floating_point_v<T>) {
      v = static_cast<T>(value);
    } else {
      const double lowest = static_cast<double>(std::numeric_limits<T>::lowest());
      const double highest = static_cast<double>(std::numeric_limits<T>::max());
      v = static_cast<T>(std::clamp(std::nearbyint(value), lowest, highest));
    }
    std::memcpy(p, &v, sizeof v);
  }

  std::vector<std::byte> bytes_;
  const ULog& log_;
  std::set<std::size_t> removed_;
};

/// A sample's value of a field at or before time `t` of another topic, or nullopt.
std::optional<std::size_t> sample_at_or_before(const Topic& t, std::uint64_t time) {
  const auto& stamps = *t.timestamps;
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < stamps.size(); ++i)
    if (stamps[i] <= time && (!best || stamps[i] >= stamps[*best])) best = i;
  return best;
}

/// The topics a sensor's fault alters: the vehicle topic the estimators read and the raw sensor
/// topic of the same device (matched by device id, else instance 0).
struct SensorTopics {
  const char* vehicle;
  const char* vehicle_device;  // its device-id field
  const char* raw;
};

SensorTopics sensor_topics(Sensor sensor) {
  switch (sensor) {
    case Sensor::gps: return {"vehicle_gps_position", "device_id", "sensor_gps"};
    case Sensor::barometer: return {"vehicle_air_data", "baro_device_id", "sensor_baro"};
    case Sensor::compass: return {"vehicle_magnetometer", "device_id", "sensor_mag"};
  }
  return {"", "", ""};
}

std::vector<Topic> topics_for(const LogEditor& editor, Sensor sensor, bool raw_too) {
  const SensorTopics names = sensor_topics(sensor);
  std::vector<Topic> topics;
  const auto vehicle = editor.topic(names.vehicle, 0);
  if (vehicle) topics.push_back(*vehicle);
  if (!raw_too && vehicle) return topics;
  std::optional<double> device;
  if (vehicle)
    if (const auto* f = vehicle->field(names.vehicle_device)) device = editor.get(*vehicle, 0, *f);
  std::optional<Topic> raw;
  for (unsigned instance = 0; instance < 8 && device; ++instance)
    if (auto candidate = editor.topic(names.raw, instance))
      if (const auto* f = candidate->field("device_id"); f && editor.get(*candidate, 0, *f) == *device) {
        raw = candidate;
        break;
      }
  if (!raw) raw = editor.topic(names.raw, 0);
  if (raw) topics.push_back(*raw);
  return topics;
}

/// Random numbers for one reading: the same fix, pressure or field sample gets the same draw in
/// every topic that carries it (keyed by its UTC time or sample time), whatever the rates.
class ReadingNoise {
 public:
  ReadingNoise(std::uint64_t seed, const char* key_field) : seed_(seed), key_field_(key_field) {}
  Random for_sample(const LogEditor& editor, const Topic& t, std::size_t i) const {
    std::uint64_t key = (*t.timestamps)[i];
    for (const char* name : {key_field_, "timestamp_sample"})
      if (const auto* f = t.field(name); f && editor.get(t, i, *f) > 0) {
        key = static_cast<std::uint64_t>(editor.get(t, i, *f));
        break;
      }
    return Random(Random::derive_seed(seed_, key));
  }

 private:
  std::uint64_t seed_;
  const char* key_field_;
};

// ---- the ISA relation between pressure and altitude (the reader's pressure_altitude) -----------
double isa_pressure(double altitude_m) { return 101325.0 * std::pow(1.0 - altitude_m / 44330.77, 1.0 / 0.190263); }

/// A pressure field moved by `dh` metres of altitude, in the field's units (Pa, or hPa below 2000).
double shifted_pressure(double pressure, double dh) {
  const double scale = pressure < 2000.0 ? 100.0 : 1.0;
  return isa_pressure(pressure_altitude(pressure * scale) + dh) / scale;
}

/// Fault state shared by the functions below.
struct Injection {
  LogEditor& editor;
  const FaultSpec& spec;
  std::uint64_t start_us, end_us;
  std::uint64_t seed;

  bool in_window(const Topic& t, std::size_t i) const {
    const std::uint64_t time = (*t.timestamps)[i];
    return time >= start_us && time < end_us;
  }
  double since_start(const Topic& t, std::size_t i) const { return seconds((*t.timestamps)[i] - start_us); }
};

/// Moves a GPS fix by `d` metres north, east, down: latitude, longitude and both altitudes.
void move_fix(Injection& in, const Topic& t, std::size_t i, const Vector3& d) {
  auto& e = in.editor;
  const bool degrees = t.field("latitude_deg") != nullptr;
  const auto* lat = t.field(degrees ? "latitude_deg" : "lat");
  const auto* lon = t.field(degrees ? "longitude_deg" : "lon");
  const double angle_scale = degrees ? 1.0 : 1e7;
  if (lat && lon) {
    const double lat_deg = e.get(t, i, *lat) / angle_scale;
    e.set(t, i, *lat, (lat_deg + d[0] / kEarthRadius / kDeg) * angle_scale);
    e.set(t, i, *lon, e.get(t, i, *lon) + d[1] / (kEarthRadius * std::cos(lat_deg * kDeg)) / kDeg * angle_scale);
  }
  for (const char* name : {"alt", "alt_ellipsoid"})
    if (const auto* f = t.field(name)) e.set(t, i, *f, e.get(t, i, *f) - d[2] * 1e3);
  for (const char* name : {"altitude_msl_m", "altitude_ellipsoid_m"})
    if (const auto* f = t.field(name)) e.set(t, i, *f, e.get(t, i, *f) - d[2]);
}

void scale_fields(Injection& in, const Topic& t, std::size_t i, std::initializer_list<const char*> names, double factor) {
  for (const char* name : names)
    if (const auto* f = t.field(name)) in.editor.set(t, i, *f, in.editor.get(t, i, *f) * factor);
}

/// accuracy=degrade: eph and epv grow as a receiver that knows its error would report them.
void degrade_accuracy(Injection& in, const Topic& t, std::size_t i, double horizontal, double vertical) {
  if (in.spec.words.at("accuracy") != "degrade") return;
  for (const auto& [name, extra] : {std::pair{"eph", horizontal}, std::pair{"epv", vertical}})
    if (const auto* f = t.field(name)) in.editor.set(t, i, *f, std::hypot(in.editor.get(t, i, *f), extra));
}

Vector3 direction_of(const std::string& word) {
  if (word == "east") return {0, 1, 0};
  if (word == "down") return {0, 0, 1};
  if (word == "up") return {0, 0, -1};
  return {1, 0, 0};
}

std::size_t inject_gps(Injection& in, const std::vector<Topic>& topics) {
  const ReadingNoise noise(in.seed, "time_utc_usec");
  std::size_t altered = 0;
  for (const Topic& t : topics) {
    for (std::size_t i = 0; i < t.timestamps->size(); ++i) {
      if (!in.in_window(t, i)) continue;
      ++altered;
      switch (in.spec.kind) {
        case FaultKind::noise: {
          Random random = noise.for_sample(in.editor, t, i);
          const double h = in.spec.number("std"), v = in.spec.number("std_v");
          const double n = h * random.normal(), east = h * random.normal(), down = v * random.normal();
          move_fix(in, t, i, {n, east, down});
          degrade_accuracy(in, t, i, h, v);
          break;
        }
        case FaultKind::drift: {
          const Vector3 unit = direction_of(in.spec.word("direction"));
          const Vector3 d = (in.spec.number("offset") + in.spec.number("rate") * in.since_start(t, i)) * unit;
          move_fix(in, t, i, d);
          if (in.spec.word("velocity") == "follow") {
            const Vector3 rate = in.spec.number("rate") * unit;
            const auto* vn = t.field("vel_n_m_s");
            const auto* ve = t.field("vel_e_m_s");
            const auto* vd = t.field("vel_d_m_s");
            if (vn && ve && vd) {
              const double n = in.editor.get(t, i, *vn) + rate[0], east = in.editor.get(t, i, *ve) + rate[1];
              in.editor.set(t, i, *vn, n);
              in.editor.set(t, i, *ve, east);
              in.editor.set(t, i, *vd, in.editor.get(t, i, *vd) + rate[2]);
              if (const auto* speed = t.field("vel_m_s")) in.editor.set(t, i, *speed, std::hypot(n, east));
              if (const auto* cog = t.field("cog_rad")) in.editor.set(t, i, *cog, std::atan2(east, n));
            }
          }
          degrade_accuracy(in, t, i, std::hypot(d[0], d[1]), std::abs(d[2]));
          break;
        }
        case FaultKind::satellites: {
          const auto* used = t.field("satellites_used");
          if (used == nullptr) break;
          const double before = in.editor.get(t, i, *used), count = in.spec.number("count");
          in.editor.set(t, i, *used, count);
          if (const double fix = in.spec.number("fix"); fix >= 0)
            if (const auto* f = t.field("fix_type")) in.editor.set(t, i, *f, fix);
          if (in.spec.word("accuracy") == "degrade" && before > count)
            scale_fields(in, t, i, {"eph", "epv", "hdop", "vdop", "s_variance_m_s"},
                         std::sqrt(before / std::max(count, 1.0)));
          break;
        }
        case FaultKind::jamming: {
          if (const auto* f = t.field("jamming_indicator")) in.editor.set(t, i, *f, in.spec.number("indicator"));
          if (const auto* f = t.field("jamming_state")) in.editor.set(t, i, *f, in.spec.number("state"));
          scale_fields(in, t, i, {"noise_per_ms"}, in.spec.number("noise_factor"));
          scale_fields(in, t, i, {"eph", "epv", "s_variance_m_s"}, in.spec.number("accuracy_factor"));
          if (const double s = in.spec.number("std"); s > 0) {
            Random random = noise.for_sample(in.editor, t, i);
            const double n = s * random.normal(), east = s * random.normal(), down = s * random.normal();
            move_fix(in, t, i, {n, east, down});
          }
          break;
        }
        default: break;
      }
    }
  }
  return altered;
}

std::size_t inject_baro(Injection& in, const std::vector<Topic>& topics) {
  const ReadingNoise noise(in.seed, "timestamp_sample");
  std::size_t altered = 0;
  for (const Topic& t : topics) {
    for (std::size_t i = 0; i < t.timestamps->size(); ++i) {
      if (!in.in_window(t, i)) continue;
      ++altered;
      const double dh = in.spec.kind == FaultKind::noise
                            ? in.spec.number("std") * noise.for_sample(in.editor, t, i).normal()
                            : in.spec.number("offset") + in.spec.number("rate") * in.since_start(t, i);
      if (const auto* f = t.field("baro_alt_meter")) in.editor.set(t, i, *f, in.editor.get(t, i, *f) + dh);
      for (const char* name : {"baro_pressure_pa", "pressure"})
        if (const auto* f = t.field(name)) in.editor.set(t, i, *f, shifted_pressure(in.editor.get(t, i, *f), dh));
    }
  }
  return altered;
}

/// The field components of a magnetometer topic: vehicle_magnetometer's or sensor_mag's.
std::array<const ULogFlatField*, 3> field_components(const Topic& t) {
  if (t.field("magnetometer_ga[0]"))
    return {t.field("magnetometer_ga[0]"), t.field("magnetometer_ga[1]"), t.field("magnetometer_ga[2]")};
  return {t.field("x"), t.field("y"), t.field("z")};
}

/// Throttle in [0, 1] over time: |vehicle_thrust_setpoint.xyz[2]|, else actuator_controls_0.control[3],
/// else |vehicle_attitude_setpoint.thrust_body[2]| (older logs), the first of them that has samples.
std::function<double(std::uint64_t)> throttle_of(const LogEditor& editor, const FaultSpec& spec) {
  for (const auto& [name, field] : {std::pair{"vehicle_thrust_setpoint", "xyz[2]"}, std::pair{"actuator_controls_0", "control[3]"},
                                    std::pair{"vehicle_attitude_setpoint", "thrust_body[2]"}}) {
    auto topic = editor.topic(name, 0);
    if (!topic || !topic->field(field)) continue;
    return [&editor, t = *topic, f = *topic->field(field)](std::uint64_t time) {
      const auto i = sample_at_or_before(t, time);
      return i ? std::clamp(std::abs(editor.get(t, *i, f)), 0.0, 1.0) : 0.0;
    };
  }
  throw InputError("", 0, "--fault", "'" + spec.text + "': a disturbance needs the throttle (vehicle_thrust_setpoint, "
                                     "actuator_controls_0 or vehicle_attitude_setpoint), which this log does not have");
}

std::size_t inject_mag(Injection& in, const std::vector<Topic>& topics) {
  const ReadingNoise noise(in.seed, "timestamp_sample");
  std::optional<Topic> attitude;
  std::function<double(std::uint64_t)> throttle;
  if (in.spec.kind == FaultKind::rotation) {
    attitude = in.editor.topic("vehicle_attitude", 0);
    if (!attitude || !attitude->field("q[3]"))
      throw InputError("", 0, "--fault", "'" + in.spec.text + "': a rotation needs vehicle_attitude, which this log does not have");
  }
  if (in.spec.kind == FaultKind::disturbance) throttle = throttle_of(in.editor, in.spec);
  std::size_t altered = 0;
  for (const Topic& t : topics) {
    const auto axes = field_components(t);
    if (!axes[0] || !axes[1] || !axes[2]) continue;
    for (std::size_t i = 0; i < t.timestamps->size(); ++i) {
      if (!in.in_window(t, i)) continue;
      ++altered;
      Vector3 m(in.editor.get(t, i, *axes[0]), in.editor.get(t, i, *axes[1]), in.editor.get(t, i, *axes[2]));
      switch (in.spec.kind) {
        case FaultKind::noise: {
          Random random = noise.for_sample(in.editor, t, i);
          for (int k = 0; k < 3; ++k) m[k] += in.spec.number("std") * random.normal();
          break;
        }
        case FaultKind::bias: m += Vector3(in.spec.number("x"), in.spec.number("y"), in.spec.number("z")); break;
        case FaultKind::rotation: {
          // The body field of a vehicle yawed by `deg` more: C_bn Rz(-deg) C_nb m.
          const auto a = sample_at_or_before(*attitude, (*t.timestamps)[i]).value_or(0);
          const Eigen::Quaterniond orientation(in.editor.get(*attitude, a, *attitude->field("q[0]")),
                                               in.editor.get(*attitude, a, *attitude->field("q[1]")),
                                               in.editor.get(*attitude, a, *attitude->field("q[2]")),
                                               in.editor.get(*attitude, a, *attitude->field("q[3]")));
          const Eigen::Matrix3d body_to_ned = orientation.normalized().toRotationMatrix();
          const Eigen::Matrix3d yaw = Eigen::AngleAxisd(-in.spec.number("deg") * kDeg, Vector3::UnitZ()).toRotationMatrix();
          m = body_to_ned.transpose() * yaw * body_to_ned * m;
          break;
        }
        case FaultKind::disturbance: {
          const std::string& axis = in.spec.word("axis");
          Vector3 unit = Vector3::Zero();
          unit[axis == "x" ? 0 : axis == "y" ? 1 : 2] = 1.0;
          m += in.spec.number("gain") * throttle((*t.timestamps)[i]) * unit;
          break;
        }
        default: break;
      }
      for (int k = 0; k < 3; ++k) in.editor.set(t, i, *axes[k], m[k]);
    }
  }
  return altered;
}

/// The intervals with vehicle_land_detected.landed == 0, or the whole log without that topic.
void find_airborne(const LogEditor& editor, const ULog& log, fieldtest::FaultLabels& labels) {
  const double end = seconds(log.last_timestamp_us());
  const auto land = editor.topic("vehicle_land_detected", 0);
  const ULogFlatField* landed = land ? land->field("landed") : nullptr;
  if (!landed) {
    labels.airborne_boot_s = {{seconds(log.start_timestamp_us()), end}};
    labels.airborne_source = "the whole log (no vehicle_land_detected.landed)";
    return;
  }
  labels.airborne_source = "vehicle_land_detected.landed == 0";
  double since = std::nan("");  // the start of the airborne interval open now, if any
  for (std::size_t i = 0; i < land->timestamps->size(); ++i) {
    const double t = seconds((*land->timestamps)[i]);
    const bool airborne = editor.get(*land, i, *landed) == 0.0;
    if (airborne && std::isnan(since)) since = t;
    if (!airborne && !std::isnan(since)) {
      labels.airborne_boot_s.emplace_back(since, t);
      since = std::nan("");
    }
  }
  if (!std::isnan(since)) labels.airborne_boot_s.emplace_back(since, end);
}

}  // namespace

std::string sha256_hex(std::span<const std::byte> bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256 failed (OpenSSL)");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

InjectedLog inject_faults(std::span<const std::byte> source, const std::string& source_name,
                          const std::vector<FaultSpec>& faults, std::uint64_t seed) {
  const ULog log = ULog::parse(source, source_name);
  LogEditor editor(source, log);
  InjectedLog result;
  auto& labels = result.labels;
  labels.source = std::filesystem::path(source_name).filename().string();
  labels.sha256 = sha256_hex(source);
  labels.seed = seed;
  labels.log_start_boot_s = seconds(log.start_timestamp_us());
  find_airborne(editor, log, labels);
  const std::uint64_t log_start = log.start_timestamp_us(), log_end = log.last_timestamp_us();
  const double log_length = seconds(log_end - std::min(log_end, log_start));

  std::vector<std::pair<Topic, std::size_t>> dropouts;  // applied last: removal moves no other edit
  for (std::size_t index = 0; index < faults.size(); ++index) {
    const FaultSpec& spec = faults[index];
    auto refuse = [&](const std::string& message) {
      return InputError(source_name, 0, "--fault", "'" + spec.text + "': " + message);
    };
    const double end_s = spec.duration_s ? spec.start_s + *spec.duration_s : log_length;
    if (spec.start_s >= log_length || end_s > log_length + 1e-6) {
      char text[160];
      std::snprintf(text, sizeof text, "window %.3f .. %.3f s is outside the log (0 .. %.3f s since its first timestamp)",
                    spec.start_s, end_s, log_length);
      throw refuse(text);
    }
    const bool raw_too = spec.sensor != Sensor::compass || spec.kind == FaultKind::noise ||
                         spec.kind == FaultKind::stuck || spec.kind == FaultKind::dropout;
    const std::vector<Topic> topics = topics_for(editor, spec.sensor, raw_too);
    const SensorTopics names = sensor_topics(spec.sensor);
    if (topics.empty())
      throw refuse(std::string("this log has no ") + names.vehicle + " or " + names.raw + " samples");
    if (spec.kind == FaultKind::satellites && !topics.front().field("satellites_used"))
      throw refuse(topics.front().topic + " has no satellites_used field");

    Injection in{editor, spec, log_start + static_cast<std::uint64_t>(std::llround(spec.start_s * 1e6)),
                 log_start + static_cast<std::uint64_t>(std::llround(end_s * 1e6)), Random::derive_seed(seed, index)};
    if (end_s >= log_length) in.end_us = log_end + 1;  // to the end: the last sample included
    const auto& first = topics.front();
    if (std::none_of(first.timestamps->begin(), first.timestamps->end(),
                     [&](std::uint64_t t) { return t >= in.start_us && t < in.end_us; }))
      throw refuse("no " + first.topic + " sample in the window");

    FaultLabel label;
    label.spec = spec;
    label.expected_mode = spec.expected_mode();
    label.start_log_s = spec.start_s;
    label.end_log_s = end_s;
    label.start_boot_s = seconds(in.start_us);
    label.end_boot_s = seconds(log_start) + end_s;
    for (const auto& t : topics) label.topics.push_back(t.label());

    switch (spec.kind) {
      case FaultKind::stuck:
        for (const Topic& t : topics) {
          std::optional<std::size_t> last;
          for (std::size_t i = 0; i < t.timestamps->size(); ++i) {
            if ((*t.timestamps)[i] < in.start_us) last = i;
            if (!in.in_window(t, i)) continue;
            if (!last) throw refuse("no " + t.topic + " sample before the window to hold");
            editor.copy_sample(t, *last, i);
            ++label.samples;
          }
        }
        break;
      case FaultKind::dropout:
        for (const Topic& t : topics)
          for (std::size_t i = 0; i < t.timestamps->size(); ++i)
            if (in.in_window(t, i)) {
              dropouts.emplace_back(t, i);
              ++label.samples;
            }
        break;
      default:
        label.samples = spec.sensor == Sensor::gps         ? inject_gps(in, topics)
                        : spec.sensor == Sensor::barometer ? inject_baro(in, topics)
                                                           : inject_mag(in, topics);
    }
    labels.faults.push_back(std::move(label));
  }
  for (const auto& [t, i] : dropouts) editor.remove(t, i);
  result.bytes = std::move(editor).finish();
  return result;
}

std::string labels_path_for(const std::string& out) {
  std::filesystem::path path(out);
  if (path.extension() == ".ulg") path.replace_extension();
  return path.string() + ".labels.json";
}

fieldtest::FaultLabels write_injected_log(const std::string& input, const std::vector<FaultSpec>& faults,
                                          std::uint64_t seed, const std::string& out) {
  const std::string contents = read_text_file(input);
  InjectedLog injected = inject_faults(std::as_bytes(std::span(contents.data(), contents.size())), input, faults, seed);
  const auto directory = std::filesystem::path(out).parent_path();
  std::optional<CreatedDirectoryGuard> created;
  if (!directory.empty()) created.emplace(directory);
  AtomicOutputFile log_file(out);
  AtomicOutputFile labels_file(labels_path_for(out));
  log_file.stream().write(reinterpret_cast<const char*>(injected.bytes.data()), std::streamsize(injected.bytes.size()));
  labels_file.stream() << labels_json(injected.labels).dump(2) << '\n';
  labels_file.commit();
  log_file.commit();
  if (created) created->keep();
  return injected.labels;
}

}  // namespace copterhealth::io
