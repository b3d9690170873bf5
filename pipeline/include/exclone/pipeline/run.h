// `exclone run` / `exclone demo`: replay one recorded session end to end —
// bind (if no map), solve, clone onto each target, write every output and a
// contact sheet, and time each stage. Output layout:
//   OUT/source/   marker_map.json, binding.json (if bound), animation.pc2,
//                 head_pose.csv, head_pose.json, summary.json
//   OUT/<target>/ animation.pc2, target.glb, source_landmarks.json,
//                 target_landmarks.json (automatic search), summary.json
//   OUT/contact_sheet.png  chosen frames, source over the targets, titled
//   OUT/report.json        stage timings and per-target figures
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "exclone/core/progress.h"
#include "exclone/pipeline/stages.h"

namespace exclone::pipeline {

struct RunTarget {
  std::string spec;                  ///< mesh file or builtin:STYLE,...
  std::filesystem::path landmarks;   ///< optional landmarks file
  std::string name;                  ///< optional output name
};

struct RunOptions {
  std::string recording;             ///< C3D/TRC/CSV or builtin:tour,...
  std::filesystem::path map;         ///< optional marker map (else bind)
  std::string source = "builtin:human";
  std::filesystem::path source_landmarks;
  std::vector<RunTarget> targets;    ///< at least one
  std::filesystem::path out;
  std::filesystem::path cache;       ///< optional operator cache folder
  std::string title;                 ///< contact sheet title (default: made up)
  PipelineOptions pipeline;
  /// Stages report here ("solve", "clone <target>", "contact sheet").
  ProgressCallback progress;

  bool Check(std::string* why = nullptr) const;
};

struct StageTime {
  std::string stage;
  double seconds = 0;
};

struct RunTargetSummary {
  std::string name;
  int vertices = 0;
  int landmarks = 0;
  int forward_misses = 0, reverse_misses = 0;
  bool operator_cached = false;
  double build_seconds = 0;       ///< landmarks + operator (0 when cached)
  double per_frame_ms = 0;        ///< applying the operator
  double reference_error_percent = -1;
  int flipped_triangles_max = 0;
  bool glb = false;
};

struct RunSummary {
  std::string recording;
  int frames = 0;
  double frame_rate = 0;
  int markers = 0;
  bool bound = false;
  double rms_residual_mm = 0;
  double source_error_percent = -1;
  int source_vertices = 0;
  std::vector<RunTargetSummary> targets;
  std::vector<StageTime> stages;  ///< in order
  bool contact_sheet = false;
  std::string contact_sheet_note;  ///< why it was skipped
  std::vector<std::string> warnings;
  double total_seconds = 0;

  /// A few lines for a terminal.
  std::string BriefReport() const;
};

/// Runs the job; writes OUT/report.json last.
/// \throws InvalidInputError for bad options, as the stages otherwise.
RunSummary RunPipeline(const RunOptions& options);

/// report.json text (timings included).
std::string RunReportJson(const RunSummary& summary);

/// The embedded default `exclone demo` runs: recordings/speech.c3d with its
/// marker map (found from `repository_root`), the built-in human source and
/// three built-in targets of other styles and tessellations.
RunOptions DemoRunOptions(const std::filesystem::path& repository_root,
                          const std::filesystem::path& out);

}  // namespace exclone::pipeline
