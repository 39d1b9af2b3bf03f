#include "copterhealth/multicopter/observers.hpp"

#include "copterhealth/multicopter/estimator_observers.hpp"

namespace copterhealth::multicopter {

std::vector<std::string> observer_names() {
  return {"ideal", "measured", "ekf", "classic_imm", "modified_imm"};
}

std::unique_ptr<Observer> make_observer(const std::string& name, const Scenario& scenario) {
  if (name == "ideal") return std::make_unique<IdealObserver>();
  if (name == "measured") return std::make_unique<MeasuredObserver>(scenario.measurement_std.variances());
  if (name == "ekf") return std::make_unique<EkfObserver>(scenario);
  if (name == "classic_imm") return make_imm_observer(scenario, classic_imm_options(scenario), name);
  if (name == "modified_imm") return make_imm_observer(scenario, modified_imm_options(scenario), name);
  return nullptr;
}

}  // namespace copterhealth::multicopter
