// Helpers shared by the subcommands: CLI11 parsing with uniform error
// handling, a terminal progress bar, and the log sink that prints library
// warnings to stderr.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

#include <CLI/CLI.hpp>

#include "exclone/core/progress.h"

namespace exclone::cli {

/// Parses argv with `app`. Returns -1 when the command should run, otherwise
/// the exit code to return (0 after --help, 2 after a usage error).
int Parse(CLI::App& app, int argc, char** argv);

/// A single-line progress bar on stderr, redrawn at most ~10 times a second;
/// silent when stderr is not a terminal unless `force` is set.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label, bool force = false);
  ~ProgressBar();
  /// Usable as a ProgressCallback; always returns true.
  bool Update(const Progress& progress);
  ProgressCallback Callback();
  void Finish();

 private:
  std::string label_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace exclone::cli
