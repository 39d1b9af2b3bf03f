#include "copterhealth/io/mixture_json.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <iostream>
#include <iterator>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/json_input.hpp"
#include "copterhealth/io/text_file.hpp"

namespace copterhealth::io {
namespace {

using json = nlohmann::json;

constexpr double kWeightSumTolerance = 1e-9;
constexpr double kSymmetryTolerance = 1e-12;       // relative to the largest entry
constexpr double kDefinitenessTolerance = 1e-12;   // relative to the largest eigenvalue

/// Checks with messages that name the field; every refusal is an InputError.
class Validator {
 public:
  explicit Validator(const std::string& source) : source_(source) {}

  [[noreturn]] void refuse(const std::string& field, const std::string& message) const {
    throw InputError(source_, 0, field, message);
  }

  void expect_keys(const json& object, const std::string& field, std::initializer_list<const char*> required,
                   std::initializer_list<const char*> optional = {}) const {
    if (!object.is_object()) refuse(field.empty() ? "(top level)" : field, "expected an object" + found(object));
    for (const char* key : required)
      if (!object.contains(key)) refuse(join(field, key), "missing");
    for (const auto& item : object.items()) {  // no structured binding: clang 14 cannot capture one
      const std::string& key = item.key();
      const auto known = [&](std::initializer_list<const char*> keys) {
        return std::any_of(keys.begin(), keys.end(), [&](const char* k) { return key == k; });
      };
      if (!known(required) && !known(optional)) refuse(join(field, key), "unknown key");
    }
  }

  double number(const json& value, const std::string& field) const {
    if (!value.is_number()) refuse(field, "expected a number" + found(value));
    const double number = value.get<double>();
    if (!std::isfinite(number)) refuse(field, "not a finite number");
    return number;
  }

  Vector3 vector3(const json& value, const std::string& field) const {
    if (!value.is_array() || value.size() != 3) refuse(field, "expected an array of 3 numbers" + found(value));
    Vector3 result;
    for (int i = 0; i < 3; ++i) result[i] = number(value[i], indexed(field, i));
    return result;
  }

  Matrix3 covariance(const json& value, const std::string& field) const {
    if (!value.is_array() || value.size() != 3) refuse(field, "expected 3 rows of 3 numbers" + found(value));
    Matrix3 result;
    for (int i = 0; i < 3; ++i) result.row(i) = vector3(value[i], indexed(field, i)).transpose();
    const double scale = result.cwiseAbs().maxCoeff();
    if ((result - result.transpose()).cwiseAbs().maxCoeff() > kSymmetryTolerance * scale)
      refuse(field, "not symmetric (within 1e-12 relative)");
    const Vector3 eigenvalues = Eigen::SelfAdjointEigenSolver<Matrix3>(result, Eigen::EigenvaluesOnly).eigenvalues();
    if (eigenvalues[0] < -kDefinitenessTolerance * std::max(eigenvalues[2], 0.0))
      refuse(field, "not positive semi-definite (eigenvalue " + format_number(eigenvalues[0]) + ")");
    return result;
  }

  static std::string indexed(const std::string& field, std::size_t i) {
    return field + "[" + std::to_string(i) + "]";
  }

 private:
  static std::string join(const std::string& field, const std::string& key) {
    return field.empty() ? key : field + "." + key;
  }
  static std::string found(const json& value) {
    if (value.is_array()) return ", found an array of " + std::to_string(value.size());
    return ", found " + std::string(value.type_name());
  }

  const std::string& source_;
};

}  // namespace

MixtureInput parse_mixture_json(std::string_view text, const std::string& source) {
  return mixture_from_json(parse_json_document(text, source), source);
}

MixtureInput mixture_from_json(const nlohmann::json& document, const std::string& source) {
  const Validator check(source);
  check.expect_keys(document, "", {"eps", "center", "components"}, {"region"});

  MixtureInput input;
  if (document.contains("region")) {
    const json& region = document["region"];
    if (!region.is_string() || !health::parse(region.get<std::string>(), input.set.region))
      check.refuse("region", "expected \"ball\" or \"box\"");
  }
  input.set.eps = check.number(document["eps"], "eps");
  if (!(input.set.eps > 0.0)) check.refuse("eps", "must be positive, got " + format_number(input.set.eps));
  input.center = check.vector3(document["center"], "center");

  const json& components = document["components"];
  if (!components.is_array() || components.empty()) check.refuse("components", "expected a non-empty array");
  double weight_sum = 0.0;
  for (std::size_t j = 0; j < components.size(); ++j) {
    const std::string field = Validator::indexed("components", j);
    check.expect_keys(components[j], field, {"weight", "mean", "cov"});
    health::MixtureComponent component;
    component.weight = check.number(components[j]["weight"], field + ".weight");
    if (component.weight < 0.0) check.refuse(field + ".weight", "negative: " + format_number(component.weight));
    component.mean = check.vector3(components[j]["mean"], field + ".mean");
    if (!(component.mean - input.center).allFinite())
      check.refuse(field + ".mean", "its distance from the center overflows a double");
    component.cov = check.covariance(components[j]["cov"], field + ".cov");
    weight_sum += component.weight;
    input.components.push_back(component);
  }
  if (std::abs(weight_sum - 1.0) > kWeightSumTolerance)
    check.refuse("components", "weights sum to " + format_number(weight_sum) + ", not 1 (within 1e-9)");
  return input;
}

MixtureInput read_mixture_json(const std::string& path) {
  if (path == "-") {
    const std::string text{std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>()};
    return parse_mixture_json(text, "<stdin>");
  }
  return parse_mixture_json(read_text_file(path, kSettingsFileLimit), path);
}

}  // namespace copterhealth::io
