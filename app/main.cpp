// `constellation`: one binary, subcommands (see README "Command line").
#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <memory>

#include "command.hpp"
#include "constellation/build_info.hpp"
#include "constellation/error.hpp"

namespace constellation::app {

std::vector<Command>& command_registry() {
  static std::vector<Command> commands;
  return commands;
}

json output_envelope(const std::string& command, int schema_version) {
  return {{"schema_version", schema_version}, {"command", command}, {"tool", tool_json()}};
}

void print_json(const json& j) { std::cout << j.dump(2) << '\n'; }

namespace {

// Every --seed is an unsigned 64-bit integer, and CLI11 converts "-1" to 2^64 - 1 without a
// word: a negative seed would silently run another seed than the one asked for.
void reject_negative_seeds(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (CLI::Option* seed = sub->get_option_no_throw("--seed"))
      seed->check(CLI::Validator(
          [](std::string& s) {
            return s.find('-') != std::string::npos
                       ? "must be a non-negative integer (got " + s + ")"
                       : std::string();
          },
          "UINT"));
    reject_negative_seeds(*sub);
  }
}

}  // namespace

}  // namespace constellation::app

int main(int argc, char** argv) {
  using namespace constellation;
  CLI::App app{"constellation: censored sampling of Gaussian policies under ReLU cost networks"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(build_info().version) + " (" +
                                        std::string(build_info().git_sha) + ")");
  auto& commands = app::command_registry();
  std::sort(commands.begin(), commands.end(),
            [](const app::Command& a, const app::Command& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<int()>>> runners;
  for (const auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.description);
    runners.emplace_back(sub, c.setup(*sub));
  }
  app::reject_negative_seeds(app);
  // CLI11 reports an unknown first word only as "A subcommand is required": name it.
  if (argc > 1 && argv[1][0] != '-' &&
      std::none_of(commands.begin(), commands.end(),
                   [&](const app::Command& c) { return c.name == argv[1]; })) {
    std::string known;
    for (const auto& c : commands) known += (known.empty() ? "" : ", ") + c.name;
    std::cerr << "constellation: error: unknown subcommand '" << argv[1] << "' (known: " << known
              << ")\n";
    return kExitUsage;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) return run();
  } catch (const InvalidInput& e) {
    std::cerr << "constellation: error: " << e.what() << '\n';
    return kExitInputError;
  } catch (const std::exception& e) {
    std::cerr << "constellation: internal error: " << e.what() << '\n';
    return kExitInternalError;
  }
  return kExitUsage;
}
