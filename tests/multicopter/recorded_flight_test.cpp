// A recorded flight keeps only readings a sensor can give: a corrupted float (a flipped bit in a
// log gave a rate of 1.7e36 rad/s, and the filter failed) is left out and noted.
#include <gtest/gtest.h>

#include <limits>

#include "copterhealth/multicopter/recorded_flight.hpp"

namespace copterhealth::multicopter {
namespace {

TEST(RecordedFlight, ReadingsNoSensorCanGiveAreLeftOutAndNoted) {
  RecordedFlight flight;
  const Vector3 g(0, 0, -9.8), zero = Vector3::Zero();
  flight.imu = {{0.0, g, zero}, {0.1, g, Vector3(1.7e36, 0, 0)}, {0.2, g, zero},
                {0.3, Vector3(0, 0, std::numeric_limits<double>::quiet_NaN()), zero}, {0.4, Vector3(0, 0, -300), Vector3(0, 0, 30)}};
  flight.gps = {{0.0, Vector3(1, 2, -3), zero, true, 0.5, 0.8}, {1.0, Vector3(2e7, 0, 0), zero, true, 0.5, 0.8}};
  flight.baro_altitude = {{0.0, 100.0}, {0.5, -5000.0}, {1.0, 8848.0}};
  flight.magnetometer = {{0.0, Vector3(0.2, 0.0, 0.4)}, {0.5, Vector3(0.2, 1e3, 0.4)}};
  flight.drop_implausible_readings();
  // The IMU keeps 0.0, 0.2 and 0.4 (30 rad/s and 30 g are within range); the rest likewise.
  ASSERT_EQ(flight.imu.size(), 3u);
  EXPECT_EQ(flight.imu[1].t, 0.2);
  EXPECT_EQ(flight.imu[2].t, 0.4);
  ASSERT_EQ(flight.gps.size(), 1u);
  ASSERT_EQ(flight.baro_altitude.size(), 2u);
  EXPECT_EQ(flight.baro_altitude[1].value, 8848.0);
  ASSERT_EQ(flight.magnetometer.size(), 1u);
  ASSERT_EQ(flight.notes.size(), 4u);
  EXPECT_EQ(flight.notes[0], "IMU: 2 reading(s) no sensor can give left out (the first at t = 0.100000 s)");
  EXPECT_NE(flight.notes[3].find("magnetometer: 1 reading(s)"), std::string::npos);

  RecordedFlight clean;
  clean.imu = {{0.0, g, zero}};
  clean.drop_implausible_readings();
  EXPECT_EQ(clean.imu.size(), 1u);
  EXPECT_TRUE(clean.notes.empty());
}

}  // namespace
}  // namespace copterhealth::multicopter
