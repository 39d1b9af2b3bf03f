#include "copterhealth/io/px4_flight.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <numbers>
#include <optional>

#include "copterhealth/core/error.hpp"
#include "copterhealth/multicopter/imu_model.hpp"

namespace copterhealth::io {

using multicopter::RecordedFlight;

Vector3 geodetic_to_ned(double lat_deg, double lon_deg, double alt_m, double lat0_deg, double lon0_deg,
                        double alt0_m) {
  constexpr double kRadius = 6378137.0;
  constexpr double kDeg = std::numbers::pi / 180.0;
  return {(lat_deg - lat0_deg) * kDeg * kRadius, (lon_deg - lon0_deg) * kDeg * kRadius * std::cos(lat0_deg * kDeg),
          -(alt_m - alt0_m)};
}

double pressure_altitude(double pressure_pa) {
  return 44330.77 * (1.0 - std::pow(pressure_pa / 101325.0, 0.190263));
}

bool has_ulog_magic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[7] = {};
  in.read(magic, 7);
  return in.gcount() == 7 && std::string(magic, 7) == std::string("\x55\x4c\x6f\x67\x01\x12\x35", 7);
}

namespace {

/// Several fields of one topic instance, sample by sample (the series share the timestamps).
struct Columns {
  std::vector<std::uint64_t> timestamps;
  std::vector<std::vector<double>> values;  // one per requested field
  std::size_t size() const { return timestamps.size(); }
  double operator()(std::size_t field, std::size_t sample) const { return values[field][sample]; }
};

/// The fields of `topic` (its instance `instance`), or nullopt when the topic has no samples or
/// lacks a field.
std::optional<Columns> columns(const ULog& log, const std::string& topic, const std::vector<std::string>& fields,
                               int instance = 0) {
  Columns out;
  for (const auto& field : fields) {
    auto series = log.series(topic, instance, field);
    if (!series || series->timestamps.empty()) return std::nullopt;
    if (out.values.empty()) out.timestamps = series->timestamps;
    if (series->timestamps.size() != out.timestamps.size()) return std::nullopt;
    out.values.push_back(std::move(series->values));
  }
  return out;
}

bool has_field(const ULog& log, const std::string& topic, const std::string& field) {
  auto series = log.series(topic, 0, field);
  return series && !series->timestamps.empty();
}

double seconds(std::uint64_t us) { return static_cast<double>(us) * 1e-6; }

/// A parameter as the notes show it: a number to 6 significant digits (a float's 0.1 reads 0.1).
std::string parameter_text(const ULogValue& parameter) {
  if (!parameter.number()) return parameter.text();
  char text[32];
  std::snprintf(text, sizeof text, "%g", *parameter.number());
  return text;
}

/// The receiver's reports of `topic` (every message, with or without a fix) and the EKF2_REQ_*
/// parameters the autopilot held them to.
void read_receiver_reports(const ULog& log, const std::string& topic, RecordedFlight& flight) {
  const auto fix = log.series(topic, 0, "fix_type");
  if (!fix) return;
  std::deque<TimeSeries> kept;  // the fields read (a deque: growing it moves none)
  const auto field = [&](const char* name) -> const std::vector<double>* {
    auto series = log.series(topic, 0, name);
    if (!series || series->values.size() != fix->values.size()) return nullptr;
    return &kept.emplace_back(std::move(*series)).values;
  };
  const auto* satellites = field("satellites_used");
  const auto* eph = field("eph");
  const auto* epv = field("epv");
  const auto* sacc = field("s_variance_m_s");  // a std [m/s] despite its name
  const auto* hdop = field("hdop");
  const auto* vdop = field("vdop");
  const auto* jamming = field("jamming_indicator");
  const auto* jamming_state = field("jamming_state");
  const auto* noise = field("noise_per_ms");
  const auto at = [](const std::vector<double>* values, std::size_t i) { return values ? (*values)[i] : multicopter::kNaN; };
  for (std::size_t i = 0; i < fix->values.size(); ++i) {
    if (fix->timestamps[i] == 0) continue;
    RecordedFlight::GpsReceiver r{seconds(fix->timestamps[i])};
    r.fix_type = fix->values[i];
    r.satellites = at(satellites, i);
    r.eph = at(eph, i);
    r.epv = at(epv, i);
    r.sacc = at(sacc, i);
    r.pdop = std::hypot(at(hdop, i), at(vdop, i));  // as PX4's EKF forms it
    r.jamming_indicator = at(jamming, i);
    r.jamming_state = at(jamming_state, i);
    r.noise_per_ms = at(noise, i);
    flight.gps_receiver.push_back(r);
  }
  auto& required = flight.gps_requirements;
  std::string logged;
  for (auto [name, value] : {std::pair{"EKF2_REQ_NSATS", &required.satellites}, std::pair{"EKF2_REQ_EPH", &required.eph},
                             std::pair{"EKF2_REQ_EPV", &required.epv}, std::pair{"EKF2_REQ_SACC", &required.sacc},
                             std::pair{"EKF2_REQ_PDOP", &required.pdop}, std::pair{"EKF2_REQ_HDRIFT", &required.hdrift},
                             std::pair{"EKF2_REQ_VDRIFT", &required.vdrift}}) {
    const auto p = log.parameters().find(name);
    if (p == log.parameters().end() || !p->second.number() || !(*p->second.number() > 0)) continue;
    *value = *p->second.number();
    logged += (logged.empty() ? "" : ", ") + std::string(name) + " " + parameter_text(p->second);
  }
  if (!logged.empty()) required.source = "the log's parameters (" + logged + ")";
  flight.notes.push_back("GPS receiver: " + topic + " (" + std::to_string(flight.gps_receiver.size()) +
                         " reports); requirements from " + required.source);
}

constexpr double kInvalidRelative = 2147483647.0;  // PX4's "no sample" timestamp_relative

/// The first downward-facing range finder of distance_sensor (orientation 25, PX4's
/// ROTATION_DOWNWARD_FACING; every instance looked at), its readings inside the sensor's own
/// [min_distance, max_distance] and not marked invalid (signal_quality 0, where logged); and
/// the EKF2_RNG_* parameters the autopilot fused it with.
void read_range_finder(const ULog& log, RecordedFlight& flight) {
  constexpr double kDownwardFacing = 25;
  constexpr int kInstances = 4;
  for (int instance = 0; instance < kInstances && flight.range_down.empty(); ++instance) {
    auto range = columns(log, "distance_sensor", {"current_distance", "min_distance", "max_distance", "orientation"},
                         instance);
    if (!range) continue;
    auto quality = columns(log, "distance_sensor", {"signal_quality"}, instance);
    if (quality && quality->size() != range->size()) quality.reset();
    for (std::size_t i = 0; i < range->size(); ++i) {
      const double d = (*range)(0, i);
      const bool valid = d >= (*range)(1, i) && d <= (*range)(2, i);
      if (range->timestamps[i] == 0 || (*range)(3, i) != kDownwardFacing || !valid) continue;
      if (quality && (*quality)(0, i) == 0.0) continue;
      flight.range_down.push_back({seconds(range->timestamps[i]), d});
    }
    if (!flight.range_down.empty())
      flight.notes.push_back("range finder: distance_sensor instance " + std::to_string(instance) + " (downward, " +
                             std::to_string(flight.range_down.size()) + " readings in its valid interval)");
  }
  if (flight.range_down.empty()) return;
  auto& p = flight.range_finder;
  for (auto [name, value] : {std::pair{"EKF2_RNG_NOISE", &p.noise}, std::pair{"EKF2_RNG_SFE", &p.scale_error},
                             std::pair{"EKF2_RNG_GATE", &p.gate}, std::pair{"EKF2_RNG_A_HMAX", &p.max_height}}) {
    const auto found = log.parameters().find(name);
    if (found == log.parameters().end() || !found->second.number() || !(*found->second.number() >= 0)) continue;
    *value = *found->second.number();
    p.source += (p.source.empty() ? "" : ", ") + std::string(name) + " " + parameter_text(found->second);
  }
}

/// The position loop's gains from the log's MPC_* parameters (PX4 v1.12 and later; a gain the log
/// lacks keeps its PX4 default).
void read_position_loop(const ULog& log, RecordedFlight& flight) {
  auto& gains = flight.position_loop;
  std::string logged;
  for (auto [name, value] : {std::pair{"MPC_XY_P", &gains.xy_p}, std::pair{"MPC_XY_VEL_P_ACC", &gains.xy_vel_p},
                             std::pair{"MPC_Z_P", &gains.z_p}, std::pair{"MPC_Z_VEL_P_ACC", &gains.z_vel_p}}) {
    const auto p = log.parameters().find(name);
    if (p == log.parameters().end() || !p->second.number() || !(*p->second.number() > 0)) continue;
    *value = *p->second.number();
    logged += (logged.empty() ? "" : ", ") + std::string(name) + " " + parameter_text(p->second);
  }
  if (!logged.empty()) flight.position_loop_source = "the log's parameters (" + logged + ")";
}

}  // namespace

RecordedFlight read_px4_flight(const ULog& log) {
  RecordedFlight flight;
  flight.name = log.source_name();
  std::vector<std::string> missing;

  // IMU.
  if (auto imu = columns(log, "sensor_combined",
                         {"gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]", "accelerometer_m_s2[0]", "accelerometer_m_s2[1]",
                          "accelerometer_m_s2[2]"})) {
    for (std::size_t i = 0; i < imu->size(); ++i) {
      RecordedFlight::Imu s{seconds(imu->timestamps[i]), Vector3((*imu)(3, i), (*imu)(4, i), (*imu)(5, i)),
                            Vector3((*imu)(0, i), (*imu)(1, i), (*imu)(2, i))};
      if (imu->timestamps[i] == 0 || !s.specific_force.allFinite() || !s.angular_rate.allFinite()) continue;
      flight.imu.push_back(s);
    }
    flight.notes.push_back("IMU: sensor_combined");
  }
  if (flight.imu.size() < 2) missing.push_back("IMU (sensor_combined with gyro_rad and accelerometer_m_s2)");

  // GPS.
  for (const std::string topic : {"vehicle_gps_position", "sensor_gps"}) {
    const bool degrees = has_field(log, topic, "latitude_deg");
    auto gps = degrees ? columns(log, topic, {"latitude_deg", "longitude_deg", "altitude_msl_m", "vel_n_m_s", "vel_e_m_s",
                                              "vel_d_m_s", "vel_ned_valid", "fix_type", "eph", "epv"})
                       : columns(log, topic, {"lat", "lon", "alt", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s", "vel_ned_valid",
                                              "fix_type", "eph", "epv"});
    if (!gps) continue;
    const double angle_scale = degrees ? 1.0 : 1e-7, alt_scale = degrees ? 1.0 : 1e-3;
    auto speed_accuracy = columns(log, topic, {"s_variance_m_s"});  // a std [m/s] despite its name
    if (speed_accuracy && speed_accuracy->size() != gps->size()) speed_accuracy.reset();
    // The origin: the autopilot's when logged valid, else the first 3D fix.
    std::optional<std::array<double, 3>> origin;
    if (auto ref = columns(log, "vehicle_local_position", {"ref_lat", "ref_lon", "ref_alt", "xy_global"})) {
      for (std::size_t i = 0; i < ref->size(); ++i)
        if ((*ref)(3, i) != 0.0 && std::isfinite((*ref)(0, i)) && std::isfinite((*ref)(1, i)) &&
            std::isfinite((*ref)(2, i)) && (*ref)(0, i) != 0.0) {
          origin = {(*ref)(0, i), (*ref)(1, i), (*ref)(2, i)};
          flight.notes.push_back("local frame: the autopilot's origin (vehicle_local_position ref_lat/ref_lon)");
          break;
        }
    }
    read_receiver_reports(log, topic, flight);
    for (std::size_t i = 0; i < gps->size(); ++i) {
      if ((*gps)(7, i) < 3) continue;  // no 3D fix
      const double lat = (*gps)(0, i) * angle_scale, lon = (*gps)(1, i) * angle_scale, alt = (*gps)(2, i) * alt_scale;
      if (!std::isfinite(lat) || !std::isfinite(lon) || !std::isfinite(alt)) continue;
      if (!origin) {
        origin = {lat, lon, alt};
        flight.notes.push_back("local frame: origin at the first 3D GPS fix (no valid autopilot origin logged)");
      }
      RecordedFlight::Gps s;
      s.t = seconds(gps->timestamps[i]);
      s.position = geodetic_to_ned(lat, lon, alt, (*origin)[0], (*origin)[1], (*origin)[2]);
      s.velocity = Vector3((*gps)(3, i), (*gps)(4, i), (*gps)(5, i));
      s.velocity_valid = (*gps)(6, i) != 0.0 && s.velocity.allFinite();
      s.eph = (*gps)(8, i);
      s.epv = (*gps)(9, i);
      if (speed_accuracy) s.sacc = (*speed_accuracy)(0, i);
      flight.gps.push_back(s);
    }
    flight.notes.push_back("GPS: " + topic);
    break;
  }
  if (flight.gps.empty()) missing.push_back("GPS (vehicle_gps_position or sensor_gps with a 3D fix)");

  // Barometer.
  if (auto air = columns(log, "vehicle_air_data", {"baro_alt_meter"})) {
    for (std::size_t i = 0; i < air->size(); ++i)
      if (std::isfinite((*air)(0, i))) flight.baro_altitude.push_back({seconds(air->timestamps[i]), (*air)(0, i)});
    flight.notes.push_back("barometer: vehicle_air_data.baro_alt_meter");
  } else if (auto baro = columns(log, "sensor_baro", {"pressure"})) {
    for (std::size_t i = 0; i < baro->size(); ++i)
      if ((*baro)(0, i) > 0.0) flight.baro_altitude.push_back({seconds(baro->timestamps[i]), pressure_altitude((*baro)(0, i))});
    flight.notes.push_back("barometer: sensor_baro.pressure (ISA altitude)");
  } else if (auto old = columns(log, "sensor_combined", {"baro_alt_meter", "baro_timestamp_relative"})) {
    for (std::size_t i = 0; i < old->size(); ++i)
      if ((*old)(1, i) != kInvalidRelative && std::isfinite((*old)(0, i)))
        flight.baro_altitude.push_back({seconds(old->timestamps[i]), (*old)(0, i)});
    flight.notes.push_back("barometer: sensor_combined.baro_alt_meter");
  }
  if (flight.baro_altitude.empty())
    missing.push_back("barometer (vehicle_air_data, sensor_baro or sensor_combined.baro_alt_meter)");

  // Magnetometer.
  if (auto mag = columns(log, "vehicle_magnetometer", {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]"})) {
    for (std::size_t i = 0; i < mag->size(); ++i) {
      const Vector3 field((*mag)(0, i), (*mag)(1, i), (*mag)(2, i));
      if (field.allFinite() && field.norm() > 0) flight.magnetometer.push_back({seconds(mag->timestamps[i]), field});
    }
    flight.notes.push_back("magnetometer: vehicle_magnetometer");
  } else if (auto raw = columns(log, "sensor_mag", {"x", "y", "z"})) {
    for (std::size_t i = 0; i < raw->size(); ++i) {
      const Vector3 field((*raw)(0, i), (*raw)(1, i), (*raw)(2, i));
      if (field.allFinite() && field.norm() > 0) flight.magnetometer.push_back({seconds(raw->timestamps[i]), field});
    }
    flight.notes.push_back("magnetometer: sensor_mag (raw, not calibrated)");
  } else if (auto old = columns(log, "sensor_combined", {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]",
                                                          "magnetometer_timestamp_relative"})) {
    for (std::size_t i = 0; i < old->size(); ++i) {
      const Vector3 field((*old)(0, i), (*old)(1, i), (*old)(2, i));
      if ((*old)(3, i) != kInvalidRelative && field.allFinite() && field.norm() > 0)
        flight.magnetometer.push_back({seconds(old->timestamps[i]), field});
    }
    flight.notes.push_back("magnetometer: sensor_combined.magnetometer_ga");
  }
  if (flight.magnetometer.empty())
    missing.push_back("magnetometer (vehicle_magnetometer, sensor_mag or sensor_combined.magnetometer_ga)");

  read_range_finder(log, flight);
  read_position_loop(log, flight);

  if (!missing.empty()) {
    std::string message = "cannot evaluate this log, missing:";
    for (std::size_t i = 0; i < missing.size(); ++i) message += (i ? "; " : " ") + missing[i];
    throw InputError(log.source_name(), 0, "", message);
  }

  // Attitude (initialisation and comparison).
  if (auto att = columns(log, "vehicle_attitude", {"q[0]", "q[1]", "q[2]", "q[3]"})) {
    for (std::size_t i = 0; i < att->size(); ++i) {
      const Vector3 euler = multicopter::euler_from_quaternion((*att)(0, i), (*att)(1, i), (*att)(2, i), (*att)(3, i));
      if (euler.allFinite() && att->timestamps[i] != 0) flight.attitude.push_back({seconds(att->timestamps[i]), euler});
    }
  }

  // The autopilot's local position, for the vertical alignment and the reference.
  std::vector<RecordedFlight::Triple> local;
  if (auto lp = columns(log, "vehicle_local_position", {"x", "y", "z"}))
    for (std::size_t i = 0; i < lp->size(); ++i)
      local.push_back({seconds(lp->timestamps[i]), Vector3((*lp)(0, i), (*lp)(1, i), (*lp)(2, i))});
  multicopter::sort_by_time(local);

  // Align the GPS heights (and, without the autopilot's origin, the horizontal position) with
  // the autopilot's local frame at the first fix.
  multicopter::sort_by_time(flight.gps);  // before the alignment below
  const bool autopilot_origin =
      std::any_of(flight.notes.begin(), flight.notes.end(), [](const std::string& n) { return n.find("autopilot's origin") != std::string::npos; });
  if (!local.empty()) {
    const double t = flight.gps.front().t;
    auto it = std::upper_bound(local.begin(), local.end(), t, [](double v, const RecordedFlight::Triple& s) { return v < s.t; });
    const auto& at = it == local.begin() ? local.front() : *(it - 1);
    Vector3 offset = at.value - flight.gps.front().position;
    if (autopilot_origin) offset[0] = offset[1] = 0.0;
    if (offset.allFinite()) {
      for (auto& g : flight.gps) g.position += offset;
      flight.notes.push_back(autopilot_origin ? "heights aligned with the autopilot's local z at the first fix"
                                              : "position aligned with the autopilot's local position at the first fix");
    }
  }

  // Setpoints.
  for (const std::string topic : {"trajectory_setpoint", "vehicle_local_position_setpoint"}) {
    auto sp = has_field(log, topic, "position[0]") ? columns(log, topic, {"position[0]", "position[1]", "position[2]"})
                                                   : columns(log, topic, {"x", "y", "z"});
    if (!sp) continue;
    for (std::size_t i = 0; i < sp->size(); ++i)
      flight.setpoint.push_back({seconds(sp->timestamps[i]), Vector3((*sp)(0, i), (*sp)(1, i), (*sp)(2, i))});
    flight.notes.push_back("setpoints: " + topic);
    break;
  }
  if (flight.setpoint.empty()) flight.notes.push_back("setpoints: none logged");
  flight.autopilot_position = local;

  // The autopilot's own innovation checks.
  if (auto st = columns(log, "estimator_status", {"mag_test_ratio", "vel_test_ratio", "pos_test_ratio", "hgt_test_ratio"})) {
    auto flags = columns(log, "estimator_status", {"gps_check_fail_flags"});
    for (std::size_t i = 0; i < st->size(); ++i) {
      RecordedFlight::AutopilotStatus s;
      s.t = seconds(st->timestamps[i]);
      s.mag_test_ratio = (*st)(0, i);
      s.vel_test_ratio = (*st)(1, i);
      s.pos_test_ratio = (*st)(2, i);
      s.hgt_test_ratio = (*st)(3, i);
      if (flags) s.gps_check_fail_flags = (*flags)(0, i);
      if (st->timestamps[i] != 0) flight.autopilot_status.push_back(s);
    }
  }

  // Flight mode and arming (the report's bands): vehicle_status nav_state and arming_state
  // (2: armed, in every PX4 generation of these logs).
  if (auto status = columns(log, "vehicle_status", {"nav_state", "arming_state"})) {
    for (std::size_t i = 0; i < status->size(); ++i) {
      if (status->timestamps[i] == 0) continue;
      const double t = seconds(status->timestamps[i]);
      flight.flight_mode.push_back({t, (*status)(0, i)});
      flight.armed.push_back({t, (*status)(1, i) == 2.0 ? 1.0 : 0.0});
    }
    flight.notes.push_back("flight mode and arming: vehicle_status nav_state, arming_state");
  }

  // Declination: the autopilot's EKF2_MAG_DECL [deg] when logged, else 0.
  if (auto armed = columns(log, "actuator_armed", {"lockdown", "manual_lockdown"})) {
    for (std::size_t i = 0; i < armed->size(); ++i)
      flight.motors_killed.push_back(
          {seconds(armed->timestamps[i]), ((*armed)(0, i) != 0.0 || (*armed)(1, i) != 0.0) ? 1.0 : 0.0});
    flight.notes.push_back("motors killed: actuator_armed lockdown or manual_lockdown");
  }
  for (const char* name : {"FD_FAIL_R", "FD_FAIL_P"})
    if (auto p = log.parameters().find(name); p != log.parameters().end() && p->second.number() && *p->second.number() > 0)
      flight.failure_tilt_deg = std::isnan(flight.failure_tilt_deg) ? *p->second.number()
                                                                    : std::min(flight.failure_tilt_deg, *p->second.number());
  if (auto p = log.parameters().find("EKF2_MAG_DECL"); p != log.parameters().end() && p->second.number()) {
    flight.declination = *p->second.number() * std::numbers::pi / 180.0;
    flight.notes.push_back("declination: EKF2_MAG_DECL = " + std::to_string(*p->second.number()) + " deg");
  } else {
    flight.notes.push_back("declination: 0 (EKF2_MAG_DECL not logged)");
  }

  flight.sort_by_time();
  flight.drop_implausible_readings();
  if (const std::string empty = flight.series_without_readings(); !empty.empty())
    throw InputError(log.source_name(), 0, "", "no reading a sensor can give in: " + empty);
  return flight;
}

}  // namespace copterhealth::io
