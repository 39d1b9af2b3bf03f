#include "copterhealth/io/linear_model_json.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <set>
#include <string>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/json_input.hpp"

namespace copterhealth::io {
namespace {

using nlohmann::json;

// Tolerances of the model checks. Rows of Pi and mu0 may carry the rounding of a decimal
// print (1e-9, as docs/imm.md states). Q, R, P0 written from floating-point products can be
// asymmetric, or have eigenvalues below zero, by a few ulps of their largest entry; 1e-10 of
// that scale accepts such rounding and refuses any real asymmetry or negative variance.
constexpr double kProbabilitySumTolerance = 1e-9;
constexpr double kCovarianceRelativeTolerance = 1e-10;

std::string indexed(const std::string& field, Eigen::Index i) { return field + "[" + std::to_string(i) + "]"; }

/// The checks of model.json. Every refusal names the field.
class ModelValidator {
 public:
  explicit ModelValidator(const std::string& source) : source_(source) {}

  [[noreturn]] void refuse(const std::string& field, const std::string& message) const {
    throw InputError(source_, 0, field, message);
  }

  void require_keys(const json& object, const std::string& field,
                    std::initializer_list<const char*> keys) const {
    if (!object.is_object()) refuse(field, "expected a JSON object");
    for (const auto& item : object.items()) {  // no structured binding: clang 14 cannot capture one
      const std::string& key = item.key();
      if (std::none_of(keys.begin(), keys.end(), [&](const char* known) { return key == known; }))
        refuse(field.empty() ? key : field + "." + key, "unknown key");
    }
    for (const char* key : keys)
      if (!object.contains(key)) refuse(field.empty() ? key : field + "." + key, "missing");
  }

  /// JSON has no NaN or infinity, and the parser refuses numbers beyond the range of a double,
  /// so every number is finite.
  double number(const json& value, const std::string& field) const {
    if (!value.is_number()) refuse(field, "expected a number, found " + std::string(value.type_name()));
    return value.get<double>();
  }

  int positive_integer(const json& value, const std::string& field) const {
    if (!value.is_number_integer() || value.get<long long>() < 1 || value.get<long long>() > 1'000'000)
      refuse(field, "expected a positive integer, found " + value.dump());
    return value.get<int>();
  }

  Eigen::VectorXd vector(const json& value, const std::string& field, Eigen::Index size) const {
    if (!value.is_array() || static_cast<Eigen::Index>(value.size()) != size)
      refuse(field, "expected an array of " + std::to_string(size) + " numbers" + found(value));
    Eigen::VectorXd result(size);
    for (Eigen::Index i = 0; i < size; ++i) result[i] = number(value[static_cast<std::size_t>(i)], indexed(field, i));
    return result;
  }

  Eigen::MatrixXd matrix(const json& value, const std::string& field, Eigen::Index rows,
                         Eigen::Index cols) const {
    const std::string shape = std::to_string(rows) + " x " + std::to_string(cols);
    if (!value.is_array() || static_cast<Eigen::Index>(value.size()) != rows)
      refuse(field, "expected a " + shape + " matrix: an array of " + std::to_string(rows) + " rows" +
                        found(value));
    Eigen::MatrixXd result(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
      result.row(i) = vector(value[static_cast<std::size_t>(i)], indexed(field, i), cols).transpose();
    return result;
  }

  /// A covariance: symmetric (then exactly symmetrised) and positive semi-definite.
  Eigen::MatrixXd covariance(const json& value, const std::string& field, Eigen::Index size) const {
    Eigen::MatrixXd A = matrix(value, field, size, size);
    const double scale = A.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < size; ++i)
      for (Eigen::Index j = i + 1; j < size; ++j)
        if (std::abs(A(i, j) - A(j, i)) > kCovarianceRelativeTolerance * scale)
          refuse(field, "not symmetric: [" + std::to_string(i) + "][" + std::to_string(j) + "] = " +
                            format_number(A(i, j)) + " but [" + std::to_string(j) + "][" +
                            std::to_string(i) + "] = " + format_number(A(j, i)));
    A = 0.5 * (A + A.transpose()).eval();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(A, Eigen::EigenvaluesOnly);
    const double smallest = eigen.eigenvalues().minCoeff();
    if (smallest < -kCovarianceRelativeTolerance * scale)
      refuse(field, "not positive semi-definite: smallest eigenvalue " + format_number(smallest));
    return A;
  }

  /// Non-negative entries summing to 1 within kProbabilitySumTolerance.
  void check_distribution(const Eigen::VectorXd& p, const std::string& field) const {
    for (Eigen::Index i = 0; i < p.size(); ++i)
      if (p[i] < 0.0 || p[i] > 1.0) refuse(indexed(field, i), "not a probability: " + format_number(p[i]));
    if (std::abs(p.sum() - 1.0) > kProbabilitySumTolerance)
      refuse(field, "sums to " + format_number(p.sum()) + ", not 1 (within 1e-9)");
  }

 private:
  static std::string found(const json& value) {
    if (value.is_array()) return ", found an array of " + std::to_string(value.size());
    return ", found " + std::string(value.type_name());
  }

  const std::string& source_;
};


std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  return text.substr(first, text.find_last_not_of(" \t\r") - first + 1);
}

std::vector<std::string_view> split_cells(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return cells;
    start = comma + 1;
  }
}

std::string column_name(int column, int measurement_dim) {
  std::string name = "column " + std::to_string(column + 1);
  if (column == 0) return name + " (k)";
  if (column <= measurement_dim) return name + " (z" + std::to_string(column - 1) + ")";
  return name;
}

}  // namespace

LinearImmProblem parse_linear_model_json(std::string_view text, const std::string& source) {
  const json document = parse_json_document(text, source);
  const ModelValidator check(source);
  check.require_keys(document, "", {"dt", "n", "m", "modes", "transition", "x0", "P0", "mu0"});

  const double dt = check.number(document.at("dt"), "dt");
  if (!(dt > 0.0)) check.refuse("dt", "must be positive");
  const int n = check.positive_integer(document.at("n"), "n");
  const int m = check.positive_integer(document.at("m"), "m");

  const json& modes_json = document.at("modes");
  if (!modes_json.is_array() || modes_json.empty()) check.refuse("modes", "expected a non-empty array of modes");
  std::vector<hybrid::LinearJumpMarkovModel::Mode> modes;
  for (std::size_t j = 0; j < modes_json.size(); ++j) {
    const std::string field = indexed("modes", static_cast<Eigen::Index>(j));
    const json& mode = modes_json[j];
    check.require_keys(mode, field, {"F", "H", "Q", "R"});
    modes.push_back({check.matrix(mode.at("F"), field + ".F", n, n), check.matrix(mode.at("H"), field + ".H", m, n),
                     check.covariance(mode.at("Q"), field + ".Q", n), check.covariance(mode.at("R"), field + ".R", m)});
  }
  const auto r = static_cast<Eigen::Index>(modes.size());

  Eigen::MatrixXd transition = check.matrix(document.at("transition"), "transition", r, r);
  for (Eigen::Index i = 0; i < r; ++i)
    check.check_distribution(transition.row(i).transpose(), indexed("transition", i));
  Eigen::VectorXd x0 = check.vector(document.at("x0"), "x0", n);
  Eigen::MatrixXd P0 = check.covariance(document.at("P0"), "P0", n);
  Eigen::VectorXd mu0 = check.vector(document.at("mu0"), "mu0", r);
  check.check_distribution(mu0, "mu0");

  return {dt, hybrid::LinearJumpMarkovModel(modes), std::move(transition), std::move(x0), std::move(P0),
          std::move(mu0)};
}

LinearImmProblem read_linear_model_json(const std::string& path) {
  return parse_linear_model_json(read_text_file(path, kSettingsFileLimit), path);
}

MeasurementSeries parse_measurement_csv(std::string_view text, const std::string& source, int measurement_dim) {
  const int columns = measurement_dim + 1;
  MeasurementSeries series;
  long line_number = 0;
  bool header_seen = false;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view line = trim(text.substr(start, end - start));
    start = end + 1;
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string_view> cells = split_cells(line);

    if (!header_seen) {
      if (static_cast<int>(cells.size()) != columns)
        throw InputError(source, line_number, "header",
                         "expected " + std::to_string(columns) + " columns k,z0,...,z" +
                             std::to_string(measurement_dim - 1) + " (m = " + std::to_string(measurement_dim) +
                             " from the model), found " + std::to_string(cells.size()));
      for (int c = 0; c < columns; ++c) {
        const std::string expected = c == 0 ? std::string("k") : std::string("z").append(std::to_string(c - 1));
        if (cells[static_cast<std::size_t>(c)] != expected)
          throw InputError(source, line_number, column_name(c, measurement_dim),
                           "expected header '" + expected + "', found '" +
                               std::string(cells[static_cast<std::size_t>(c)]) + "'");
      }
      header_seen = true;
      continue;
    }

    if (static_cast<int>(cells.size()) < columns)
      throw InputError(source, line_number, column_name(static_cast<int>(cells.size()), measurement_dim),
                       "missing: the row has " + std::to_string(cells.size()) + " cells, the header " +
                           std::to_string(columns));
    if (static_cast<int>(cells.size()) > columns)
      throw InputError(source, line_number, column_name(columns, measurement_dim),
                       "unexpected cell: the row has " + std::to_string(cells.size()) + " cells, the header " +
                           std::to_string(columns));

    long k = 0;
    const std::string_view k_cell = cells.front();
    if (const auto [end_k, error] = std::from_chars(k_cell.data(), k_cell.data() + k_cell.size(), k);
        error != std::errc() || end_k != k_cell.data() + k_cell.size())
      throw InputError(source, line_number, column_name(0, measurement_dim),
                       "not an integer: '" + std::string(k_cell) + "'");

    Eigen::VectorXd z(measurement_dim);
    for (int c = 1; c < columns; ++c) {
      const std::string_view cell = cells[static_cast<std::size_t>(c)];
      double value = std::numeric_limits<double>::quiet_NaN();  // empty cell: no reading
      if (!cell.empty()) {
        const auto [end_value, error] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
        if (error != std::errc() || end_value != cell.data() + cell.size())
          throw InputError(source, line_number, column_name(c, measurement_dim),
                           "not a number: '" + std::string(cell) + "'");
        if (std::isinf(value))  // "nan" reads as NaN: no reading; infinity is refused
          throw InputError(source, line_number, column_name(c, measurement_dim),
                           "not finite: '" + std::string(cell) + "'");
      }
      z[c - 1] = value;
    }
    if (!series.steps.empty() && k <= series.steps.back())
      throw InputError(source, line_number, column_name(0, measurement_dim),
                       "does not increase (previous row: " + std::to_string(series.steps.back()) + ")");
    series.steps.push_back(k);
    series.values.push_back(std::move(z));
  }
  if (!header_seen) throw InputError(source, 0, "header", "empty file: expected the header k,z0,...");
  if (series.steps.empty()) throw InputError(source, line_number + 1, "", "no data rows after the header");
  return series;
}

MeasurementSeries read_measurement_csv(const std::string& path, int measurement_dim) {
  return parse_measurement_csv(read_text_file(path), path, measurement_dim);
}

EstimateCsvWriter::EstimateCsvWriter(const std::filesystem::path& path, int mode_count, int state_dim)
    : file_(path) {
  std::ostream& out = file_.stream();
  out << "k";
  for (int j = 0; j < mode_count; ++j) out << ",mu_" << j;
  for (int i = 0; i < state_dim; ++i) out << ",x_" << i;
  for (int i = 0; i < state_dim; ++i) out << ",Pdiag_" << i;
  out << '\n';
}

void EstimateCsvWriter::write_row(long k, const Eigen::VectorXd& mode_probabilities, const Eigen::VectorXd& mean,
                                  const Eigen::MatrixXd& covariance) {
  CsvLine line(file_.stream());
  line << k;
  for (Eigen::Index j = 0; j < mode_probabilities.size(); ++j) line << ',' << mode_probabilities[j];
  for (Eigen::Index i = 0; i < mean.size(); ++i) line << ',' << mean[i];
  for (Eigen::Index i = 0; i < mean.size(); ++i) line << ',' << covariance(i, i);
  line << '\n';
}

}  // namespace copterhealth::io
