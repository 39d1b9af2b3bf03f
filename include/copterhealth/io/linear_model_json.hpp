// The files of the `imm` verb (docs/imm.md): the linear jump-Markov model (model.json), the
// measurements (z.csv) and the estimates (est.csv). Readers refuse bad input with an
// InputError naming the file, the line (when known) and the field at fault.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "copterhealth/hybrid/linear_model.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {

/// model.json: the model with its initial conditions.
struct LinearImmProblem {
  double dt = 0.0;  // [s] time between rows of z.csv; informative, the filter does not use it
  hybrid::LinearJumpMarkovModel model;
  Eigen::MatrixXd transition;  // Pi(0): transition(i, j) = P{next mode j | current mode i}
  Eigen::VectorXd x0;          // x(0): every mode starts here
  Eigen::MatrixXd P0;          // P(0)
  Eigen::VectorXd mu0;         // mu(0), summing to 1 within 1e-9
};

/// Parse and validate model.json
///   {"dt": number > 0, "n": int >= 1, "m": int >= 1,
///    "modes": [{"F": n x n, "H": m x n, "Q": n x n, "R": m x m}, ...],
///    "transition": r x r, "x0": [n], "P0": n x n, "mu0": [r]}
/// (matrices as arrays of rows). Refused: syntax errors (with byte offset and line), missing,
/// unknown or repeated keys, wrong shapes, non-numbers, Q, R, P0 not symmetric or not positive
/// semi-definite, transition entries outside [0, 1] or rows not summing to 1 within 1e-9, mu0
/// negative or not summing to 1 within 1e-9. `source` names the text in messages.
LinearImmProblem parse_linear_model_json(std::string_view text, const std::string& source);
LinearImmProblem read_linear_model_json(const std::string& path);

/// z.csv: header `k,z0,...,z{m-1}`, then one row per step. An empty cell or "nan" is a missing
/// reading (NaN). Refused: a wrong header, a row with the wrong number of cells, a k that is not
/// an integer or does not increase, a cell that is not a number, an infinite value, no rows.
struct MeasurementSeries {
  std::vector<long> steps;              // the k column, as read
  std::vector<Eigen::VectorXd> values;  // z(k), NaN where there is no reading
};
MeasurementSeries parse_measurement_csv(std::string_view text, const std::string& source,
                                        int measurement_dim);
MeasurementSeries read_measurement_csv(const std::string& path, int measurement_dim);

/// est.csv: header `k,mu_0..mu_{r-1},x_0..x_{n-1},Pdiag_0..Pdiag_{n-1}`, one row per step, numbers
/// printed shortest round-trip exact. Written under a temporary name and renamed by commit(),
/// so an interrupted run never leaves a complete-looking file.
class EstimateCsvWriter {
 public:
  EstimateCsvWriter(const std::filesystem::path& path, int mode_count, int state_dim);
  void write_row(long k, const Eigen::VectorXd& mode_probabilities, const Eigen::VectorXd& mean,
                 const Eigen::MatrixXd& covariance);
  void commit() { file_.commit(); }

 private:
  AtomicOutputFile file_;
};

}  // namespace copterhealth::io
