// The 0/1 threshold rule of Fig. 13.
#include <gtest/gtest.h>

#include "copterhealth/health/threshold_rule.hpp"

namespace copterhealth::health {
namespace {

TEST(ThresholdRule, OneInsideZeroOutsideBoundaryIncluded) {
  const Vector3 center(1.0, -1.0, 2.0);
  EXPECT_EQ(threshold_health(Region::ball, center, center, 0.3), 1);
  EXPECT_EQ(threshold_health(Region::ball, center + Vector3(0.0, 0.25, 0.0), center, 0.3), 1);
  EXPECT_EQ(threshold_health(Region::ball, center + Vector3(0.0, 0.0, 0.5), center, 0.5), 1);  // on the sphere
  EXPECT_EQ(threshold_health(Region::ball, center + Vector3(0.0, 0.0, 0.31), center, 0.3), 0);
  EXPECT_EQ(threshold_health(Region::box, center + Vector3(0.5, -0.5, 0.5), center, 0.5), 1);  // a corner
  EXPECT_EQ(threshold_health(Region::box, center + Vector3(0.0, -0.51, 0.0), center, 0.5), 0);
}

TEST(ThresholdRule, TheBoxCornerIsOutsideTheBall) {
  const Vector3 corner(0.25, 0.25, 0.25);  // |corner| = 0.433 > 0.3, max |corner_i| = 0.25
  EXPECT_EQ(threshold_health(Region::ball, corner, Vector3::Zero(), 0.3), 0);
  EXPECT_EQ(threshold_health(Region::box, corner, Vector3::Zero(), 0.3), 1);
}

TEST(ThresholdRule, RefusesBadArguments) {
  EXPECT_THROW(threshold_health(Region::ball, Vector3::Zero(), Vector3::Zero(), -1.0), std::invalid_argument);
  EXPECT_THROW(threshold_health(Region::box, Vector3(std::nan(""), 0.0, 0.0), Vector3::Zero(), 0.3),
               std::invalid_argument);
}

}  // namespace
}  // namespace copterhealth::health
