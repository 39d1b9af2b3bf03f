// SIGTERM and SIGINT stop a long command at its next step with exit 128 + the signal, and leave
// neither its output directory nor a temporary file (docs/robustness.md, "Signals").
#include <gtest/gtest.h>

#include <cstdlib>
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

/// Nothing in `dir` but the log, its script and `keep`.
void expect_nothing_left(const testing::TemporaryDirectory& dir, const std::string& keep = "") {
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    const auto name = entry.path().filename();
    EXPECT_TRUE(name == "log" || name == "log.sh" || (!keep.empty() && name == keep)) << "left behind: " << entry.path();
  }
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

TEST(Signals, AnInterruptedRunLeavesTheOutputOfThePreviousRunAsItWas) {
  testing::TemporaryDirectory dir;
  const std::string out = dir.file("out");
  ASSERT_EQ(testing::run_cli("run --no-figures --set duration=2 --out '" + out + "'").exit_code, 0);
  const std::string metrics = testing::read_file(out + "/metrics.json");
  const std::string flight = testing::read_file(out + "/modified_imm/flight.csv");
  const int code = exit_code_after_signal("run --no-figures --seed 5 --set duration=1000 --out '" + out + "'",
                                          dir.file("log"), "TERM");
  EXPECT_EQ(code, 143) << testing::read_file(dir.file("log"));
  EXPECT_EQ(testing::read_file(out + "/metrics.json"), metrics);
  EXPECT_EQ(testing::read_file(out + "/modified_imm/flight.csv"), flight);
  expect_nothing_left(dir, "out");
}

TEST(OutputDirectory, TwoRunsOnOneOutNeverMix) {
  // Two runs with different seeds at once on one --out: the directory is the whole output of
  // one of them (the last to finish), flights and metrics alike, and nothing else is left.
  testing::TemporaryDirectory dir;
  const std::string out = dir.file("out"), cli = "'" + std::string(COPTERHEALTH_CLI) + "'";
  const std::string args = " run --no-figures --set duration=10 --out '" + out + "' > /dev/null 2>&1";
  testing::write_file(dir.file("log.sh"), cli + " --version >/dev/null; " + cli + args + " --seed 5 & " + cli + args +
                                              " --seed 6 & wait\n");
  ASSERT_EQ(std::system(("sh '" + dir.file("log.sh") + "'").c_str()), 0);
  const std::string metrics = testing::read_file(out + "/metrics.json");
  const bool five = metrics.find("\"seed\": 5") != std::string::npos;
  ASSERT_TRUE(five || metrics.find("\"seed\": 6") != std::string::npos) << metrics;
  const std::string solo = dir.file("solo");
  ASSERT_EQ(testing::run_cli("run --no-figures --set duration=10 --seed " + std::string(five ? "5" : "6") + " --out '" +
                             solo + "'").exit_code, 0);
  for (const char* file : {"/ekf/flight.csv", "/classic_imm/flight.csv", "/modified_imm/flight.csv", "/scenario.yaml"})
    EXPECT_EQ(testing::read_file(out + file), testing::read_file(solo + file)) << file;
  std::filesystem::remove_all(solo);
  expect_nothing_left(dir, "out");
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
