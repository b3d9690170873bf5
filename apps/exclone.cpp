// exclone: one binary, one subcommand per pipeline step.
// main() is the only place that catches exceptions and turns them into exit
// codes (1: a runtime error such as a bad file, 2: a usage error).
#include <cstring>
#include <iostream>
#include <string>

#include "command_registry.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

namespace {

void PrintUsage() {
  std::cout << "exclone: facial performance capture and expression cloning\n\n"
               "Usage: exclone <command> [options]   (exclone <command> "
               "--help for its options)\n\nCommands:\n";
  for (const auto& c : exclone::cli::Commands()) {
    std::string name = c.name;
    name.resize(20, ' ');
    std::cout << "  " << name << c.description << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  exclone::SetLogLevel(exclone::LogLevel::kWarning);
  exclone::SetLogSink([](exclone::LogLevel level, std::string_view msg) {
    const char* tag = level >= exclone::LogLevel::kError     ? "error"
                      : level >= exclone::LogLevel::kWarning ? "warning"
                                                             : "info";
    std::cerr << "exclone: " << tag << ": " << msg << "\n";
  });
  if (argc < 2 || !std::strcmp(argv[1], "--help") ||
      !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
    PrintUsage();
    return argc < 2 ? 2 : 0;
  }
  if (!std::strcmp(argv[1], "--version")) {
    std::cout << "exclone " << EXCLONE_VERSION << "\n";
    return 0;
  }
  // Two-word commands ("synth head") are matched first.
  for (int words = 2; words >= 1; --words) {
    if (argc < 1 + words) continue;
    std::string name = argv[1];
    if (words == 2) name += std::string(" ") + argv[2];
    for (const auto& c : exclone::cli::Commands()) {
      if (c.name != name) continue;
      const std::string prog = "exclone " + name;
      std::vector<char*> args;
      args.push_back(const_cast<char*>(prog.c_str()));
      for (int i = 1 + words; i < argc; ++i) args.push_back(argv[i]);
      try {
        return c.run(static_cast<int>(args.size()), args.data());
      } catch (const exclone::Error& e) {
        std::cerr << "exclone " << name << ": error: " << e.what() << "\n";
        return 1;
      } catch (const std::exception& e) {
        std::cerr << "exclone " << name << ": internal error: " << e.what()
                  << "\n";
        return 1;
      }
    }
  }
  // A group word alone ("exclone synth") lists its subcommands.
  bool group = false;
  for (const auto& c : exclone::cli::Commands()) {
    if (c.name.rfind(std::string(argv[1]) + " ", 0) == 0) {
      if (!group) std::cout << "exclone " << argv[1] << " subcommands:\n";
      group = true;
      std::string name = c.name;
      name.resize(20, ' ');
      std::cout << "  " << name << c.description << "\n";
    }
  }
  if (group) return 0;
  std::cerr << "exclone: unknown command '" << argv[1]
            << "' (exclone --help lists the commands)\n";
  return 2;
}
