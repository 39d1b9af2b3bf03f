// `copterhealth imm --model model.json --measurements z.csv --out est.csv [--variant classic|modified]`:
// the IMM on a linear jump-Markov model (docs/imm.md). x0 is at time 0; row k of z.csv is
// processed by one full cycle (mixing, mode-matched predict, update with z[k], mode
// probabilities, fusion), and row k of est.csv is the fused posterior after z[k].
#include <memory>
#include <string>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/hybrid/linear_model.hpp"
#include "copterhealth/io/linear_model_json.hpp"

namespace copterhealth::cli {
namespace {

struct ImmArguments {
  std::string model;
  std::string measurements;
  std::string out;
  std::string variant = "classic";
};

int run_imm(const ImmArguments& arguments) {
  const io::LinearImmProblem problem = io::read_linear_model_json(arguments.model);
  const io::MeasurementSeries series =
      io::read_measurement_csv(arguments.measurements, problem.model.measurement_dim());

  // A linear model has no suspect rows, so every observation policy gives the same update and
  // the same full-Gaussian likelihood; drop is the paper's and the cheapest.
  const hybrid::ImmOptions options = arguments.variant == "modified"
                                         ? hybrid::modified_imm_options(hybrid::ObservationPolicy::drop)
                                         : hybrid::classic_imm_options(hybrid::ObservationPolicy::drop);
  hybrid::Imm<hybrid::LinearJumpMarkovModel> imm(problem.model, options, problem.transition, problem.mu0,
                                                 problem.x0, problem.P0);

  io::EstimateCsvWriter out(arguments.out, imm.mode_count(), problem.model.state_dim());
  for (std::size_t row = 0; row < series.values.size(); ++row) {
    const hybrid::FilterStatus status = imm.step(hybrid::NoInput{}, series.values[row]);
    if (status != hybrid::FilterStatus::ok)
      throw NumericalError("imm: " + arguments.measurements + ": step k = " + std::to_string(series.steps[row]) +
                           ": " + std::string(hybrid::to_string(status)));
    out.write_row(series.steps[row], imm.mode_probabilities(), imm.mean(), imm.covariance());
  }
  out.commit();
  return kExitOk;
}

}  // namespace

void add_imm_command(CLI::App& app, Action& action) {
  auto arguments = std::make_shared<ImmArguments>();
  CLI::App* imm = app.add_subcommand("imm", "Run the IMM on a linear jump-Markov model (docs/imm.md)");
  imm->add_option("--model", arguments->model, "model.json: modes, transition matrix, x0, P0, mu0")->required();
  imm->add_option("--measurements", arguments->measurements, "z.csv: header k,z0,...,z{m-1}; empty or nan = no reading")
      ->required();
  imm->add_option("--out", arguments->out, "est.csv: k, mode probabilities, fused mean, diagonal of fused P")
      ->required();
  imm->add_option("--variant", arguments->variant,
                  "classic (Table 2) or modified (Table 3: mixed-no-spread covariance, relabelled Pi)")
      ->check(CLI::IsMember({"classic", "modified"}))
      ->capture_default_str();
  imm->callback([&action, arguments] { action = [arguments] { return run_imm(*arguments); }; });
}

}  // namespace copterhealth::cli
