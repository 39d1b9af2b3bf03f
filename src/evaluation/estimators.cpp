#include "copterhealth/evaluation/estimators.hpp"

#include <algorithm>

#include "copterhealth/core/error.hpp"
#include "copterhealth/evaluation/log_evaluation.hpp"
#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::evaluation {

const std::vector<std::string>& case_study_estimators() {
  static const std::vector<std::string> names = {"ekf", "classic_imm", "modified_imm"};
  return names;
}

bool is_old_estimator_spelling(const std::string& name) { return name == "classic-imm" || name == "modified-imm"; }

std::string estimator_name(const std::string& name) {
  if (!is_old_estimator_spelling(name)) return name;
  std::string canonical = name;
  std::replace(canonical.begin(), canonical.end(), '-', '_');
  return canonical;
}

std::unique_ptr<multicopter::Observer> observer_for(const std::string& name, const multicopter::Scenario& scenario,
                                                    const std::string& option) {
  auto observer = multicopter::make_observer(estimator_name(name), scenario);
  if (!observer) throw InputError("", 0, option, "unknown observer '" + name + "'");
  return observer;
}

std::unique_ptr<multicopter::Observer> estimator_for(const std::string& name, const multicopter::Scenario& scenario,
                                                     const std::string& option) {
  auto observer = multicopter::make_observer(estimator_name(name), scenario);
  if (!observer || name == "ideal") throw InputError("", 0, option, "unknown estimator '" + name + "'");
  return observer;
}

hybrid::ImmOptions log_estimator_options(const std::string& name, const std::string& option) {
  const std::string canonical = estimator_name(name);
  if (canonical == "classic_imm") return hybrid::classic_imm_options(kLogPolicy);
  if (canonical == "modified_imm") return hybrid::modified_imm_options(kLogPolicy);
  throw InputError("", 0, option, "a ULog is evaluated with classic_imm or modified_imm, not '" + name + "'");
}

void check_case_study_estimators(const std::vector<std::string>& names, const std::string& option) {
  const auto& known = case_study_estimators();
  for (const auto& name : names)
    if (std::find(known.begin(), known.end(), estimator_name(name)) == known.end())
      throw InputError("", 0, option, "unknown estimator '" + name + "'");
}

}  // namespace copterhealth::evaluation
