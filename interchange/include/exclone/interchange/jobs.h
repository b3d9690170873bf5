// The testable cores of `exclone export`, `exclone import` and
// `exclone controls` (apps/commands/*.cpp only parse arguments).
#pragma once

#include "exclone/interchange/gltf_export.h"
#include "exclone/interchange/import.h"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace exclone::interchange {

/// Reads a dense animation by extension: .pc2 (ReadPc2) or .mdd (ReadMdd).
/// \throws IoError for other extensions or unreadable files.
Animation ReadAnimation(const std::filesystem::path& path,
                        double frame_rate = 30.0);

struct ExportJob {
  std::filesystem::path mesh;         ///< neutral (.obj/.ply or via Assimp)
  std::filesystem::path blendshapes;  ///< optional folder of <name>.obj
  std::filesystem::path animation;    ///< optional .pc2/.mdd
  double frame_rate = 30.0;           ///< for .pc2 (which has none)
  /// .glb, .mdd, .pc2, or anything else = folder of an OBJ sequence
  /// (frame_0000.obj ...; the neutral alone if no animation).
  std::filesystem::path out;
  DenseAnimationOptions dense;
};

struct ExportJobSummary {
  std::string format;  ///< "glb", "mdd", "pc2", "obj-sequence"
  int num_vertices = 0;
  int num_blendshapes = 0;
  int num_frames = 0;
  GlbExportSummary glb;  ///< for "glb"
  std::uintmax_t bytes = 0;
};

/// \throws InvalidInputError if a point cache output is asked without an
///         animation or sizes differ; IoError from the readers/writers.
ExportJobSummary RunExportJob(const ExportJob& job);

struct ImportJob {
  std::filesystem::path input;
  std::filesystem::path out;  ///< folder: mesh.obj + blendshapes/<name>.obj
  ImportOptions options;
};

/// Imports and writes <out>/mesh.obj and <out>/blendshapes/<name>.obj
/// (only if there are morph targets; names made file-safe: characters other
/// than [A-Za-z0-9_.-] become '_'). \throws as ImportMesh and the writers.
ImportSummary RunImportJob(const ImportJob& job);

struct ControlsJob {
  std::filesystem::path mesh;       ///< neutral
  std::filesystem::path animation;  ///< .pc2/.mdd on the neutral's vertices
  double frame_rate = 30.0;         ///< for .pc2
  /// Extra animations mixed in as motion vectors with constant weights.
  std::vector<std::pair<std::filesystem::path, double>> mix;
  double intensity = 1.0;
  std::map<std::string, double> region_gains;
  std::filesystem::path regions_json;    ///< optional (region_io.h)
  std::filesystem::path landmarks_json;  ///< optional: default regions
  double lowpass_hz = 0;                 ///< 0: off
  int lowpass_order = 2;
  double speed = 1.0;
  std::filesystem::path out;  ///< .pc2 or .mdd
};

struct ControlsJobSummary {
  int num_vertices = 0;
  int frames_in = 0;
  int frames_out = 0;
  std::vector<std::string> regions;  ///< available region names
  std::vector<std::string> steps;    ///< what was applied, in order
};

/// Applies, in this order: mixing, intensity, low-pass, speed.
/// Region gains need regions_json or landmarks_json (default regions).
/// \throws InvalidInputError on bad options (naming the option), IoError
///         from the readers and writers.
ControlsJobSummary RunControlsJob(const ControlsJob& job);

}  // namespace exclone::interchange
