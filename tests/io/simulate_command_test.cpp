// `copterhealth simulate` end to end: the CSV contract, determinism, atomic output.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "copterhealth/io/simulation_csv.hpp"
#include "copterhealth/io/text_file.hpp"
#include "support/cli.hpp"

namespace copterhealth {
namespace {

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}

TEST(SimulateCommand, PaperScenarioWritesSixteenThousandRowsWithTheContractColumns) {
  testing::TemporaryDirectory dir;
  const auto result = testing::run_cli("simulate --scenario paper --seed 7 --out '" + dir.file("sim.csv") + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const auto lines = lines_of(testing::read_file(dir.file("sim.csv")));
  ASSERT_EQ(lines.size(), 16001u);
  EXPECT_EQ(lines[0],
            "k,t,mode_true,anomaly,px,py,pz,vx,vy,vz,phi,theta,psi,wphi,wtheta,wpsi,uz,uphi,utheta,upsi,"
            "y_px,y_py,y_pz,y_vx,y_vy,y_vz,y_phi,y_theta,y_psi,y_wphi,y_wtheta,y_wpsi,pM_x,pM_y,pM_z,psi_d");
  const auto row600 = split(lines[600]), row601 = split(lines[601]);
  EXPECT_EQ(row600[0], "600");
  EXPECT_EQ(row600[1], "6");
  EXPECT_EQ(row600[3], "none");
  EXPECT_EQ(row601[1], "6.01");
  EXPECT_EQ(row601[2], "2");
  EXPECT_EQ(row601[3], "gps_noise");
  EXPECT_EQ(split(lines[16000])[3], "gps_lost");
  for (const auto& line : lines) ASSERT_EQ(split(line).size(), 36u) << line;
}

TEST(SimulateCommand, NumbersRoundTripExactly) {
  testing::TemporaryDirectory dir;
  ASSERT_EQ(testing::run_cli("simulate --seed 3 --out '" + dir.file("sim.csv") + "'").exit_code, 0);
  const auto lines = lines_of(testing::read_file(dir.file("sim.csv")));
  for (const std::string& cell : split(lines[1234])) {
    if (cell.empty() || std::isalpha(static_cast<unsigned char>(cell[0]))) continue;
    const double value = std::stod(cell);
    EXPECT_EQ(io::format_number(value), cell);  // the shortest text that reads back as the value
    EXPECT_EQ(std::stod(io::format_number(value)), value);
  }
}

TEST(SimulateCommand, SameSeedGivesIdenticalFilesAndAnotherSeedDoesNot) {
  testing::TemporaryDirectory dir;
  for (const char* name : {"a.csv", "b.csv"})
    ASSERT_EQ(testing::run_cli("simulate --seed 11 --observer measured --out '" + dir.file(name) + "'").exit_code, 0);
  ASSERT_EQ(testing::run_cli("simulate --seed 12 --observer measured --out '" + dir.file("c.csv") + "'").exit_code, 0);
  const auto a = testing::read_file(dir.file("a.csv"));
  EXPECT_EQ(a, testing::read_file(dir.file("b.csv")));
  EXPECT_NE(a, testing::read_file(dir.file("c.csv")));
}

TEST(SimulateCommand, RefusalsLeaveNoOutputFile) {
  testing::TemporaryDirectory dir;
  const auto unknown_observer = testing::run_cli("simulate --observer oracle --out '" + dir.file("x.csv") + "'");
  EXPECT_EQ(unknown_observer.exit_code, 2);
  EXPECT_NE(unknown_observer.output.find("--observer"), std::string::npos);
  const auto missing_scenario = testing::run_cli("simulate --scenario nowhere.yaml --out '" + dir.file("x.csv") + "'");
  EXPECT_EQ(missing_scenario.exit_code, 2);
  EXPECT_NE(missing_scenario.output.find("nowhere.yaml"), std::string::npos);
  EXPECT_EQ(testing::run_cli("simulate").exit_code, 2);  // --out is required
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));     // not even a temporary file
  const auto unwritable = testing::run_cli("simulate --out '" + dir.file("no/such/dir/x.csv") + "'");
  EXPECT_EQ(unwritable.exit_code, 2);
}

}  // namespace
}  // namespace copterhealth

namespace copterhealth {
namespace {

TEST(EvaluateCommand, TheOldSpellingOfAnEstimatorIsAcceptedWithANote) {
  testing::TemporaryDirectory dir;
  const std::string short_flight = " --set duration=2";
  const auto old = testing::run_cli("simulate --observer modified-imm" + short_flight + " --out '" + dir.file("old.csv") + "'");
  ASSERT_EQ(old.exit_code, 0) << old.output;
  EXPECT_NE(old.output.find("note: 'modified-imm' is the old spelling of 'modified_imm'"), std::string::npos) << old.output;
  ASSERT_EQ(testing::run_cli("simulate --observer modified_imm" + short_flight + " --out '" + dir.file("new.csv") + "'").exit_code, 0);
  EXPECT_EQ(testing::read_file(dir.file("old.csv")), testing::read_file(dir.file("new.csv")));
  const auto evaluated = testing::run_cli("evaluate --input '" + dir.file("new.csv") + "' --estimator classic-imm" +
                                          short_flight + " --no-figures --out '" + dir.file("eval") + "'");
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.output;
  const auto metrics = nlohmann::json::parse(testing::read_file(dir.file("eval/metrics.json")));
  EXPECT_TRUE(metrics["estimators"].contains("classic_imm")) << metrics["estimators"].dump();
  EXPECT_EQ(nlohmann::json::parse(testing::read_file(dir.file("eval/summary.json")))["estimator"], "classic_imm");
}

TEST(EvaluateCommand, ASimulatedFlightWithTruthGetsTheMetricsOfRun) {
  // The modified IMM re-run offline on the flight it flew in the loop recognises exactly the
  // same statuses as in `run` (seed 1, the paper scenario's first 40 s, its first anomalies);
  // only the first steps' estimates differ (offline the filter starts at the first readings),
  // so the position error within 2% (1.3% over these 40 s, 0.1% over the whole 160 s).
  testing::TemporaryDirectory dir;
  const std::string first_40_s = " --set duration=40";
  ASSERT_EQ(testing::run_cli("simulate --observer modified_imm" + first_40_s + " --out '" + dir.file("sim.csv") + "'").exit_code, 0);
  const auto evaluated = testing::run_cli("evaluate --input '" + dir.file("sim.csv") + "' --estimator modified_imm" +
                                          first_40_s + " --out '" + dir.file("eval") + "'");
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.output;
  ASSERT_EQ(testing::run_cli("run --no-figures" + first_40_s + " --out '" + dir.file("run") + "'").exit_code, 0);
  const auto summary = nlohmann::json::parse(testing::read_file(dir.file("eval/summary.json")));
  const auto run = nlohmann::json::parse(testing::read_file(dir.file("run/metrics.json")))["estimators"]["modified_imm"];
  const auto& metrics = summary["metrics"];
  EXPECT_EQ(metrics["identification_accuracy"], run["identification_accuracy"]);
  EXPECT_EQ(metrics["confusion_matrix"], run["confusion_matrix"]);
  EXPECT_EQ(metrics["detection_delay"], run["detection_delay"]);
  const double rmse = run["position_rmse"].get<double>();
  EXPECT_NEAR(metrics["position_rmse"].get<double>(), rmse, 0.02 * rmse);
  EXPECT_EQ(summary["steps"], 4000);
  EXPECT_FALSE(metrics["detection_delay"].empty());
  EXPECT_GT(summary["realtime_margin"].get<double>(), 1.0);
  EXPECT_NE(evaluated.output.find("real-time margin"), std::string::npos);
  // run's metrics.json for the one estimator, its files at the top, and run's report.
  const auto metrics_json = nlohmann::json::parse(testing::read_file(dir.file("eval/metrics.json")));
  const auto& entry = metrics_json["estimators"]["modified_imm"];
  for (const auto& [key, value] : metrics.items()) EXPECT_EQ(entry[key], value) << key;
  EXPECT_EQ(entry["mean_H"], summary["mean_H"]);
  EXPECT_EQ(metrics_json["files"]["modified_imm"]["flight"], "flight.csv");
  const auto run_all = nlohmann::json::parse(testing::read_file(dir.file("run/metrics.json")));
  for (const char* key : {"eps", "region", "window", "intervals", "statuses", "T", "steps"})
    EXPECT_EQ(metrics_json[key], run_all[key]) << key;
  EXPECT_EQ(metrics_json["input"], "sim.csv");
  EXPECT_TRUE(std::filesystem::is_regular_file(dir.file("eval/scenario.yaml")));
  const bool drawn = std::filesystem::is_regular_file(dir.file("eval/report.html"));
  EXPECT_TRUE(drawn || evaluated.output.find("skipped") != std::string::npos) << evaluated.output;
  if (drawn) EXPECT_TRUE(std::filesystem::is_regular_file(dir.file("eval/figures/fig11_health_degree_modified_imm.png")));
}

}  // namespace
}  // namespace copterhealth
