// `copterhealth scenario list` and `copterhealth scenario show NAME`.
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "copterhealth/core/error.hpp"
#include "copterhealth/io/scenario_file.hpp"

namespace copterhealth::cli {

void add_scenario_command(CLI::App& app, Action& action) {
  CLI::App* scenario = app.add_subcommand("scenario", "List or print the built-in scenarios");
  scenario->require_subcommand(1);

  CLI::App* list = scenario->add_subcommand("list", "Name the built-in scenarios");
  list->callback([&action] {
    action = [] {
      for (const auto& name : io::builtin_scenario_names()) {
        const auto scenario = io::load_scenario(name);
        std::cout << name << "\t" << scenario.description << "\n";
      }
      return kExitOk;
    };
  });

  auto name = std::make_shared<std::string>();
  CLI::App* show = scenario->add_subcommand("show", "Print a built-in scenario (YAML), to copy and edit");
  show->add_option("name", *name, "Scenario name (see `scenario list`)")->required();
  show->callback([&action, name] {
    action = [name] {
      std::cout << io::builtin_scenario_text(*name);
      return kExitOk;
    };
  });
}

}  // namespace copterhealth::cli
