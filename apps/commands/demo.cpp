// exclone demo --out DIR: the main job on the embedded default.
//
// Generates the built-in source head (human style, regular tessellation)
// with its expressions and two built-in targets of other proportions and
// mesh structure, writes them, and prints what it did with timings.
#include <chrono>
#include <filesystem>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/synth/head_export.h"
#include "exclone/synth/procedural_head.h"

namespace exclone::cli {
namespace {
namespace fs = std::filesystem;

struct DemoOptions {
  fs::path out = "demo-out";
  int resolution = 96;
};

struct DemoHead {
  const char* role;
  synth::HeadOptions options;
};

int RunDemoImpl(const DemoOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  std::vector<DemoHead> heads = {
      {"source", {synth::HeadStyle::kHuman, synth::Tessellation::kRegular,
                  options.resolution, 1}},
      {"target_big_ears",
       {synth::HeadStyle::kBigEars, synth::Tessellation::kJittered,
        options.resolution, 7}},
      {"target_long_snout",
       {synth::HeadStyle::kLongSnout, synth::Tessellation::kJittered,
        options.resolution * 3 / 4, 11}},
  };
  std::cout << "exclone demo: writing the built-in heads to "
            << options.out.string()
            << "\n";
  for (const DemoHead& h : heads) {
    const auto t0 = Clock::now();
    const synth::SynthHead head = synth::MakeHead(h.options);
    const auto summary = synth::WriteHeadFolder(options.out / h.role, head);
    const double ms =
        std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::cout << "  " << h.role << ": " << synth::StyleName(h.options.style)
              << " head, " << synth::TessellationName(h.options.tessellation)
              << " tessellation, " << summary.num_vertices << " vertices, "
              << summary.num_faces << " polygons, " << summary.num_expressions
              << " expressions, " << summary.num_lip_pairs
              << " lip contact pairs -> " << (options.out / h.role).string()
              << " (" << static_cast<int>(ms) << " ms)\n";
  }
  const double s =
      std::chrono::duration<double>(Clock::now() - start).count();
  std::cout << "done in " << s << " s\n";
  return 0;
}

int RunDemo(int argc, char** argv) {
  CLI::App app(
      "Run the main job on the embedded default (built-in heads, expressions "
      "and recordings); needs no outside data");
  DemoOptions options;
  std::string out = options.out.string();
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--resolution", options.resolution,
                 "built-in head resolution (grid points around the head)")
      ->capture_default_str()
      ->check(CLI::Range(24, 512));
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  options.out = out;
  return RunDemoImpl(options);
}

EXCLONE_REGISTER_COMMAND("demo",
                         "run the main job on the embedded default",
                         RunDemo);

}  // namespace
}  // namespace exclone::cli
