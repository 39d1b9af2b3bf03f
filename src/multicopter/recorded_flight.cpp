#include "copterhealth/multicopter/recorded_flight.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace copterhealth::multicopter {
namespace {

/// Removes the samples of `series` that fail `plausible`; a note names the series, the count
/// and the first time.
template <class Sample, class Plausible>
void drop(std::vector<Sample>& series, const char* name, Plausible plausible, std::vector<std::string>& notes) {
  const auto first = std::find_if_not(series.begin(), series.end(), plausible);
  if (first == series.end()) return;
  const double t = first->t;
  const auto kept = std::stable_partition(series.begin(), series.end(), plausible);
  const auto dropped = static_cast<long>(series.end() - kept);
  series.erase(kept, series.end());
  char text[160];
  std::snprintf(text, sizeof text, "%s: %ld reading(s) no sensor can give left out (the first at t = %.6f s)", name,
                dropped, t);
  notes.emplace_back(text);
}

bool within(const Vector3& v, double limit) { return v.allFinite() && v.norm() <= limit; }

}  // namespace

void RecordedFlight::drop_implausible_readings() {
  drop(imu, "IMU", [](const Imu& s) { return within(s.specific_force, 1600.0) && within(s.angular_rate, 175.0); }, notes);
  drop(gps, "GPS", [](const Gps& s) { return within(s.position, 1e7) && (!s.velocity.allFinite() || s.velocity.norm() <= 600.0); }, notes);
  drop(baro_altitude, "barometer", [](const Scalar& s) { return s.value >= -1000.0 && s.value <= 1e5; }, notes);
  drop(magnetometer, "magnetometer", [](const Triple& s) { return within(s.value, 100.0); }, notes);
  drop(range_down, "range finder", [](const Scalar& s) { return s.value >= 0.0 && s.value <= 1000.0; }, notes);
}

std::string RecordedFlight::series_without_readings() const {
  std::string empty;
  const auto note = [&](bool none, const char* name) {
    if (none) empty += (empty.empty() ? "" : ", ") + std::string(name);
  };
  note(imu.empty(), "IMU");
  note(gps.empty(), "GPS");
  note(baro_altitude.empty(), "barometer");
  note(magnetometer.empty(), "magnetometer");
  return empty;
}

}  // namespace copterhealth::multicopter
