// Each subcommand of the CLI lives in its own file and registers itself here.
// A command's action returns the process exit code; InputError escaping it becomes exit 2.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "copterhealth/io/scenario_file.hpp"

namespace copterhealth::cli {

using Action = std::function<int()>;

/// The scenario overrides of repeated `--set KEY=VALUE` options.
std::vector<multicopter::ScenarioOverride> overrides_of(const std::vector<std::string>& sets);

/// Checks an option's text is a non-negative integer (a seed: CLI11 would wrap "-3" around
/// into a huge unsigned number).
CLI::Validator non_negative_integer();
/// Checks an option's text is an integer from `lowest` to `highest`.
CLI::Validator integer_in(long lowest, long highest);

/// An estimator or observer option's value in its one spelling (evaluation::estimator_name);
/// an old spelling is accepted with a note on stderr.
CLI::Validator estimator_spelling();

/// "a, b and c"; the names of `app`'s commands.
std::string listed(const std::vector<std::string>& names);
std::vector<std::string> command_names(const CLI::App& app);

/// Adds a subcommand to `app`; when it is chosen, its action is stored in `action`.
void add_run_command(CLI::App& app, Action& action);
void add_evaluate_command(CLI::App& app, Action& action);
void add_campaign_command(CLI::App& app, Action& action);
void add_scenario_command(CLI::App& app, Action& action);
void add_simulate_command(CLI::App& app, Action& action);
void add_health_degree_command(CLI::App& app, Action& action);
void add_ulog_command(CLI::App& app, Action& action);
void add_imm_command(CLI::App& app, Action& action);
void add_inject_command(CLI::App& app, Action& action);
void add_score_command(CLI::App& app, Action& action);

}  // namespace copterhealth::cli
