// copterhealth: health evaluation of multicopters modelled as stochastic hybrid systems.
#include <csignal>
#include <cstdio>
#include <algorithm>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/core/interrupt.hpp"
#include "copterhealth/evaluation/estimators.hpp"

namespace copterhealth::cli {

std::vector<multicopter::ScenarioOverride> overrides_of(const std::vector<std::string>& sets) {
  std::vector<multicopter::ScenarioOverride> overrides;
  for (const auto& text : sets) overrides.push_back(multicopter::parse_override(text));
  return overrides;
}

CLI::Validator non_negative_integer() {
  return CLI::Validator(
      [](std::string& text) {
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
          return "expected a non-negative integer, got '" + text + "'";
        return std::string();
      },
      "INTEGER >= 0");
}

CLI::Validator integer_in(long lowest, long highest) {
  return CLI::Validator(
      [lowest, highest](std::string& text) {
        const std::string expected =
            "expected an integer from " + std::to_string(lowest) + " to " + std::to_string(highest) + ", got '" + text + "'";
        const bool digits = !text.empty() && text.size() <= 18 &&
                            text.find_first_not_of("0123456789", text[0] == '-' ? 1 : 0) == std::string::npos &&
                            text != "-";
        if (!digits) return expected;
        const long value = std::stol(text);
        return value < lowest || value > highest ? expected : std::string();
      },
      "INTEGER in [" + std::to_string(lowest) + ", " + std::to_string(highest) + "]");
}

CLI::Validator estimator_spelling() {
  return CLI::Validator(
      [](std::string& value) {
        if (evaluation::is_old_estimator_spelling(value)) {
          const std::string name = evaluation::estimator_name(value);
          std::fprintf(stderr, "copterhealth: note: '%s' is the old spelling of '%s' (still accepted)\n",
                       value.c_str(), name.c_str());
          value = name;
        }
        return std::string();
      },
      "", "estimator spelling");
}

/// "a, b and c".
std::string listed(const std::vector<std::string>& names) {
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i)
    text += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return text;
}

std::vector<std::string> command_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* command : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(command->get_name());
  return names;
}

std::vector<std::string> option_names(const CLI::App& command) {
  std::vector<std::string> names;
  for (const CLI::Option* option : command.get_options())
    if (option->get_name() != "--help") names.push_back(option->get_name());
  return names;
}

namespace {

/// The command line refused: what was unknown, and what is known there.
int refuse(const CLI::App& app, const CLI::ParseError& error) {
  // The innermost command that was given ("scenario show", say), or the tool itself.
  const CLI::App* command = &app;
  std::string path = "copterhealth";
  for (auto parsed = app.get_subcommands(); !parsed.empty(); parsed = parsed.front()->get_subcommands()) {
    command = parsed.front();
    path += " " + command->get_name();
  }
  std::string message = error.what();
  // An argument nothing took is named first: it is likely the cause of any other complaint.
  const auto rest = command->remaining();
  if (!rest.empty()) {
    const std::string& unknown = rest.front();
    const bool is_option = unknown.rfind("-", 0) == 0;
    const auto known = is_option ? option_names(*command) : command_names(*command);
    message = "unknown " + std::string(is_option ? "option" : "command") + " '" + unknown + "' for " + path;
    const auto commands = command_names(*command);
    if (!known.empty())
      message += "; the " + std::string(is_option ? "options" : "commands") + " are " + listed(known);
    else if (is_option && !commands.empty())
      message += " (it takes no option; its commands are " + listed(commands) + ")";
    else
      message += " (it takes none)";
  } else if (dynamic_cast<const CLI::RequiredError*>(&error) != nullptr && !command_names(*command).empty() &&
             message.find("subcommand") != std::string::npos) {
    message = path + " needs a command: " + listed(command_names(*command));
  }
  std::fprintf(stderr, "copterhealth: error: %s\n  (%s --help for more)\n", message.c_str(), path.c_str());
  return kExitBadInput;
}

}  // namespace
}  // namespace copterhealth::cli

int main(int argc, char** argv) {
  using namespace copterhealth;
  CLI::App app{
      "copterhealth: health evaluation of multicopters modelled as stochastic hybrid systems "
      "(Zhao, Quan, Cai 2017)"};
  app.set_version_flag("--version", std::string("copterhealth ") + COPTERHEALTH_VERSION);
  app.require_subcommand(1);
  cli::Action action;
  cli::add_run_command(app, action);
  cli::add_evaluate_command(app, action);
  cli::add_campaign_command(app, action);
  cli::add_scenario_command(app, action);
  cli::add_simulate_command(app, action);
  cli::add_health_degree_command(app, action);
  cli::add_ulog_command(app, action);
  cli::add_imm_command(app, action);
  cli::add_inject_command(app, action);
  cli::add_score_command(app, action);
  // A first word that names no command is refused as such (CLI11 would only say that a
  // command is required).
  if (argc > 1 && argv[1][0] != '-') {
    const auto names = cli::command_names(app);
    if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
      std::fprintf(stderr, "copterhealth: error: unknown command '%s'; the commands are %s\n  (copterhealth --help for more)\n",
                   argv[1], cli::listed(names).c_str());
      return kExitBadInput;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);  // --help, --version
    return cli::refuse(app, e);
  }
  // SIGINT and SIGTERM stop the work at its next step; the outputs' guards then remove what is
  // half-written, and the exit code is 128 + the signal (docs/robustness.md).
  struct sigaction on_signal {};
  on_signal.sa_handler = [](int signal) { note_interrupt(signal); };
  sigemptyset(&on_signal.sa_mask);
  for (int signal : {SIGINT, SIGTERM}) sigaction(signal, &on_signal, nullptr);
  try {
    return action ? action() : kExitOk;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "copterhealth: %s; what was being written is removed\n", e.what());
    return 128 + e.signal();
  } catch (const InputError& e) {
    std::fprintf(stderr, "copterhealth: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const NumericalError& e) {
    std::fprintf(stderr, "copterhealth: numerical failure (internal): %s\n", e.what());
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "copterhealth: internal error: %s\n", e.what());
    return kExitInternal;
  }
}
