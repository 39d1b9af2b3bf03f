#include "copterhealth/multicopter/observers.hpp"

namespace copterhealth::multicopter {

std::vector<std::string> observer_names() { return {"ideal", "measured"}; }

std::unique_ptr<Observer> make_observer(const std::string& name, const Scenario& scenario) {
  if (name == "ideal") return std::make_unique<IdealObserver>();
  if (name == "measured") return std::make_unique<MeasuredObserver>(scenario.measurement_std.variances());
  return nullptr;
}

}  // namespace copterhealth::multicopter
