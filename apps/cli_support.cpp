#include "cli_support.h"

#include <cstdio>
#include <iostream>

#include <unistd.h>

namespace exclone::cli {

int Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return -1;
}

ProgressBar::ProgressBar(std::string label, bool force)
    : label_(std::move(label)),
      enabled_(force || ::isatty(STDERR_FILENO)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::seconds(1)) {}

ProgressBar::~ProgressBar() { Finish(); }

bool ProgressBar::Update(const Progress& progress) {
  if (!enabled_) return true;
  const auto now = std::chrono::steady_clock::now();
  const bool last = progress.total > 0 && progress.done >= progress.total;
  if (!last && now - last_draw_ < std::chrono::milliseconds(100)) return true;
  last_draw_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double fraction =
      progress.total ? double(progress.done) / double(progress.total) : 0.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth);
  std::string bar(filled, '#');
  bar.resize(kWidth, '-');
  const double rate = elapsed > 0 ? progress.done / elapsed : 0.0;
  const double left =
      rate > 0 && progress.total ? (progress.total - progress.done) / rate : 0;
  std::fprintf(stderr, "\r%s %s [%s] %zu/%zu  %.1f/s  %.0fs left   ",
               label_.c_str(), progress.stage.c_str(), bar.c_str(),
               progress.done, progress.total, rate, left);
  std::fflush(stderr);
  return true;
}

ProgressCallback ProgressBar::Callback() {
  return [this](const Progress& p) { return Update(p); };
}

void ProgressBar::Finish() {
  if (enabled_ && !finished_) {
    std::fprintf(stderr, "\n");
    finished_ = true;
  }
}

}  // namespace exclone::cli
