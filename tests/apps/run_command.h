// Runs a registered exclone subcommand the way the binary does (argv[0] is
// "exclone <name>"), for the apps tests.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "command_registry.h"

namespace exclone::cli {

/// The command's exit code; a test failure and -1 if it is not registered.
inline int RunCommand(const std::string& name, std::vector<std::string> args) {
  for (const Command& c : Commands()) {
    if (c.name != name) continue;
    args.insert(args.begin(), "exclone " + name);
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    return c.run(static_cast<int>(argv.size()), argv.data());
  }
  ADD_FAILURE() << name << " is not registered";
  return -1;
}

/// RunCommand with stdout captured into `out`.
inline int RunCommandCapturingStdout(const std::string& name,
                                     std::vector<std::string> args,
                                     std::string* out) {
  ::testing::internal::CaptureStdout();
  const int rc = RunCommand(name, std::move(args));
  *out = ::testing::internal::GetCapturedStdout();
  return rc;
}

}  // namespace exclone::cli
