// exclone synth head: writes a built-in procedural head, its expressions and
// its landmarks to a folder.
#include "exclone/synth/head_export.h"
#include "exclone/synth/procedural_head.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

int RunSynthHead(int argc, char** argv) {
  CLI::App app(
      "Write a built-in procedural head (head.obj), its expression "
      "blendshapes (expressions/<name>.obj) and landmarks.json");
  std::string style = "human", tessellation = "regular", out;
  synth::HeadOptions options;
  app.add_option("--style", style, "human | big-ears | wide-mouth | long-snout")
      ->capture_default_str();
  app.add_option("--tessellation", tessellation, "regular | jittered")
      ->capture_default_str();
  app.add_option("--resolution", options.resolution,
                 "grid points around the head (24..1024)")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "seed of the jittered tessellation")
      ->capture_default_str();
  app.add_option("--out", out, "output folder")->required();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  options.style = synth::ParseStyle(style);
  options.tessellation = synth::ParseTessellation(tessellation);
  std::string why;
  if (!options.Check(&why)) {
    std::cerr << "exclone synth head: " << why << "\n";
    return 2;
  }
  const synth::SynthHead head = synth::MakeHead(options);
  const synth::HeadExportSummary s = synth::WriteHeadFolder(out, head);
  std::cout << "head " << style << " (" << tessellation << ", resolution "
            << options.resolution << "): " << s.num_vertices << " vertices, "
            << s.num_faces << " polygons, " << s.num_lip_pairs
            << " duplicated lip-line vertex pairs, " << s.num_expressions
            << " expressions\n";
  for (const auto& f : s.files) std::cout << "wrote " << f.string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("synth head",
                         "write a built-in procedural head with expressions",
                         RunSynthHead);

}  // namespace
}  // namespace exclone::cli
