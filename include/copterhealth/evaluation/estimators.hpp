// The estimators by name, as every way in (the CLI's --observer and --estimator(s), the Python
// module's observer= and estimator=) accepts them: one mapping, one set of refusals, one
// spelling (estimator_name).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "copterhealth/hybrid/options.hpp"
#include "copterhealth/multicopter/observer.hpp"
#include "copterhealth/multicopter/scenario.hpp"

namespace copterhealth::evaluation {

/// The estimators of the case study and of campaigns, in report order: ekf, classic_imm,
/// modified_imm.
const std::vector<std::string>& case_study_estimators();

/// An estimator's (or observer's) one name: its output directory, JSON key and option value.
/// "classic-imm" and "modified-imm", the command line's spellings before, give "classic_imm"
/// and "modified_imm"; any other text is returned as it is (and refused where it is used).
std::string estimator_name(const std::string& name);
/// Whether `name` is one of those old spellings (the CLI and the Python module say so).
bool is_old_estimator_spelling(const std::string& name);

/// The observer `name` in the loop of a simulation of `scenario` (multicopter::observer_names);
/// InputError naming `option` for an unknown name.
std::unique_ptr<multicopter::Observer> observer_for(const std::string& name, const multicopter::Scenario& scenario,
                                                    const std::string& option = "--observer");

/// The estimator `name` for recorded steps of `scenario`: an observer that needs no truth (all
/// but "ideal"); InputError naming `option` otherwise.
std::unique_ptr<multicopter::Observer> estimator_for(const std::string& name, const multicopter::Scenario& scenario,
                                                     const std::string& option = "--estimator");

/// The IMM options of a real-log evaluation with `name`: classic_imm or modified_imm;
/// InputError naming `option` otherwise.
hybrid::ImmOptions log_estimator_options(const std::string& name, const std::string& option = "--estimator");

/// InputError naming `option` unless every name is one of case_study_estimators().
void check_case_study_estimators(const std::vector<std::string>& names, const std::string& option = "--estimators");

}  // namespace copterhealth::evaluation
