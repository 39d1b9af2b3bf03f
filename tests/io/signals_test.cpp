// SIGTERM and SIGINT stop a long command at its next step with exit 128 + the signal, and leave
// neither its output directory nor a temporary file (docs/robustness.md, "Signals").
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "support/cli.hpp"

namespace copterhealth {
namespace {

/// Starts `copterhealth ARGS` in the background, sends it `signal` after a second, and returns
/// its exit code (as the shell's wait reports it).
int exit_code_after_signal(const std::string& arguments, const std::string& log, const char* signal) {
  const std::string script = log + ".sh";
  testing::write_file(script, "'" + std::string(COPTERHEALTH_CLI) + "' " + arguments + " > '" + log +
                                  "' 2>&1 &\npid=$!\nsleep 1\nkill -" + signal + " $pid\nwait $pid\necho $?\n");
  FILE* pipe = popen(("sh '" + script + "'").c_str(), "r");
  if (pipe == nullptr) return -1;
  char text[32] = {};
  const bool read = std::fgets(text, sizeof text, pipe) != nullptr;
  pclose(pipe);
  return read ? std::stoi(text) : -1;
}

void expect_nothing_left(const testing::TemporaryDirectory& dir) {
  for (const auto& entry : std::filesystem::directory_iterator(dir.path()))
    EXPECT_TRUE(entry.path().filename() == "log" || entry.path().filename() == "log.sh") << "left behind: " << entry.path();
}

TEST(Signals, SigtermStopsARunAndRemovesItsOutput) {
  testing::TemporaryDirectory dir;
  // 1000 s of flight per estimator: several seconds of work, stopped after one.
  const int code = exit_code_after_signal("run --no-figures --set duration=1000 --out '" + dir.file("out") + "'",
                                          dir.file("log"), "TERM");
  EXPECT_EQ(code, 143) << testing::read_file(dir.file("log"));
  EXPECT_NE(testing::read_file(dir.file("log")).find("interrupted by SIGTERM"), std::string::npos);
  expect_nothing_left(dir);
}

TEST(Signals, SigintStopsACampaignAndRemovesItsOutput) {
  testing::TemporaryDirectory dir;
  const int code = exit_code_after_signal(
      "campaign --runs 40 --threads 2 --set duration=200 --out '" + dir.file("out") + "'", dir.file("log"), "INT");
  EXPECT_EQ(code, 130) << testing::read_file(dir.file("log"));
  expect_nothing_left(dir);
}

}  // namespace
}  // namespace copterhealth
