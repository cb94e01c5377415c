// Subcommands of the `constellation` tool. Each lives in one app/cmd_*.cpp and registers itself
// with a static RegisterCommand, so adding a subcommand touches one file.
//
// A command's `setup` adds its options to the CLI11 subcommand and returns the function to run
// after parsing; that function writes its JSON to stdout and returns the exit code. Bad input
// is thrown as InvalidInput (main prints it on stderr, exit kExitInputError).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "constellation/json_util.hpp"

namespace constellation::app {

struct Command {
  std::string name;
  std::string description;
  std::function<std::function<int()>(CLI::App&)> setup;
};

std::vector<Command>& command_registry();

struct RegisterCommand {
  explicit RegisterCommand(Command c) { command_registry().push_back(std::move(c)); }
};

// The envelope of every JSON output: schema_version, command, tool (version, git, compiler,
// build type, threads) and, when given, the seed.
json output_envelope(const std::string& command, int schema_version);
// Prints JSON to stdout (2-space indent).
void print_json(const json& j);

}  // namespace constellation::app
