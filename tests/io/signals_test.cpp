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

TEST(OutputDirectory, ASecondRunOnOneOutIsRefusedWhileTheFirstRuns) {
  // A long run holds --out; a second run on it is refused with exit 2 and leaves it alone; once
  // the first is stopped, nothing of either is left and the directory is free.
  testing::TemporaryDirectory dir;
  const std::string out = dir.file("out");
  const std::string cli = std::string("'") + COPTERHEALTH_CLI + "'";
  std::string script = cli + " run --no-figures --set duration=1000 --out '" + out + "' > /dev/null 2>&1 &\n";
  script += "pid=$!\n";
  // Wait for the first run to hold the directory: its temporary directory appears once it holds
  // the lock (at most 20 s).
  script += "for i in $(seq 400); do ls -d '" + out + "'.tmp-* > /dev/null 2>&1 && break; sleep 0.05; done\n";
  script += cli + " run --no-figures --set duration=1 --out '" + out + "' > '" + dir.file("log") + "' 2>&1\n";
  script += "echo $?\nkill -TERM $pid\nwait $pid\n";
  testing::write_file(dir.file("log.sh"), script);
  FILE* pipe = popen(("sh '" + dir.file("log.sh") + "'").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char text[32] = {};
  const bool read = std::fgets(text, sizeof text, pipe) != nullptr;
  pclose(pipe);
  ASSERT_TRUE(read);
  EXPECT_EQ(std::stoi(text), 2) << testing::read_file(dir.file("log"));
  EXPECT_NE(testing::read_file(dir.file("log")).find("is being written by another run (process "), std::string::npos)
      << testing::read_file(dir.file("log"));
  expect_nothing_left(dir);
  EXPECT_EQ(testing::run_cli("run --no-figures --set duration=1 --out '" + out + "'").exit_code, 0);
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
