// The shared real flight logs (../shared/data/flightlogs beside the checkout, or the folder
// $COPTERHEALTH_FLIGHTLOGS names): tests that need one skip when it is absent, as in a clean clone.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

namespace copterhealth::test {

inline std::optional<std::string> flightlog_dir() {
  if (const char* env = std::getenv("COPTERHEALTH_FLIGHTLOGS"); env != nullptr && *env != '\0') return env;
  const std::string dir = COPTERHEALTH_TEST_DATA_DIR "/../../../shared/data/flightlogs";
  if (std::filesystem::is_directory(dir)) return dir;
  return std::nullopt;
}

/// The path of a shared flight log, or "" when the shared data are not beside the source tree.
inline std::string flightlog_path(const std::string& name) {
  const auto dir = flightlog_dir();
  if (!dir) return "";
  const std::string path = *dir + "/" + name;
  return std::filesystem::exists(path) ? path : "";
}

}  // namespace copterhealth::test

/// Declares `variable` as the path of the shared log `name`, or skips the test.
#define REQUIRE_FLIGHTLOG(variable, name)                                                             \
  const std::string variable = ::copterhealth::test::flightlog_path(name);                           \
  if (variable.empty())                                                                               \
  GTEST_SKIP() << "shared flight log " << name                                                       \
               << " not found (set COPTERHEALTH_FLIGHTLOGS or put shared/ beside the source tree)"
