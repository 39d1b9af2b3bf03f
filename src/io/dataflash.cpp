#include "copterhealth/io/dataflash.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {

std::size_t dataflash_field_size(char format) {
  switch (format) {
    case 'b': case 'B': case 'M': return 1;
    case 'h': case 'H': case 'c': case 'C': return 2;
    case 'i': case 'I': case 'e': case 'E': case 'L': case 'f': case 'n': return 4;
    case 'd': case 'q': case 'Q': return 8;
    case 'N': return 16;
    case 'Z': case 'a': return 64;
    default: return 0;
  }
}

namespace {

constexpr std::uint8_t kHead1 = 0xA3, kHead2 = 0x95, kFmtType = 128;
constexpr std::size_t kFmtLength = 89;

template <class T>
T load(const std::byte* p) {
  T value;
  std::memcpy(&value, p, sizeof(T));
  return value;
}

std::string text(const std::byte* p, std::size_t n) {
  std::string s(reinterpret_cast<const char*>(p), n);
  return s.substr(0, s.find('\0'));
}

/// One field as a double: NaN for text and arrays.
double value_of(char format, const std::byte* p) {
  switch (format) {
    case 'b': return load<std::int8_t>(p);
    case 'B': case 'M': return load<std::uint8_t>(p);
    case 'h': return load<std::int16_t>(p);
    case 'H': return load<std::uint16_t>(p);
    case 'i': return load<std::int32_t>(p);
    case 'I': return load<std::uint32_t>(p);
    case 'f': return load<float>(p);
    case 'd': return load<double>(p);
    case 'q': return static_cast<double>(load<std::int64_t>(p));
    case 'Q': return static_cast<double>(load<std::uint64_t>(p));
    case 'c': return load<std::int16_t>(p) / 100.0;
    case 'C': return load<std::uint16_t>(p) / 100.0;
    case 'e': return load<std::int32_t>(p) / 100.0;
    case 'E': return load<std::uint32_t>(p) / 100.0;
    case 'L': return load<std::int32_t>(p) * 1e-7;
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

std::vector<std::string> split_columns(const std::string& columns) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= columns.size()) {
    const auto comma = columns.find(',', start);
    out.push_back(columns.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

DataFlashLog DataFlashLog::read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse(std::as_bytes(std::span(bytes.data(), bytes.size())), path);
}

DataFlashLog DataFlashLog::parse(std::span<const std::byte> bytes, std::string source_name) {
  DataFlashLog log;
  log.source_name_ = std::move(source_name);
  // The layout each type id frames its messages with, and whether they are stored (false for a
  // layout that conflicts with the one its name already has).
  std::map<std::uint8_t, std::pair<DataFlashFormat, bool>> by_type;
  std::size_t i = 0;
  const std::size_t n = bytes.size();
  while (i + 3 <= n) {
    if (static_cast<std::uint8_t>(bytes[i]) != kHead1 || static_cast<std::uint8_t>(bytes[i + 1]) != kHead2) {
      ++log.skipped_bytes_;
      ++i;
      continue;
    }
    const auto type = static_cast<std::uint8_t>(bytes[i + 2]);
    if (type == kFmtType) {
      if (i + kFmtLength > n) break;  // cut at the end
      const std::byte* p = bytes.data() + i + 3;
      DataFlashFormat format;
      format.type = static_cast<std::uint8_t>(p[0]);
      format.length = static_cast<std::uint8_t>(p[1]);
      format.name = text(p + 2, 4);
      format.format = text(p + 6, 16);
      format.columns = split_columns(text(p + 22, 64));
      std::size_t payload = 0;
      bool known = true;
      for (char c : format.format) {
        known &= dataflash_field_size(c) != 0;
        payload += dataflash_field_size(c);
      }
      // A format is used only when its characters are known and add up to its length.
      // A name keeps the layout of its first FMT: the rows of a name all have its one layout,
      // which column() indexes. A later FMT that gives the name another layout (format
      // characters or columns) still frames its type's messages, which are then not stored.
      if (known && payload + 3 == format.length && !format.name.empty()) {
        const auto existing = log.formats_.find(format.name);
        const bool stored = existing == log.formats_.end() ||
                            (existing->second.format == format.format && existing->second.columns == format.columns);
        if (existing == log.formats_.end()) log.formats_[format.name] = format;
        by_type[format.type] = {std::move(format), stored};
      }
      i += kFmtLength;
      continue;
    }
    const auto it = by_type.find(type);
    if (it == by_type.end()) {
      ++log.skipped_bytes_;
      ++i;
      continue;
    }
    const auto& [format, stored] = it->second;
    if (i + format.length > n) break;  // cut at the end: dropped
    if (!stored) {
      i += format.length;
      continue;
    }
    const std::byte* p = bytes.data() + i + 3;
    std::vector<double> row;
    row.reserve(format.format.size());
    for (char c : format.format) {
      row.push_back(value_of(c, p));
      p += dataflash_field_size(c);
    }
    if (format.name == "PARM" && format.format == "Nf")
      log.parameters_[text(bytes.data() + i + 3, 16)] = row[1];
    log.rows_[format.name].push_back(std::move(row));
    i += format.length;
  }
  if (log.formats_.empty()) throw InputError(log.source_name_, 0, "", "no DataFlash FMT message: not an ArduPilot .bin log");
  return log;
}

std::size_t DataFlashLog::count(const std::string& name) const {
  const auto it = rows_.find(name);
  return it == rows_.end() ? 0 : it->second.size();
}

std::optional<std::vector<double>> DataFlashLog::column(const std::string& name, const std::string& column) const {
  const auto format = formats_.find(name);
  if (format == formats_.end()) return std::nullopt;
  std::size_t index = 0;
  while (index < format->second.columns.size() && format->second.columns[index] != column) ++index;
  if (index >= format->second.columns.size() || index >= format->second.format.size()) return std::nullopt;
  const char c = format->second.format[index];
  if (c == 'n' || c == 'N' || c == 'Z' || c == 'a') return std::nullopt;
  std::vector<double> values;
  const auto rows = rows_.find(name);
  if (rows != rows_.end())
    for (const auto& row : rows->second) values.push_back(row[index]);
  return values;
}

}  // namespace copterhealth::io

#include <numbers>

#include "copterhealth/io/px4_flight.hpp"

namespace copterhealth::io {

using multicopter::RecordedFlight;

bool has_dataflash_magic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[3] = {};
  in.read(reinterpret_cast<char*>(head), 3);
  return in.gcount() == 3 && head[0] == kHead1 && head[1] == kHead2 && head[2] == kFmtType;
}

RecordedFlight read_dataflash_flight(const DataFlashLog& log, const std::string& compass) {
  RecordedFlight flight;
  flight.name = log.source_name();
  constexpr double kDeg = std::numbers::pi / 180.0;
  auto columns = [&](const std::string& name, const std::vector<std::string>& fields) {
    std::optional<std::vector<std::vector<double>>> out(std::in_place);
    for (const auto& f : fields) {
      auto c = log.column(name, f);
      if (!c || c->empty()) return std::optional<std::vector<std::vector<double>>>();
      out->push_back(std::move(*c));
    }
    return out;
  };
  std::vector<std::string> missing;
  if (auto imu = columns("IMU", {"TimeMS", "GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ"})) {
    const auto& c = *imu;
    for (std::size_t i = 0; i < c[0].size(); ++i)
      flight.imu.push_back({c[0][i] * 1e-3, Vector3(c[4][i], c[5][i], c[6][i]), Vector3(c[1][i], c[2][i], c[3][i])});
    flight.notes.push_back("IMU: IMU (first instance)");
  } else {
    missing.push_back("IMU");
  }
  if (auto gps = columns("GPS", {"Status", "T", "Lat", "Lng", "Alt", "Spd", "GCrs", "VZ"})) {
    const auto& c = *gps;
    std::optional<Vector3> origin;
    for (std::size_t i = 0; i < c[0].size(); ++i) {
      if (c[0][i] < 3) continue;
      if (!origin) origin = Vector3(c[2][i], c[3][i], c[4][i]);
      RecordedFlight::Gps s;
      s.t = c[1][i] * 1e-3;
      s.position = geodetic_to_ned(c[2][i], c[3][i], c[4][i], (*origin)[0], (*origin)[1], (*origin)[2]);
      s.velocity = Vector3(c[5][i] * std::cos(c[6][i] * kDeg), c[5][i] * std::sin(c[6][i] * kDeg), c[7][i]);
      s.velocity_valid = s.velocity.allFinite();
      s.eph = s.epv = multicopter::kNaN;
      flight.gps.push_back(s);
    }
    flight.notes.push_back("GPS: GPS (Status >= 3, board time T; velocity from Spd, GCrs, VZ); origin at the first 3D fix");
    // The receiver's reports: every GPS message; HDop stands in for the PDOP requirement.
    const auto satellites = log.column("GPS", "NSats"), hdop = log.column("GPS", "HDop");
    for (std::size_t i = 0; i < c[0].size(); ++i) {
      RecordedFlight::GpsReceiver r{c[1][i] * 1e-3};
      r.fix_type = c[0][i];
      if (satellites && satellites->size() == c[0].size()) r.satellites = (*satellites)[i];
      if (hdop && hdop->size() == c[0].size()) r.pdop = (*hdop)[i];
      flight.gps_receiver.push_back(r);
    }
    flight.gps_requirements.source = "PX4 defaults (ArduPilot's NSats and HDop held to EKF2_REQ_NSATS, EKF2_REQ_PDOP)";
  }
  if (flight.gps.empty()) missing.push_back("GPS with a 3D fix");
  if (auto baro = columns("BARO", {"TimeMS", "Alt"})) {
    for (std::size_t i = 0; i < (*baro)[0].size(); ++i) flight.baro_altitude.push_back({(*baro)[0][i] * 1e-3, (*baro)[1][i]});
    flight.notes.push_back("barometer: BARO.Alt");
  } else {
    missing.push_back("BARO");
  }
  if (auto mag = columns(compass, {"TimeMS", "MagX", "MagY", "MagZ"})) {
    for (std::size_t i = 0; i < (*mag)[0].size(); ++i) {
      const Vector3 field((*mag)[1][i] * 1e-3, (*mag)[2][i] * 1e-3, (*mag)[3][i] * 1e-3);
      if (field.norm() > 0) flight.magnetometer.push_back({(*mag)[0][i] * 1e-3, field});
    }
    flight.notes.push_back("magnetometer: " + compass + " (mGauss, offsets applied by the autopilot)");
  } else {
    missing.push_back(compass);
  }
  if (!missing.empty()) {
    std::string message = "cannot evaluate this log, missing:";
    for (std::size_t i = 0; i < missing.size(); ++i) message += (i ? ", " : " ") + missing[i];
    throw InputError(log.source_name(), 0, "", message);
  }
  if (auto att = columns("ATT", {"TimeMS", "Roll", "Pitch", "Yaw"}))
    for (std::size_t i = 0; i < (*att)[0].size(); ++i)
      flight.attitude.push_back({(*att)[0][i] * 1e-3, Vector3((*att)[1][i], (*att)[2][i], (*att)[3][i]) * kDeg});
  if (auto ekf = columns("EKF1", {"TimeMS", "PN", "PE", "PD"})) {
    for (std::size_t i = 0; i < (*ekf)[0].size(); ++i)
      flight.autopilot_position.push_back({(*ekf)[0][i] * 1e-3, Vector3((*ekf)[1][i], (*ekf)[2][i], (*ekf)[3][i])});
    // Align our frame with the EKF's at the first fix.
    const double t = flight.gps.front().t;
    auto it = std::lower_bound(flight.autopilot_position.begin(), flight.autopilot_position.end(), t,
                               [](const RecordedFlight::Triple& s, double v) { return s.t < v; });
    if (it != flight.autopilot_position.end()) {
      const Vector3 offset = it->value - flight.gps.front().position;
      for (auto& g : flight.gps) g.position += offset;
      flight.notes.push_back("position aligned with EKF1 PN/PE/PD at the first fix");
    }
  }
  // EKF4 logs normalised innovations, sqrt of the test ratios (AP_NavEKF getVariances).
  if (auto ekf = columns("EKF4", {"TimeMS", "SV", "SP", "SH", "SMX", "SMY", "SMZ"})) {
    for (std::size_t i = 0; i < (*ekf)[0].size(); ++i) {
      RecordedFlight::AutopilotStatus s;
      s.t = (*ekf)[0][i] * 1e-3;
      s.vel_test_ratio = std::pow((*ekf)[1][i], 2);
      s.pos_test_ratio = std::pow((*ekf)[2][i], 2);
      s.hgt_test_ratio = std::pow((*ekf)[3][i], 2);
      s.mag_test_ratio = std::pow(std::max({(*ekf)[4][i], (*ekf)[5][i], (*ekf)[6][i]}), 2);
      flight.autopilot_status.push_back(s);
    }
    flight.notes.push_back("autopilot checks: EKF4 SV, SP, SH, max(SMX, SMY, SMZ), squared");
  }
  if (auto dec = log.parameters().find("COMPASS_DEC"); dec != log.parameters().end()) {
    flight.declination = dec->second;  // radians in ArduPilot
    flight.notes.push_back("declination: COMPASS_DEC = " + std::to_string(dec->second) + " rad");
  }
  // ArduPilot's position loop: PSC_POSXY_P and PSC_POSZ_P [1/s] give a velocity target, PSC_VELXY_P
  // and PSC_VELZ_P [(m/s^2)/(m/s)] an acceleration, as PX4's MPC_* do; PX4's defaults otherwise.
  std::string logged;
  auto& gains = flight.position_loop;
  for (auto [name, value] : {std::pair{"PSC_POSXY_P", &gains.xy_p}, std::pair{"PSC_VELXY_P", &gains.xy_vel_p},
                             std::pair{"PSC_POSZ_P", &gains.z_p}, std::pair{"PSC_VELZ_P", &gains.z_vel_p}}) {
    const auto p = log.parameters().find(name);
    if (p == log.parameters().end() || !(p->second > 0) || !std::isfinite(p->second)) continue;
    *value = p->second;
    logged += (logged.empty() ? "" : ", ") + std::string(name) + " " + std::to_string(p->second);
  }
  if (!logged.empty()) flight.position_loop_source = "the log's parameters (" + logged + ")";
  flight.notes.push_back("setpoints: none mapped (reference: EKF1 position)");
  flight.sort_by_time();
  flight.drop_implausible_readings();
  if (const std::string empty = flight.series_without_readings(); !empty.empty())
    throw InputError(log.source_name(), 0, "", "no reading a sensor can give in: " + empty);
  return flight;
}

}  // namespace copterhealth::io
