#include "copterhealth/evaluation/estimators.hpp"

#include <algorithm>

#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/log_evaluation.hpp"
#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::evaluation {

const std::vector<std::string>& case_study_estimators() {
  static const std::vector<std::string> names = {"ekf", "classic-imm", "modified-imm"};
  return names;
}

std::string output_name(const std::string& estimator) {
  std::string name = estimator;
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

std::unique_ptr<multicopter::Observer> observer_for(const std::string& name, const multicopter::Scenario& scenario,
                                                    const std::string& option) {
  auto observer = multicopter::make_observer(name, scenario);
  if (!observer) throw InputError("", 0, option, "unknown observer '" + name + "'");
  return observer;
}

std::unique_ptr<multicopter::Observer> estimator_for(const std::string& name, const multicopter::Scenario& scenario,
                                                     const std::string& option) {
  auto observer = multicopter::make_observer(name, scenario);
  if (!observer || name == "ideal") throw InputError("", 0, option, "unknown estimator '" + name + "'");
  return observer;
}

hybrid::ImmOptions log_estimator_options(const std::string& name, const std::string& option) {
  if (name == "classic-imm") return hybrid::classic_imm_options(kLogPolicy);
  if (name == "modified-imm") return hybrid::modified_imm_options(kLogPolicy);
  throw InputError("", 0, option, "a ULog is evaluated with classic-imm or modified-imm, not '" + name + "'");
}

void check_case_study_estimators(const std::vector<std::string>& names, const std::string& option) {
  const auto& known = case_study_estimators();
  for (const auto& name : names)
    if (std::find(known.begin(), known.end(), name) == known.end())
      throw InputError("", 0, option, "unknown estimator '" + name + "'");
}

}  // namespace copterhealth::evaluation
