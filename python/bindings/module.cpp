// The Python module `copterhealth` (docs/python.md): NumPy arrays in and out. Like the CLI it
// only wires library pieces (scenario loading, the simulator, the recorded-flight estimator, the
// mixture validation and health degree, the ULog reader); errors are the library's, with the
// CLI's messages: InputError -> copterhealth.InputError (a ValueError), NumericalError ->
// copterhealth.NumericalError (a RuntimeError).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/estimators.hpp"
#include "copterhealth/evaluation/log_evaluation.hpp"
#include "copterhealth/evaluation/recorded_steps.hpp"
#include "copterhealth/health/region_probability.hpp"
#include "copterhealth/hybrid/imm.hpp"
#include "copterhealth/hybrid/linear_model.hpp"
#include "copterhealth/io/fieldtest_json.hpp"
#include "copterhealth/io/linear_model_json.hpp"
#include "copterhealth/io/dataflash.hpp"
#include "copterhealth/io/flight_file.hpp"
#include "copterhealth/io/log_flight_csv.hpp"
#include "copterhealth/io/mixture_json.hpp"
#include "copterhealth/io/scenario_file.hpp"
#include "copterhealth/io/ulog.hpp"
#include "copterhealth/io/ulog_injection.hpp"
#include "copterhealth/multicopter/simulator.hpp"

namespace py = pybind11;

namespace copterhealth::python {
namespace {

using multicopter::kHealthStatusCount;
using multicopter::kInputDim;
using multicopter::kStateDim;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A str or an os.PathLike as text.
std::string path_text(const py::handle& value) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  return py::module_::import("os").attr("fspath")(value).cast<std::string>();
}

/// Overrides as a mapping {"estimator.policy": "drop", "health.eps": 0.2} (values that are not
/// text are written as YAML: Python's str(), booleans as true/false) or as "KEY=VALUE" strings.
std::vector<multicopter::ScenarioOverride> overrides_of(const py::object& overrides) {
  std::vector<multicopter::ScenarioOverride> result;
  if (overrides.is_none()) return result;
  if (py::isinstance<py::dict>(overrides)) {
    for (const auto& [key, value] : overrides.cast<py::dict>()) {
      std::string text;
      if (py::isinstance<py::str>(value)) text = value.cast<std::string>();
      else if (py::isinstance<py::bool_>(value)) text = value.cast<bool>() ? "true" : "false";
      else text = py::str(value).cast<std::string>();
      result.push_back({py::str(key).cast<std::string>(), text});
    }
    return result;
  }
  for (const auto& item : overrides) result.push_back(multicopter::parse_override(py::str(item).cast<std::string>(), "overrides"));
  return result;
}

/// The scenario `scenario` names (None: the paper's), with the overrides.
multicopter::Scenario load_scenario(const py::object& scenario, const py::object& overrides) {
  return io::load_scenario(scenario.is_none() ? "paper" : path_text(scenario), overrides_of(overrides));
}

/// A C-contiguous float64 array of rows x columns from `values` (copied).
py::array_t<double> matrix_array(const std::vector<double>& values, std::size_t columns) {
  const std::size_t rows = columns == 0 ? 0 : values.size() / columns;
  py::array_t<double> out({rows, columns});
  if (!values.empty()) std::memcpy(out.mutable_data(), values.data(), values.size() * sizeof(double));
  return out;
}
template <class T>
py::array_t<T> vector_array(const std::vector<T>& values) {
  py::array_t<T> out(values.size());
  if (!values.empty()) std::memcpy(out.mutable_data(), values.data(), values.size() * sizeof(T));
  return out;
}

std::string shape_text(const py::array& array) {
  std::string text = "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) text += (i ? ", " : "") + std::to_string(array.shape(i));
  return text + (array.ndim() == 1 ? ",)" : ")");
}

/// An estimator or observer argument in its one spelling; an old one ("modified-imm") is
/// accepted with a DeprecationWarning.
std::string estimator_argument(const std::string& name) {
  if (!evaluation::is_old_estimator_spelling(name)) return name;
  const std::string canonical = evaluation::estimator_name(name);
  const std::string message = "'" + name + "' is the old spelling of '" + canonical + "' (still accepted)";
  if (PyErr_WarnEx(PyExc_DeprecationWarning, message.c_str(), 2) != 0) throw py::error_already_set();
  return canonical;
}

// ---------------------------------------------------------------------------------------------
// simulate

py::dict simulate(const py::object& scenario_name, std::optional<std::uint64_t> seed, const std::string& observer_name,
                  const py::object& overrides) {
  const multicopter::Scenario scenario = load_scenario(scenario_name, overrides);
  const auto observer = evaluation::observer_for(estimator_argument(observer_name), scenario);
  std::vector<double> t, x_true, u, y, pM;
  std::vector<std::int64_t> mode_true;
  const auto steps = static_cast<std::size_t>(std::max(0L, scenario.step_count()));
  t.reserve(steps);
  x_true.reserve(steps * kStateDim);
  u.reserve(steps * kInputDim);
  y.reserve(steps * kStateDim);
  pM.reserve(steps * 3);
  mode_true.reserve(steps);
  {
    py::gil_scoped_release release;
    multicopter::simulate(scenario, seed.value_or(scenario.seed), *observer,
                          [&](const multicopter::StepRecord& step, const multicopter::Observer&) {
                            t.push_back(step.t);
                            x_true.insert(x_true.end(), step.truth.data(), step.truth.data() + kStateDim);
                            u.insert(u.end(), step.u.data(), step.u.data() + kInputDim);
                            y.insert(y.end(), step.y.data(), step.y.data() + kStateDim);
                            pM.insert(pM.end(), step.mission->position.data(), step.mission->position.data() + 3);
                            mode_true.push_back(static_cast<std::int64_t>(step.mode_true));
                          });
  }
  py::dict out;
  out["t"] = vector_array(t);
  out["x_true"] = matrix_array(x_true, kStateDim);
  out["u"] = matrix_array(u, kInputDim);
  out["y"] = matrix_array(y, kStateDim);
  out["mode_true"] = vector_array(mode_true);
  out["pM"] = matrix_array(pM, 3);
  return out;
}

// ---------------------------------------------------------------------------------------------
// evaluate

/// One row of the H_pred array: H_N for each of `horizons` horizons, NaN where `forecast` has none.
void append_prediction(std::vector<double>& H_pred, const health::Forecast& forecast, std::size_t horizons) {
  for (std::size_t h = 0; h < horizons; ++h)
    H_pred.push_back(static_cast<int>(h) < forecast.count ? forecast.H[h] : std::nan(""));
}

/// The estimator's outputs, step by step.
struct EvaluationColumns {
  std::vector<double> t, x_est, mu, H, H_threshold, H_pred;
  std::vector<std::int64_t> mode_id;
  std::vector<double> horizons;  // of the H_pred columns [s]

  void add(const multicopter::StepRecord& step, const multicopter::EstimateSnapshot& estimate,
           const evaluation::HealthOfStep& health) {
    t.push_back(step.t);
    x_est.insert(x_est.end(), estimate.mean.data(), estimate.mean.data() + kStateDim);
    for (int j = 0; j < kHealthStatusCount; ++j)
      mu.push_back(estimate.statuses ? estimate.statuses->probabilities[j] : std::nan(""));
    mode_id.push_back(estimate.statuses ? estimate.statuses->recognised : -1);
    H.push_back(health.H);
    H_threshold.push_back(health.H_threshold);
    append_prediction(H_pred, health.H_pred, horizons.size());
  }
  py::dict to_dict() const {
    py::dict out;
    out["t"] = vector_array(t);
    out["x_est"] = matrix_array(x_est, kStateDim);
    out["mu"] = matrix_array(mu, kHealthStatusCount);
    out["mode_id"] = vector_array(mode_id);
    out["H"] = vector_array(H);
    out["H_threshold"] = vector_array(H_threshold);
    if (!horizons.empty()) {
      out["H_pred"] = matrix_array(H_pred, horizons.size());
      out["horizons"] = vector_array(horizons);
    }
    return out;
  }
};

/// The rules of recorded steps (evaluation::RecordedStepRules, which RecordedFlightCsv applies to
/// a CSV row) applied to arrays: `source` and `row` (0-based) name the place in messages, e.g.
/// "data: u[17]: ...".
struct StepChecks {
  std::string source;
  evaluation::RecordedStepRules rules;

  void check(const std::string& key, std::optional<std::size_t> row, const std::optional<std::string>& problem) const {
    if (problem) throw InputError(source, 0, row ? key + "[" + std::to_string(*row) + "]" : key, *problem);
  }
  template <class Values, class Rule>
  void each(const Values& values, Rule rule, const std::string& key, std::optional<std::size_t> row) const {
    for (Eigen::Index i = 0; i < values.size(); ++i) check(key, row, rule(values[i]));
  }
};

/// An array of `rows` x `columns` (columns 0: a vector of `rows`), or InputError naming the key.
DoubleArray required_array(const py::dict& data, const std::string& source, const char* key, py::ssize_t rows,
                           py::ssize_t columns) {
  if (!data.contains(key)) throw InputError(source, 0, key, "missing");
  const DoubleArray array = DoubleArray::ensure(data[key]);  // empty (error cleared) if not convertible
  if (!array) throw InputError(source, 0, key, "expected an array of numbers");
  const bool ok = columns == 0 ? array.ndim() == 1 && (rows < 0 || array.shape(0) == rows)
                               : array.ndim() == 2 && (rows < 0 || array.shape(0) == rows) && array.shape(1) == columns;
  if (!ok) {
    const std::string n = rows < 0 ? "N" : std::to_string(rows);
    throw InputError(source, 0, key,
                     "expected shape " + (columns == 0 ? "(" + n + ",)" : "(" + n + ", " + std::to_string(columns) + ")") +
                         ", got " + shape_text(array));
  }
  return array;
}

py::dict evaluate_arrays(const py::dict& data, evaluation::RecordedStepEstimator* estimator,
                         const multicopter::Scenario& scenario, const std::string& estimator_name) {
  const std::string source = "data";
  const DoubleArray t = required_array(data, source, "t", -1, 0);
  const py::ssize_t n = t.shape(0);
  if (n == 0) throw InputError(source, 0, "t", "no steps");
  const DoubleArray u = required_array(data, source, "u", n, kInputDim);
  const DoubleArray y = required_array(data, source, "y", n, kStateDim);
  const bool with_truth = data.contains("mode_true") && data.contains("x_true");
  std::optional<DoubleArray> mode_true, x_true, pM, k;  // (a default array_t is an empty array, not none)
  if (with_truth) {
    mode_true = required_array(data, source, "mode_true", n, 0);
    x_true = required_array(data, source, "x_true", n, kStateDim);
  }
  if (data.contains("pM")) pM = required_array(data, source, "pM", n, 3);
  if (data.contains("k")) k = required_array(data, source, "k", n, 0);

  std::optional<evaluation::RecordedStepEstimator> with_truth_estimator;
  if (with_truth) estimator = &with_truth_estimator.emplace(scenario, estimator_name, true);
  EvaluationColumns columns;
  columns.horizons = scenario.health.forecast.horizons;
  StepChecks checks{source, {}};
  using Rules = evaluation::RecordedStepRules;
  {
  py::gil_scoped_release release;  // the arrays are held by this frame; no Python object is touched here
  multicopter::StepRecord step;
  multicopter::MissionPoint mission;
  for (py::ssize_t r = 0; r < n; ++r) {
    const auto row = static_cast<std::size_t>(r);
    step.t = t.data()[r];
    checks.check("t", row, checks.rules.time(step.t));
    step.k = r + 1;
    if (k) {
      const double value = k->data()[r];
      checks.check("k", row, Rules::step_index(value));
      step.k = static_cast<long>(value);
    }
    step.u = Eigen::Map<const multicopter::Input>(u.data() + r * kInputDim);
    checks.each(step.u, Rules::input, "u", row);
    step.y = Eigen::Map<const multicopter::State>(y.data() + r * kStateDim);
    step.anomaly = nullptr;
    step.mode_true = multicopter::HealthStatus::healthy;
    if (with_truth) {
      const double mode = mode_true->data()[r];
      checks.check("mode_true", row, Rules::status(mode));
      step.mode_true = static_cast<multicopter::HealthStatus>(static_cast<int>(mode));
      step.truth = Eigen::Map<const multicopter::State>(x_true->data() + r * kStateDim);
      checks.each(step.truth, Rules::truth, "x_true", row);
    } else {
      step.truth.setConstant(std::nan(""));
    }
    mission = scenario.mission_at(step.t);
    if (pM) {
      mission.position = Eigen::Map<const Vector3>(pM->data() + r * 3);
      checks.each(mission.position, Rules::mission, "pM", row);
    }
    step.mission = &mission;
    const auto health = estimator->add(step);
    columns.add(step, estimator->estimate(), health);
  }
  }
  return columns.to_dict();
}

/// A real log (ULog or DataFlash) through the IMU-driven log model (docs/real-flights.md), as
/// `evaluate --input FLIGHT.ulg` does: x_est holds that model's 12 states (position, velocity,
/// Euler angles, accelerometer bias), not the paper model's; `overrides` are log settings.
py::dict evaluate_log(const std::string& path, const std::string& compass, const std::string& estimator_name,
                      const std::vector<multicopter::ScenarioOverride>& overrides) {
  // The settings are checked before the log is read, as the CLI does.
  evaluation::LogEvaluationSettings settings;
  settings.imm = evaluation::log_estimator_options(estimator_name);
  for (const auto& setting : overrides) io::apply_log_setting(settings, setting.key, setting.value);
  std::vector<double> t, x_est, mu, H, H_threshold, position_std, pM, y, test_ratio, px4_position, H_pred;
  std::vector<std::int64_t> mode_id;
  const std::vector<double>& horizons = settings.forecast.horizons;
  py::list pM_source;
  std::vector<std::string> sources;
  evaluation::LogEvaluation evaluation;
  {
    py::gil_scoped_release release;
    const io::OpenedFlight opened = io::open_recorded_flight(path, {compass});
    evaluation = evaluation::evaluate_recorded_flight(opened.log(), settings, [&](const evaluation::LogStep& step) {
      t.push_back(step.t);
      x_est.insert(x_est.end(), step.mean.data(), step.mean.data() + step.mean.size());
      mu.insert(mu.end(), step.mu.begin(), step.mu.end());
      mode_id.push_back(step.mode_id);
      H.push_back(step.H);
      H_threshold.push_back(step.H_threshold);
      append_prediction(H_pred, step.H_pred, horizons.size());
      position_std.insert(position_std.end(), step.position_std.data(), step.position_std.data() + 3);
      pM.insert(pM.end(), step.reference.data(), step.reference.data() + 3);
      sources.push_back(step.reference_source);
      y.insert(y.end(), step.y.begin(), step.y.end());
      test_ratio.insert(test_ratio.end(), step.test_ratio.begin(), step.test_ratio.end());
      px4_position.insert(px4_position.end(), step.autopilot_position.data(), step.autopilot_position.data() + 3);
    });
  }
  for (const auto& source : sources) pM_source.append(source);
  py::dict out;
  out["t"] = vector_array(t);
  out["x_est"] = matrix_array(x_est, static_cast<std::size_t>(multicopter::ImuModel::kStateDim));
  out["mu"] = matrix_array(mu, kHealthStatusCount);
  out["mode_id"] = vector_array(mode_id);
  out["H"] = vector_array(H);
  out["H_threshold"] = vector_array(H_threshold);
  if (!horizons.empty()) {
    out["H_pred"] = matrix_array(H_pred, horizons.size());
    out["horizons"] = vector_array(horizons);
  }
  // What else flight.csv and summary.json of the CLI hold (docs/formats.md).
  out["position_std"] = matrix_array(position_std, 3);
  out["pM"] = matrix_array(pM, 3);
  out["pM_source"] = pM_source;
  out["y"] = matrix_array(y, static_cast<std::size_t>(multicopter::imu::kMeasurementDim));
  out["test_ratio"] = matrix_array(test_ratio, evaluation::kTestRatioGroups.size());
  py::list ratio_names;
  for (const auto& group : evaluation::kTestRatioGroups) ratio_names.append(std::string(group.name));
  out["test_ratio_names"] = ratio_names;
  out["px4_position"] = matrix_array(px4_position, 3);
  nlohmann::json summary = io::to_json(evaluation.summary, settings);
  summary["input"] = std::filesystem::path(path).filename().string();
  summary["estimator"] = estimator_name;
  out["summary"] = py::module_::import("json").attr("loads")(summary.dump());
  return out;
}

py::dict evaluate_steps(io::RecordedFlightCsv& flight, const std::string& path, const multicopter::Scenario& scenario,
                        const std::string& estimator_name) {
  EvaluationColumns columns;
  columns.horizons = scenario.health.forecast.horizons;
  {
    py::gil_scoped_release release;
    evaluation::RecordedStepEstimator estimator(scenario, estimator_name, flight.has_truth());
    multicopter::StepRecord step;
    while (flight.next(step)) {
      const auto health = estimator.add(step);
      columns.add(step, estimator.estimate(), health);
    }
    if (flight.rows_read() == 0) throw InputError(path, 2, "", "no data rows after the header");
  }
  return columns.to_dict();
}

py::dict evaluate(const py::object& data, const std::string& estimator_argument_text, const py::object& scenario_name,
                  const py::object& overrides, const std::string& compass) {
  const std::string estimator_name = estimator_argument(estimator_argument_text);
  const bool is_mapping = py::isinstance<py::dict>(data) ||
                          py::isinstance(data, py::module_::import("collections.abc").attr("Mapping"));
  if (!is_mapping) {
    const std::string path = path_text(data);
    if (io::flight_format(path) != io::FlightFormat::csv) {
      if (!scenario_name.is_none())
        throw InputError("", 0, "scenario", "a real log is evaluated with the log model; use overrides for its settings");
      return evaluate_log(path, compass, estimator_name, overrides_of(overrides));
    }
    const multicopter::Scenario scenario = load_scenario(scenario_name, overrides);
    // Refused, as the CLI does, before the rows are read.
    evaluation::estimator_for(estimator_name, scenario);
    io::OpenedFlight opened = io::open_recorded_flight(path);
    return evaluate_steps(opened.steps(scenario), path, scenario, estimator_name);
  }
  const multicopter::Scenario scenario = load_scenario(scenario_name, overrides);
  // Built first, as the CLI does, so an unknown estimator is refused before the data are read.
  evaluation::RecordedStepEstimator estimator(scenario, estimator_name, false);
  // Any mapping of arrays (numpy.load of an .npz file, for one).
  return evaluate_arrays(py::dict(data), &estimator, scenario, estimator_name);
}

// ---------------------------------------------------------------------------------------------
// The step-by-step estimator

class Estimator {
 public:
  Estimator(const std::string& estimator, const py::object& scenario, const py::object& overrides)
      : name_(estimator_argument(estimator)), estimator_(load_scenario(scenario, overrides), name_, false) {}

  py::array_t<double> step(const py::object& u_in, const py::object& y_in, std::optional<double> t,
                           const py::object& pM_in) {
    const std::string source = "Estimator.step";
    multicopter::StepRecord step;
    step.k = estimator_.steps() + 1;
    step.t = t.value_or(estimator_.scenario().time_of_step(step.k));
    using Rules = evaluation::RecordedStepRules;
    StepChecks checks{source, rules_};
    checks.check("t", std::nullopt, checks.rules.time(step.t));
    step.u = vector_of<kInputDim>(u_in, source, "u");
    checks.each(step.u, Rules::input, "u", std::nullopt);
    step.y = vector_of<kStateDim>(y_in, source, "y");
    step.truth.setConstant(std::nan(""));
    mission_ = estimator_.scenario().mission_at(step.t);
    if (!pM_in.is_none()) {
      mission_.position = vector_of<3>(pM_in, source, "pM");
      checks.each(mission_.position, Rules::mission, "pM", std::nullopt);
    }
    step.mission = &mission_;
    health_ = estimator_.add(step);
    rules_ = checks.rules;
    return x();
  }

  py::array_t<double> x() const { return copy(estimator_.estimate().mean); }
  py::array_t<double> P() const {
    py::array_t<double> out({kStateDim, kStateDim});
    Eigen::Map<Eigen::Matrix<double, kStateDim, kStateDim, Eigen::RowMajor>>(out.mutable_data()) =
        estimator_.estimate().covariance;
    return out;
  }
  py::array_t<double> mu() const {
    const auto& estimate = estimator_.estimate();
    Vector<kHealthStatusCount> mu = Vector<kHealthStatusCount>::Constant(std::nan(""));
    if (estimate.statuses && estimator_.steps() > 0) mu = estimate.statuses->probabilities;
    return copy(mu);
  }
  int mode_id() const {
    const auto& estimate = estimator_.estimate();
    return estimate.statuses && estimator_.steps() > 0 ? estimate.statuses->recognised : -1;
  }
  double H() const { return health_.H; }
  double H_threshold() const { return health_.H_threshold; }
  long k() const { return estimator_.steps(); }
  double t() const { return estimator_.steps() > 0 ? rules_.last_time() : std::nan(""); }
  const std::string& name() const { return name_; }

 private:
  template <int N>
  static Vector<N> vector_of(const py::object& value, const std::string& source, const char* key) {
    const DoubleArray array = DoubleArray::ensure(value);
    if (!array) throw InputError(source, 0, key, "expected an array of numbers");
    if (array.ndim() != 1 || array.shape(0) != N)
      throw InputError(source, 0, key, "expected shape (" + std::to_string(N) + ",), got " + shape_text(array));
    return Eigen::Map<const Vector<N>>(array.data());
  }
  template <int N>
  static py::array_t<double> copy(const Vector<N>& v) {
    py::array_t<double> out(N);
    std::memcpy(out.mutable_data(), v.data(), N * sizeof(double));
    return out;
  }

  std::string name_;
  evaluation::RecordedStepEstimator estimator_;
  multicopter::MissionPoint mission_;
  evaluation::HealthOfStep health_{std::nan(""), std::nan(""), {}};
  evaluation::RecordedStepRules rules_;
};

// ---------------------------------------------------------------------------------------------
// health_degree

double health_degree(const py::object& weights_in, const py::object& means_in, const py::object& covs_in,
                     const py::object& center_in, double eps, const std::string& region) {
  const std::string source = "health_degree";
  const auto as_array = [&](const py::object& value, const char* key) {
    DoubleArray array = DoubleArray::ensure(value);
    if (!array) throw InputError(source, 0, key, "expected an array of numbers");
    return array;
  };
  const DoubleArray weights = as_array(weights_in, "weights"), means = as_array(means_in, "means"),
                    covs = as_array(covs_in, "covs"), center = as_array(center_in, "center");
  if (weights.ndim() != 1) throw InputError(source, 0, "weights", "expected shape (J,), got " + shape_text(weights));
  const py::ssize_t J = weights.shape(0);
  const std::string j = std::to_string(J);
  if (means.ndim() != 2 || means.shape(0) != J || means.shape(1) != 3)
    throw InputError(source, 0, "means", "expected shape (" + j + ", 3), got " + shape_text(means));
  if (covs.ndim() != 3 || covs.shape(0) != J || covs.shape(1) != 3 || covs.shape(2) != 3)
    throw InputError(source, 0, "covs", "expected shape (" + j + ", 3, 3), got " + shape_text(covs));
  if (center.ndim() != 1 || center.shape(0) != 3)
    throw InputError(source, 0, "center", "expected shape (3,), got " + shape_text(center));

  // The same document the CLI reads from mixture.json, validated by the same code.
  nlohmann::json document;
  document["region"] = region;
  document["eps"] = eps;
  document["center"] = {center.data()[0], center.data()[1], center.data()[2]};
  document["components"] = nlohmann::json::array();
  for (py::ssize_t c = 0; c < J; ++c) {
    nlohmann::json cov = nlohmann::json::array();
    for (int r = 0; r < 3; ++r) {
      const double* row = covs.data() + c * 9 + r * 3;
      cov.push_back({row[0], row[1], row[2]});
    }
    const double* mean = means.data() + c * 3;
    document["components"].push_back({{"weight", weights.data()[c]}, {"mean", {mean[0], mean[1], mean[2]}}, {"cov", cov}});
  }
  const io::MixtureInput input = io::mixture_from_json(document, source);
  return input.health_degree();
}

// ---------------------------------------------------------------------------------------------
// read_ulog

const char* numpy_format(io::ULogType type) {
  switch (type) {
    case io::ULogType::Int8: return "i1";
    case io::ULogType::UInt8: return "u1";
    case io::ULogType::Int16: return "<i2";
    case io::ULogType::UInt16: return "<u2";
    case io::ULogType::Int32: return "<i4";
    case io::ULogType::UInt32: return "<u4";
    case io::ULogType::Int64: return "<i8";
    case io::ULogType::UInt64: return "<u8";
    case io::ULogType::Float: return "<f4";
    case io::ULogType::Double: return "<f8";
    case io::ULogType::Bool: return "?";
    case io::ULogType::Char: return "u1";  // the byte's code
    case io::ULogType::Nested: break;
  }
  return "<f8";
}

/// A log file read with the GIL released (other Python threads run meanwhile).
template <class Log>
Log read_without_gil(const std::string& path) {
  py::gil_scoped_release release;
  return Log::read(path);
}

py::dict read_ulog(const py::object& path_in) {
  const auto log = read_without_gil<io::ULog>(path_text(path_in));
  py::module_ numpy = py::module_::import("numpy");
  py::dict out;
  for (const auto& listed : log.subscriptions()) {
    // A topic and instance subscribed twice keeps the last subscription's data (ULog::subscription).
    const io::ULogSubscription* subscription = log.subscription(listed.topic, listed.instance);
    if (subscription != &listed || !subscription->problem.empty()) continue;
    const std::string key =
        listed.instance == 0 ? listed.topic : listed.topic + "[" + std::to_string(listed.instance) + "]";
    const auto fields = log.flattened_fields(listed.topic, listed.instance);
    const auto* timestamps = log.timestamps(listed.topic, listed.instance);
    const std::size_t samples = timestamps != nullptr ? timestamps->size() : 0;
    py::list descr;
    for (const auto& field : fields) descr.append(py::make_tuple(field.name, numpy_format(field.type)));
    py::object array = numpy.attr("zeros")(samples, numpy.attr("dtype")(descr));
    for (const auto& field : fields) {
      if (field.name == "timestamp" && timestamps != nullptr) {
        array.attr("__setitem__")(field.name, vector_array(*timestamps));  // exact, not through double
        continue;
      }
      const auto series = log.series(listed.topic, listed.instance, field.name);
      if (series) array.attr("__setitem__")(field.name, vector_array(series->values));
    }
    out[py::str(key)] = array;
  }
  return out;
}

py::dict read_dataflash(const py::object& path_in) {
  const auto log = read_without_gil<io::DataFlashLog>(path_text(path_in));
  py::module_ numpy = py::module_::import("numpy");
  py::dict out;
  for (const auto& [name, format] : log.formats()) {
    if (log.count(name) == 0) continue;
    // The numeric columns as float64 (scaled as DataFlashLog::column says); text columns left out.
    py::list descr;
    std::vector<std::pair<std::string, std::vector<double>>> columns;
    for (const auto& column : format.columns) {
      auto values = log.column(name, column);
      if (!values) continue;
      descr.append(py::make_tuple(column, "f8"));
      columns.emplace_back(column, std::move(*values));
    }
    py::object array = numpy.attr("zeros")(log.count(name), numpy.attr("dtype")(descr));
    for (const auto& [column, values] : columns) array.attr("__setitem__")(column, vector_array(values));
    out[py::str(name)] = array;
  }
  py::dict parameters;
  for (const auto& [key, value] : log.parameters()) parameters[py::str(key)] = value;
  out["PARM"] = parameters;
  return out;
}

/// A ULog value as a Python object: a number (int or float as logged), text, or the value's
/// text for arrays and nested types (ULogValue::text).
py::object ulog_value(const io::ULogValue& value) {
  if (const auto* i = std::get_if<std::int64_t>(&value.value)) return py::int_(*i);
  if (const auto* u = std::get_if<std::uint64_t>(&value.value)) return py::int_(*u);
  if (const auto* d = std::get_if<double>(&value.value)) return py::float_(*d);
  if (const auto* text = std::get_if<std::string>(&value.value)) return py::str(*text);
  return py::str(value.text());
}

py::dict read_ulog_info(const py::object& path_in) {
  const auto log = read_without_gil<io::ULog>(path_text(path_in));
  py::dict info, parameters, multi_info;
  for (const auto& [key, value] : log.info()) info[py::str(key)] = ulog_value(value);
  for (const auto& [key, values] : log.multi_info()) {
    py::list parts;
    for (const auto& part : values) {
      py::list pieces;
      for (const auto& piece : part) pieces.append(ulog_value(piece));
      parts.append(pieces);
    }
    multi_info[py::str(key)] = parts;
  }
  for (const auto& [key, value] : log.parameters()) parameters[py::str(key)] = ulog_value(value);
  py::list changed, defaults, messages, dropouts;
  for (const auto& change : log.changed_parameters())
    changed.append(py::make_tuple(change.timestamp_us, change.name, ulog_value(change.value)));
  for (const auto& entry : log.default_parameters())
    defaults.append(py::make_tuple(entry.default_types, entry.name, ulog_value(entry.value)));
  for (const auto& message : log.logged_messages())
    messages.append(py::make_tuple(message.timestamp_us, std::string(io::ulog_level_name(message.level)), message.text,
                                   message.tag ? py::object(py::int_(*message.tag)) : py::object(py::none())));
  for (const auto& dropout : log.dropouts()) dropouts.append(py::make_tuple(dropout.timestamp_us, dropout.duration_ms));
  py::dict out;
  out["info"] = info;
  out["multi_info"] = multi_info;
  out["parameters"] = parameters;
  out["changed_parameters"] = changed;
  out["default_parameters"] = defaults;
  out["messages"] = messages;
  out["dropouts"] = dropouts;
  return out;
}

/// A JSON value as Python objects (dict, list, float, ...).
py::object to_python(const nlohmann::ordered_json& value) {
  return py::module_::import("json").attr("loads")(value.dump());
}

py::object inject(const py::object& input, const py::object& out, const std::vector<std::string>& faults,
                  std::uint64_t seed) {
  std::vector<fieldtest::FaultSpec> specs;
  for (const auto& text : faults) specs.push_back(fieldtest::parse_fault_spec(text));
  return to_python(io::labels_json(io::write_injected_log(path_text(input), specs, seed, path_text(out))));
}

/// One path or a list of them.
std::vector<std::string> paths(const py::object& value) {
  if (value.is_none()) return {};
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value)) {
    std::vector<std::string> out;
    for (const auto item : value) out.push_back(path_text(item));
    return out;
  }
  return {path_text(value)};
}

py::object score(const py::object& labels, const py::object& flight, const py::object& reference, double dwell,
                 double error_window) {
  const auto l = paths(labels), f = paths(flight), r = paths(reference);
  if (l.size() != f.size()) throw InputError("", 0, "flight", "give one flight per labels file");
  if (!r.empty() && r.size() != l.size()) throw InputError("", 0, "reference", "give one reference per labels file, or none");
  std::vector<io::ScoreCaseFiles> cases;
  for (std::size_t i = 0; i < l.size(); ++i) cases.push_back({l[i], f[i], r.empty() ? "" : r[i]});
  fieldtest::ScoreOptions options;
  options.dwell_s = dwell;
  if (!(error_window > 0)) throw InputError("", 0, "error_window", "expected a positive number of seconds");
  options.error_window_s = error_window;
  return to_python(io::score_files(cases, options));
}

// ---------------------------------------------------------------------------------------------
// LinearImm: the IMM on a user's own linear jump-Markov model, one predict and update at a time

/// A NumPy-convertible value (a number, a vector, a matrix of rows) as JSON numbers.
nlohmann::ordered_json json_numbers(const py::handle& value, const std::string& field) {
  const DoubleArray array = DoubleArray::ensure(value);
  if (!array || array.ndim() > 2)
    throw InputError("LinearImm", 0, field, "expected a number, a vector or a matrix of numbers");
  if (array.ndim() == 0) return array.data()[0];
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  if (array.ndim() == 1) {
    for (py::ssize_t i = 0; i < array.shape(0); ++i) out.push_back(array.at(i));
    return out;
  }
  for (py::ssize_t i = 0; i < array.shape(0); ++i) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (py::ssize_t j = 0; j < array.shape(1); ++j) row.push_back(array.at(i, j));
    out.push_back(std::move(row));
  }
  return out;
}

/// The `imm` verb's model.json from its Python form, read by the verb's own reader, so that
/// every check and message is the file's (fields named as in model.json).
io::LinearImmProblem linear_problem(const py::object& modes, const py::object& transition, const py::object& mu0,
                                    const py::object& x0, const py::object& P0, double dt) {
  nlohmann::ordered_json model;
  model["dt"] = dt;
  const nlohmann::ordered_json x0_json = json_numbers(x0, "x0");
  model["n"] = x0_json.is_array() ? x0_json.size() : 1;
  model["m"] = 0;
  model["modes"] = nlohmann::ordered_json::array();
  std::size_t j = 0;
  for (const auto mode : modes) {
    const std::string prefix = "modes[" + std::to_string(j++) + "].";
    if (!py::isinstance<py::dict>(mode))
      throw InputError("LinearImm", 0, prefix.substr(0, prefix.size() - 1), "expected a dict with F, H, Q and R");
    const py::dict entries = mode.cast<py::dict>();
    nlohmann::ordered_json matrices;
    for (const char* key : {"F", "H", "Q", "R"}) {
      if (!entries.contains(key)) throw InputError("LinearImm", 0, prefix + key, "missing");
      matrices[key] = json_numbers(entries[key], prefix + key);
    }
    model["modes"].push_back(std::move(matrices));
  }
  if (!model["modes"].empty() && model["modes"][0]["H"].is_array()) model["m"] = model["modes"][0]["H"].size();
  model["transition"] = json_numbers(transition, "transition");
  model["x0"] = x0_json;
  model["P0"] = json_numbers(P0, "P0");
  model["mu0"] = json_numbers(mu0, "mu0");
  return io::parse_linear_model_json(model.dump(), "LinearImm");
}

class LinearImm {
 public:
  using Filter = hybrid::Imm<hybrid::LinearJumpMarkovModel>;

  LinearImm(const py::object& modes, const py::object& transition, const py::object& mu0, const py::object& x0,
            const py::object& P0, const std::string& variant, double dt)
      : problem_(linear_problem(modes, transition, mu0, x0, P0, dt)),
        filter_(problem_.model, options_for(variant), problem_.transition, problem_.mu0, problem_.x0, problem_.P0) {}

  void predict() { filter_.predict({}); }

  void update(const py::object& z) {
    const DoubleArray array = DoubleArray::ensure(z);
    const int m = problem_.model.measurement_dim();
    if (!array || array.ndim() != 1 || array.shape(0) != m)
      throw InputError("LinearImm.update", 0, "z", "expected " + std::to_string(m) + " numbers (NaN: no reading)" +
                                                        (array ? ", got shape " + shape_text(array) : std::string()));
    const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(array.data(), m);
    const hybrid::FilterStatus status = filter_.update(y);
    if (status != hybrid::FilterStatus::ok)
      throw NumericalError("LinearImm.update: " + std::string(hybrid::to_string(status)));
  }

  Eigen::VectorXd x() const { return filter_.mean(); }
  Eigen::MatrixXd P() const { return filter_.covariance(); }
  Eigen::VectorXd mu() const { return filter_.mode_probabilities(); }
  int mode() const { return filter_.recognised_mode(); }
  Eigen::MatrixXd transition() const { return filter_.transition(); }
  Eigen::MatrixXd mode_x() const {
    Eigen::MatrixXd out(filter_.mode_count(), problem_.model.state_dim());
    for (int j = 0; j < filter_.mode_count(); ++j) out.row(j) = filter_.mode_mean(j).transpose();
    return out;
  }
  py::array_t<double> mode_P() const {
    const int r = filter_.mode_count(), n = problem_.model.state_dim();
    py::array_t<double> out({r, n, n});
    auto view = out.mutable_unchecked<3>();
    for (int j = 0; j < r; ++j)
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) view(j, a, b) = filter_.mode_covariance(j)(a, b);
    return out;
  }
  Eigen::VectorXd log_likelihood() const {
    Eigen::VectorXd out(filter_.mode_count());
    for (int j = 0; j < filter_.mode_count(); ++j) out[j] = filter_.mode_log_likelihood(j);
    return out;
  }

 private:
  static hybrid::ImmOptions options_for(const std::string& variant) {
    // As the `imm` verb: a linear model has no suspect rows, so every policy is the same.
    if (variant == "classic") return hybrid::classic_imm_options(hybrid::ObservationPolicy::drop);
    if (variant == "modified") return hybrid::modified_imm_options(hybrid::ObservationPolicy::drop);
    throw InputError("LinearImm", 0, "variant", "expected classic or modified, got '" + variant + "'");
  }

  io::LinearImmProblem problem_;
  Filter filter_;
};

}  // namespace
}  // namespace copterhealth::python

PYBIND11_MODULE(copterhealth, m) {
  using namespace copterhealth;
  using namespace copterhealth::python;
  m.doc() =
      "copterhealth: health evaluation of multicopters modelled as stochastic hybrid systems "
      "(Zhao, Quan, Cai 2017). See docs/python.md.";
  m.attr("__version__") = COPTERHEALTH_VERSION;

  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  static py::exception<NumericalError> numerical_error(m, "NumericalError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    } catch (const NumericalError& e) {
      numerical_error(e.what());
    }
  });

  m.def("simulate", &simulate, py::arg("scenario") = "paper", py::arg("seed") = py::none(),
        py::arg("observer") = "ideal", py::arg("overrides") = py::none(),
        R"(Fly one closed loop, as `copterhealth simulate`.

scenario: a built-in scenario name ("paper", "marginal", "ramp") or a YAML file path.
seed: the random seed (default: the scenario's). observer: the observer in the loop (ideal,
measured, ekf, classic_imm, modified_imm). overrides: scenario keys to change, like the CLI's
--set: {"estimator.policy": "drop"} or ["estimator.policy=drop"].
Returns a dict of NumPy arrays over the N steps: t (N,), x_true (N,12), u (N,4),
y (N,12; NaN: no reading), mode_true (N,; 1..4), pM (N,3).)");

  m.def("evaluate", &evaluate, py::arg("data"), py::arg("estimator") = "modified_imm", py::arg("scenario") = py::none(),
        py::arg("overrides") = py::none(), py::arg("compass") = "MAG",
        R"(Run an estimator on a recorded flight, as `copterhealth evaluate`.

data: a dict with t (N,), u (N,4), y (N,12) and optionally mode_true and x_true (the truth),
pM (N,3) and k (N,) -- simulate()'s output is one -- or the path of a recorded flight, told
apart by its content as the CLI does: a CSV in simulate's format, a PX4 ULog or an ArduPilot
DataFlash log (compass: MAG, MAG2 or MAG3).
For steps (a dict or a CSV): estimator ekf, classic_imm, modified_imm (or measured); scenario
(default "paper") and overrides as for simulate: the scenario gives the model, the health
settings and (without pM) the mission.
For a real log: estimator classic_imm or modified_imm; no scenario; overrides are the log
settings of `evaluate --set` (docs/real-flights.md), e.g. {"health.eps": 5}; x_est holds the
log model's states (position, velocity, Euler angles, accelerometer bias).
Returns a dict: t (N,), x_est (N,12), mu (N,4; NaN for an estimator without health statuses),
mode_id (N,; 0 none recognised, 1..4, -1 for an estimator without health statuses), H (N,),
H_threshold (N,). A real log adds what the CLI's flight.csv and summary.json hold: position_std
(N,3), pM (N,3) and pM_source (N strings), y (N,14; the model's readings, NaN: none),
test_ratio (N,8) with test_ratio_names, px4_position (N,3), and summary (summary.json's dict).)");

  m.def("health_degree", &health_degree, py::arg("weights"), py::arg("means"), py::arg("covs"), py::arg("center"),
        py::arg("eps"), py::arg("region") = "ball",
        R"(The health degree of eq. (13)-(14), as `copterhealth health-degree`: the probability that
the Gaussian mixture sum_j weights[j] N(means[j], covs[j]) lies within eps of center (region
"ball") or in the box |p_i - center_i| <= eps ("box"). weights (J,), means (J,3), covs (J,3,3),
center (3,). Validated like mixture.json (messages name components[j].cov etc.).)");

  m.def("read_ulog", &read_ulog, py::arg("path"),
        R"(Read a PX4 ULog file: a dict from topic name to a NumPy structured array with one record per
sample and the flattened fields of the topic (timestamp in microseconds first, as logged). A
topic's instance n > 0 is keyed "topic[n]". Topics whose format cannot be decoded are left out.
Integer fields wider than 53 bits other than the timestamp are exact only up to 2**53.)");

  m.def("read_dataflash", &read_dataflash, py::arg("path"),
        R"(Read an ArduPilot DataFlash (.bin) log: a dict from message name to a NumPy structured array
with one record per message and its numeric columns as float64 (scaled as the format says:
centi-units and 1e-7 degrees to units; text columns left out), and "PARM": the parameters as a
dict (the last value of a name).)");

  m.def("read_ulog_info", &read_ulog_info, py::arg("path"),
        R"(What a PX4 ULog says besides its topics, as `copterhealth ulog info` reads it: a dict with
"info" and "parameters" (name -> value: int, float or text as logged), "multi_info" (name ->
list of the parts of each multi-message), "changed_parameters" (in-flight changes:
(timestamp_us, name, value)), "default_parameters" ((default_types, name, value)), "messages"
(the console log: (timestamp_us, level name, text, tag or None)) and "dropouts"
((timestamp_us, duration_ms)).)");

  m.def("inject", &inject, py::arg("input"), py::arg("out"), py::arg("faults") = std::vector<std::string>{},
        py::arg("seed") = 1,
        R"(Write a copy of a PX4 ULog with labelled sensor faults, as `copterhealth inject`.

faults: SPECs like "gps.noise:std=7,start=30,duration=20" (docs/field-test-bench.md); none: a
clean copy. Writes out and its labels file (out.labels.json for out.ulg) and returns the labels
as a dict (docs/formats.md).)");

  m.def("score", &score, py::arg("labels"), py::arg("flight"), py::arg("reference") = py::none(),
        py::arg("dwell") = 0.5, py::arg("error_window") = 10.0,
        R"(Score detectors' flight.csv files against labels, as `copterhealth score --json`.

labels, flight (and reference, the flight.csv of evaluate on the clean source log): one path
each, or lists of paths paired in order; error_window: seconds from the first fault's start
over which the position error is taken. Returns {"dwell_s", "error_window_s", "cases", "totals"}
(docs/field-test-bench.md).)");

  py::class_<Estimator>(m, "Estimator", R"(An estimator for online use, one step at a time, with the same
start and results as evaluate(): the first step's readings start the filter.)")
      .def(py::init<const std::string&, const py::object&, const py::object&>(),
           py::arg("estimator") = "modified_imm", py::arg("scenario") = "paper", py::arg("overrides") = py::none())
      .def("step", &Estimator::step, py::arg("u"), py::arg("y"), py::arg("t") = py::none(),
           py::arg("pM") = py::none(),
           R"(One step: u (4,) applied input, y (12,) readings (NaN: none); t [s] (default k T) and
pM (3,) the mission point (default the scenario's). Returns the state estimate x (12,).)")
      .def_property_readonly("x", &Estimator::x, "state estimate after the last step (12,)")
      .def_property_readonly("P", &Estimator::P, "its covariance (12,12)")
      .def_property_readonly("mu", &Estimator::mu, "probabilities of the health statuses q1..q4 (4,); NaN without")
      .def_property_readonly("mode_id", &Estimator::mode_id, "recognised status 1..4, 0 none, -1 for an estimator without statuses")
      .def_property_readonly("H", &Estimator::H, "health degree of the last step")
      .def_property_readonly("H_threshold", &Estimator::H_threshold, "the 0/1 rule of the last step")
      .def_property_readonly("k", &Estimator::k, "steps taken")
      .def_property_readonly("t", &Estimator::t, "time of the last step [s]")
      .def_property_readonly("name", &Estimator::name);

  py::class_<LinearImm>(m, "LinearImm", R"(The IMM on your own linear jump-Markov model, one cycle at a time, like
FilterPy's IMMEstimator; the same filter as `copterhealth imm` (docs/imm.md). In mode j,
x(k) = F_j x(k-1) + w, w ~ N(0, Q_j) and z(k) = H_j x(k) + v, v ~ N(0, R_j).

modes: a list of dicts of NumPy arrays {"F": (n,n), "H": (m,n), "Q": (n,n), "R": (m,m)}
(model.json's "modes"); transition: (r,r), transition[i, j] = P(next mode j | mode i), rows
summing to 1; mu0 (r,): initial mode probabilities; x0 (n,), P0 (n,n): every mode's start;
variant: "classic" (Table 2) or "modified" (Table 3: mixed-no-spread covariance, relabelled
transition matrix); dt: informative only. Checked as model.json is: a ValueError names the field.

Each cycle is predict() then update(z).)")
      .def(py::init<const py::object&, const py::object&, const py::object&, const py::object&, const py::object&,
                    const std::string&, double>(),
           py::arg("modes"), py::arg("transition"), py::arg("mu0"), py::arg("x0"), py::arg("P0"),
           py::arg("variant") = "classic", py::arg("dt") = 1.0)
      .def("predict", &LinearImm::predict,
           "Mixing with mu and the transition matrix, then each mode's prediction: mode_x and mode_P are the predictions.")
      .def("update", &LinearImm::update, py::arg("z"),
           R"(Each mode's Kalman update with z (m,), NaN entries being no reading; then the mode
probabilities, the fused estimate and, for the modified variant, the transition matrix. After
predict(); a NumericalError if a mode's update failed numerically.)")
      .def_property_readonly("x", &LinearImm::x, "fused state estimate (n,)")
      .def_property_readonly("P", &LinearImm::P, "its covariance, the spread of the modes included (n,n)")
      .def_property_readonly("mu", &LinearImm::mu, "mode probabilities (r,)")
      .def_property_readonly("mode_x", &LinearImm::mode_x, "each mode's estimate (r,n): after update the posterior")
      .def_property_readonly("mode_P", &LinearImm::mode_P, "each mode's covariance (r,n,n)")
      .def_property_readonly("log_likelihood", &LinearImm::log_likelihood,
                             "each mode's log-likelihood of the last z (r,); -inf where the update failed")
      .def_property_readonly("mode", &LinearImm::mode,
                             "the recognised mode, 0-based: the most probable if its probability reaches 0.9, else -1")
      .def_property_readonly("transition", &LinearImm::transition, "the transition matrix the next cycle mixes with (r,r)");
}
