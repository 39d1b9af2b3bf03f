// The files of the `imm` verb (io/linear_model_json.hpp): what model.json and z.csv accept,
// and every refusal with the field (and line, column) it names.
#include "copterhealth/io/linear_model_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {
namespace {

using nlohmann::json;

/// A valid two-mode model with n = 2, m = 1.
json valid_model() {
  return json::parse(R"({
    "dt": 0.5, "n": 2, "m": 1,
    "modes": [
      {"F": [[1, 0.5], [0, 1]], "H": [[1, 0]], "Q": [[0.01, 0.02], [0.02, 0.1]], "R": [[0.25]]},
      {"F": [[1, 0.5], [0, 1]], "H": [[1, 0]], "Q": [[0.5, 0.1], [0.1, 2]], "R": [[0.25]]}
    ],
    "transition": [[0.95, 0.05], [0.1, 0.9]],
    "x0": [0, 1], "P0": [[1, 0], [0, 0.5]], "mu0": [0.8, 0.2]
  })");
}

/// The message of the InputError that parsing `model` raises ("" if it parses).
std::string refusal(const json& model) {
  try {
    parse_linear_model_json(model.dump(), "model.json");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

std::string refusal_after(const std::function<void(json&)>& edit) {
  json model = valid_model();
  edit(model);
  return refusal(model);
}

TEST(LinearModelJson, ReadsAValidModel) {
  const LinearImmProblem problem = parse_linear_model_json(valid_model().dump(), "model.json");
  EXPECT_EQ(problem.dt, 0.5);
  EXPECT_EQ(problem.model.state_dim(), 2);
  EXPECT_EQ(problem.model.measurement_dim(), 1);
  EXPECT_EQ(problem.model.mode_count(), 2);
  EXPECT_EQ(problem.model.transition_jacobian(0, {}, {})(0, 1), 0.5);
  EXPECT_EQ(problem.model.process_noise(1)(1, 1), 2.0);
  EXPECT_EQ(problem.model.observation(1).R(0, 0), 0.25);
  EXPECT_FALSE(problem.model.observation(1).suspect.any());
  EXPECT_EQ(problem.transition(1, 0), 0.1);
  EXPECT_EQ(problem.x0[1], 1.0);
  EXPECT_EQ(problem.P0(1, 1), 0.5);
  EXPECT_EQ(problem.mu0[0], 0.8);
}

TEST(LinearModelJson, RefusesWrongShapes) {
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][0]["F"] = {{1, 0.5}}; }),
            "model.json: modes[0].F: expected a 2 x 2 matrix: an array of 2 rows, found an array of 1");
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][1]["H"] = {{1, 0, 0}}; }),
            "model.json: modes[1].H[0]: expected an array of 2 numbers, found an array of 3");
  EXPECT_EQ(refusal_after([](json& m) { m["transition"] = {{1.0}}; }),
            "model.json: transition: expected a 2 x 2 matrix: an array of 2 rows, found an array of 1");
  EXPECT_EQ(refusal_after([](json& m) { m["x0"] = {0, 1, 2}; }),
            "model.json: x0: expected an array of 2 numbers, found an array of 3");
  EXPECT_EQ(refusal_after([](json& m) { m["mu0"] = 1; }), "model.json: mu0: expected an array of 2 numbers, found number");
  EXPECT_EQ(refusal_after([](json& m) { m["modes"] = json::array(); }),
            "model.json: modes: expected a non-empty array of modes");
}

TEST(LinearModelJson, RefusesNonNumbersAndBadScalars) {
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][0]["R"][0][0] = "0.25"; }),
            "model.json: modes[0].R[0][0]: expected a number, found string");
  EXPECT_EQ(refusal_after([](json& m) { m["P0"][1][0] = nullptr; }),
            "model.json: P0[1][0]: expected a number, found null");
  EXPECT_EQ(refusal_after([](json& m) { m["n"] = 2.5; }), "model.json: n: expected a positive integer, found 2.5");
  EXPECT_EQ(refusal_after([](json& m) { m["m"] = 0; }), "model.json: m: expected a positive integer, found 0");
  EXPECT_EQ(refusal_after([](json& m) { m["dt"] = -1; }), "model.json: dt: must be positive");
  // A number beyond the range of a double.
  std::string text = valid_model().dump();
  text.replace(text.find("\"dt\":0.5"), 8, "\"dt\":1e400");
  try {
    parse_linear_model_json(text, "model.json");
    ADD_FAILURE() << "1e400 was accepted";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "model.json: JSON number overflow parsing '1e400'");
  }
}

TEST(LinearModelJson, RefusesCovariancesThatAreNotSymmetricOrNotPsd) {
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][1]["Q"][0][1] = 0.2; }),
            "model.json: modes[1].Q: not symmetric: [0][1] = 0.2 but [1][0] = 0.1");
  // Rounding-level asymmetry (a few ulps of the largest entry) is accepted.
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][1]["Q"][0][1] = 0.1 + 1e-16; }), "");
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][0]["R"] = {{-0.25}}; }),
            "model.json: modes[0].R: not positive semi-definite: smallest eigenvalue -0.25");
  EXPECT_EQ(refusal_after([](json& m) { m["P0"] = {{1, 0}, {0, -2}}; }),
            "model.json: P0: not positive semi-definite: smallest eigenvalue -2");
  // Singular but PSD is fine (a zero process noise, a perfectly known state).
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][0]["Q"] = {{0, 0}, {0, 0}}; }), "");
  EXPECT_EQ(refusal_after([](json& m) { m["P0"] = {{1, 1}, {1, 1}}; }), "");
}

TEST(LinearModelJson, RefusesTransitionRowsAndMu0ThatAreNotDistributions) {
  EXPECT_EQ(refusal_after([](json& m) { m["transition"][1] = {0.2, 0.9}; }),
            "model.json: transition[1]: sums to 1.1, not 1 (within 1e-9)");
  EXPECT_EQ(refusal_after([](json& m) { m["transition"][0] = {1.5, -0.5}; }),
            "model.json: transition[0][0]: not a probability: 1.5");
  EXPECT_EQ(refusal_after([](json& m) { m["mu0"] = {0.5, 0.4}; }), "model.json: mu0: sums to 0.9, not 1 (within 1e-9)");
  EXPECT_EQ(refusal_after([](json& m) { m["mu0"] = {-0.1, 1.1}; }), "model.json: mu0[0]: not a probability: -0.1");
  // Within 1e-9 of 1 is accepted (a decimal print of a distribution).
  EXPECT_EQ(refusal_after([](json& m) { m["transition"][0] = {0.95, 0.0500000004}; }), "");
}

TEST(LinearModelJson, RefusesUnknownMissingAndRepeatedKeys) {
  EXPECT_EQ(refusal_after([](json& m) { m["mode"] = 1; }), "model.json: mode: unknown key");
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][1]["G"] = 1; }), "model.json: modes[1].G: unknown key");
  EXPECT_EQ(refusal_after([](json& m) { m.erase("P0"); }), "model.json: P0: missing");
  EXPECT_EQ(refusal_after([](json& m) { m["modes"][0].erase("R"); }), "model.json: modes[0].R: missing");
  std::string text = valid_model().dump();
  text.insert(1, "\"dt\": 2, ");
  try {
    parse_linear_model_json(text, "model.json");
    ADD_FAILURE() << "a repeated key was accepted";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "model.json: dt: repeated key");
  }
}

TEST(LinearModelJson, SyntaxErrorNamesTheByteAndTheLine) {
  try {
    parse_linear_model_json("{\"dt\": 1,\n \"n\": 2,,\n}", "model.json");
    ADD_FAILURE() << "a syntax error was accepted";
  } catch (const InputError& error) {
    EXPECT_EQ(error.line(), 2);
    EXPECT_EQ(std::string(error.what()).rfind("model.json:2: JSON syntax error at byte 19: ", 0), 0u) << error.what();
  }
  EXPECT_THROW(parse_linear_model_json("[1, 2]", "model.json"), InputError);
  EXPECT_THROW(parse_linear_model_json("", "model.json"), InputError);
}

/// The InputError message of parsing `text` as z.csv with m = 2 ("" if it parses).
std::string csv_refusal(const std::string& text) {
  try {
    parse_measurement_csv(text, "z.csv", 2);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(MeasurementCsv, ReadsRowsWithMissingReadings) {
  const MeasurementSeries series =
      parse_measurement_csv("k,z0,z1\r\n1,0.5,-2e-3\n2,,1.25\n\n3,nan, NaN\n4,7,8\n", "z.csv", 2);
  ASSERT_EQ(series.steps, (std::vector<long>{1, 2, 3, 4}));
  EXPECT_EQ(series.values[0], Eigen::Vector2d(0.5, -2e-3));
  EXPECT_TRUE(std::isnan(series.values[1][0]));
  EXPECT_EQ(series.values[1][1], 1.25);
  EXPECT_TRUE(std::isnan(series.values[2][0]) && std::isnan(series.values[2][1]));
  EXPECT_EQ(series.values[3], Eigen::Vector2d(7.0, 8.0));
}

TEST(MeasurementCsv, RefusesBadHeadersRowsAndCells) {
  EXPECT_EQ(csv_refusal("k,z0\n1,2\n"),
            "z.csv:1: header: expected 3 columns k,z0,...,z1 (m = 2 from the model), found 2");
  EXPECT_EQ(csv_refusal("k,z0,y1\n"), "z.csv:1: column 3 (z1): expected header 'z1', found 'y1'");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1,2,3\n2,4\n"), "z.csv:3: column 3 (z1): missing: the row has 2 cells, the header 3");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1,2,3,4\n"), "z.csv:2: column 4: unexpected cell: the row has 4 cells, the header 3");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1,2,3\n2,x,3\n"), "z.csv:3: column 2 (z0): not a number: 'x'");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1,2,3.5.1\n"), "z.csv:2: column 3 (z1): not a number: '3.5.1'");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1.5,2,3\n"), "z.csv:2: column 1 (k): not an integer: '1.5'");
  EXPECT_EQ(csv_refusal("k,z0,z1\n1,inf,3\n"), "z.csv:2: column 2 (z0): not finite: 'inf'");
  EXPECT_EQ(csv_refusal(""), "z.csv: header: empty file: expected the header k,z0,...");
}

}  // namespace
}  // namespace copterhealth::io
