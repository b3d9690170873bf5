// The command table of the `exclone` binary (after COLMAP's exe/colmap.cc).
// Each subcommand lives in apps/commands/<name>.cpp, parses its arguments
// with CLI11 in Run<Name>(argc, argv) and calls a testable Run<Name>Impl.
// Commands register themselves with EXCLONE_REGISTER_COMMAND so adding one
// touches only its own file and the source list.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace exclone::cli {

struct Command {
  std::string name;         ///< e.g. "inspect" or "synth head"
  std::string description;  ///< one line for `exclone --help`
  std::function<int(int argc, char** argv)> run;  ///< argv[0] = command name
};

/// Adds a command; returns true so it can initialise a static.
bool RegisterCommand(Command command);
/// All registered commands, sorted by name.
std::vector<Command> Commands();

}  // namespace exclone::cli

#define EXCLONE_CONCAT_INNER(a, b) a##b
#define EXCLONE_CONCAT(a, b) EXCLONE_CONCAT_INNER(a, b)
#define EXCLONE_REGISTER_COMMAND(name, description, function)   \
  static const bool EXCLONE_CONCAT(exclone_registered_, __LINE__) = \
      ::exclone::cli::RegisterCommand({name, description, function})
