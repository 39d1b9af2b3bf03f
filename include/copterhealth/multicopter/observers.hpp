// The observers that can run in the loop, by name (`--observer NAME`).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::multicopter {

/// Names accepted by make_observer: ideal, measured, ekf, classic_imm, modified_imm (the
/// spellings of outputs, files and keys; evaluation::estimator_name takes the old ones too).
std::vector<std::string> observer_names();

/// The observer `name` configured from the scenario; nullptr when the name is unknown.
std::unique_ptr<Observer> make_observer(const std::string& name, const Scenario& scenario);

}  // namespace copterhealth::multicopter
