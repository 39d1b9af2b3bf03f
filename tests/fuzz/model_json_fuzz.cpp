// libFuzzer target: model.json of the `imm` verb (io/linear_model_json.hpp).
#include <cmath>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/linear_model_json.hpp"
#include "fuzz_support.hpp"

void copterhealth::fuzz::model_json(std::string_view text) {
  try {
    const io::LinearImmProblem problem = io::parse_linear_model_json(text, "fuzz-model.json");
    // What the reader promises: consistent shapes, normalised initial probabilities.
    const auto r = problem.mu0.size();
    check(problem.model.mode_count() == r, "mode count differs from mu0");
    check(problem.transition.rows() == r && problem.transition.cols() == r, "transition not r x r");
    check(problem.x0.size() == problem.model.state_dim(), "x0 of the wrong size");
    check(problem.P0.rows() == problem.x0.size() && problem.P0.cols() == problem.x0.size(), "P0 of the wrong size");
    check(std::abs(problem.mu0.sum() - 1.0) <= 1e-9, "mu0 does not sum to 1");
  } catch (const InputError&) {
  }
}

COPTERHEALTH_FUZZ_ENTRY(copterhealth::fuzz::model_json)
