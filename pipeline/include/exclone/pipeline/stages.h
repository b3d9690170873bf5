// The stages of the end-to-end job, shared by `exclone run`, `exclone batch`
// and `exclone demo` (the same library calls `exclone bind`, `solve` and
// `clone` make):
//
//   SolveRecording       bind (if no map) + solve every frame onto the source
//   BuildOrLoadOperator  automatic landmarks (or given) + CloneOperator::Build,
//                        cached on disk under a hash of its inputs' content
//   CloneToTarget        apply the operator to the source animation, write
//                        PC2 + glb + summary, score against references
//
// Every file is written atomically, and no output file holds a timing or a
// timestamp (those go to the reports), so re-running a job, with any number
// of threads or shards, gives byte-identical outputs. A stage's folder is
// complete once its summary.json exists (it is written last).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/animation.h"
#include "exclone/core/progress.h"
#include "exclone/core/transform.h"
#include "exclone/pipeline/inputs.h"
#include "exclone/solve/binding.h"
#include "exclone/solve/take.h"

namespace exclone::pipeline {

struct PipelineOptions {
  solve::BindingOptions binding;  ///< used when a recording has no map
  /// Bind also within the face region the landmark search finds and keep
  /// the closer fit (face_binding.h); false: the whole mesh only.
  bool bind_to_face_region = true;
  /// The per-frame fit (single-threaded, deterministic). `progress` is
  /// ignored: pass a callback to SolveRecording instead.
  solve::SolveTakeOptions solve;
  /// The clone options, with two closest-point refinement passes of the RBF
  /// morph (CloneOptions::icp_iterations; `exclone clone` defaults to 8,
  /// annealed; 0 is the paper): on the built-in targets they remove the spikes under the chin
  /// where the reverse projection misses (demo: flipped triangles 217 -> 53
  /// on big-ears, 43 -> 0 on wide-mouth, 48 -> 13 on long-snout) and lower
  /// the eq. 20 error slightly (54 -> 52 %, 63 -> 61 %, 86 -> 84 %).
  exclone::clone::CloneOptions clone = [] {
    exclone::clone::CloneOptions c;
    c.icp_iterations = 2;
    return c;
  }();
  /// Cloned frames that turn target triangles inside out get the rings
  /// around them re-solved as-rigid-as-possible, up to this many rings
  /// (as `exclone clone --flip-repair-rings`); 0: the linear clone.
  int target_flip_repair_rings = 6;
  bool write_glb = true;  ///< per target, when this build has glTF export
  bool contact_sheet = true;
  int sheet_frames = 8;    ///< tiles of the contact sheet
  int sheet_columns = 4;
  int tile_width = 220;    ///< pixels
  int view_height = 200;   ///< pixels per stacked view in a tile

  bool Check(std::string* why = nullptr) const;
};

/// A solved recording (the source animation).
struct SolvedRecording {
  Animation animation;  ///< source mesh per frame, head-stabilised
  bool loaded = false;  ///< read back from an earlier run's outputs
  bool bound = false;   ///< the marker map was made by BindMarkers
  double bind_seconds = 0;
  double solve_seconds = 0;
  double rms_residual_mm = 0;  ///< over solved frames
  int num_markers = 0;
  /// eq. 20 error (%) of the solved source against the exact motion, when
  /// the recording is built in and was performed on this very source head;
  /// < 0 otherwise.
  double reference_error_percent = -1;
  std::vector<std::string> warnings;
};

/// Binds (if the recording has no map), solves and writes to `dir`:
/// marker_map.json, binding.json (when bound), animation.pc2, head_pose.csv,
/// head_pose.json and, last, summary.json (TakeSummaryJson without timings).
/// \throws as solve::BindMarkers / SolveTake, IoError on write failures.
SolvedRecording SolveRecording(const RecordingInput& recording,
                               const FaceInput& source,
                               const PipelineOptions& options,
                               const std::filesystem::path& dir,
                               const ProgressCallback& progress = {});

/// The outputs of an earlier SolveRecording in `dir` if its summary.json
/// exists (nullopt otherwise); the animation is read back from
/// animation.pc2 (PC2 holds float32, as the solve does, so it is exact).
/// \throws IoError if summary.json exists but animation.pc2 is unreadable or
///         does not fit the source.
std::optional<SolvedRecording> LoadSolvedRecording(
    const std::filesystem::path& dir, const FaceInput& source,
    double frame_rate);

/// What an operator build found (from its summary; kept in the cache).
struct OperatorFigures {
  int num_landmarks = 0;
  int num_lip_correspondences = 0;
  int forward_misses = 0;  ///< projection rays that missed (closest point used)
  int reverse_misses = 0;
  std::string landmark_report;  ///< automatic search: BriefReport()
};

struct OperatorEntry {
  clone::CloneOperator op;
  std::string key;          ///< OperatorKey()
  bool from_cache = false;  ///< loaded, not built
  double build_seconds = 0;  ///< of the build (the cached build's, if cached)
  double load_seconds = 0;   ///< reading the cache entry
  /// Deterministic clone summary (CloneSummaryJson minus timings) and the
  /// landmark files written next to each clone (empty if given as files).
  std::string summary_json;
  std::string source_landmarks_json, target_landmarks_json;
  OperatorFigures figures;
};

/// The cache key: a hash of the source and target mesh contents, of the
/// landmark files' bytes (or "automatic"), of every clone option the
/// operator depends on (all but the thread counts) and of a format version.
std::string OperatorKey(const FaceInput& source, const FaceInput& target,
                        const clone::CloneOptions& options);

/// Loads the operator from `cache_dir`/<key>/ if a complete entry exists,
/// else finds landmarks (given files or the §3 search), builds it and, if
/// `cache_dir` is not empty, stores it there (each file atomically; the
/// entry is complete once its entry.json exists).
/// \throws as clone::CloneOperator::Build / Load, IoError.
OperatorEntry BuildOrLoadOperator(const FaceInput& source,
                                  const FaceInput& target,
                                  const clone::CloneOptions& options,
                                  const std::filesystem::path& cache_dir);

struct TargetResult {
  std::string name;
  int num_vertices = 0;
  int num_frames = 0;
  Animation animation;  ///< the cloned animation (absolute target positions)
  double apply_seconds = 0;  ///< all frames
  double write_seconds = 0;  ///< PC2 + glb
  bool glb_written = false;
  int flipped_triangles_max = 0;  ///< over the frames, vs the target neutral
  /// Triangles inside out (core/flip_repair.h) summed over the frames
  /// before and after the repair (PipelineOptions::target_flip_repair_rings).
  int inverted_before = 0, inverted_after = 0;
  /// Mean eq. 20 error (%) over the frames against the exact target motion
  /// (built-in recording and built-in target); < 0 when there is none.
  double reference_error_percent = -1;
};

/// Clones the solved source animation onto a target and writes to `dir`:
/// animation.pc2, target.glb (if enabled and built), the landmark files of
/// an automatic search, and the summary (see TargetSummaryJson) — but not
/// summary.json itself, so the caller can add a contact sheet first and
/// then mark the folder complete with WriteTargetSummary.
TargetResult CloneToTarget(const OperatorEntry& op, const FaceInput& target,
                           const SolvedRecording& solved,
                           const RecordingInput& recording,
                           const PipelineOptions& options,
                           const std::filesystem::path& dir);

/// The target's summary.json text: the operator's summary, the operator key,
/// frames, flipped triangles and the reference error (no timings).
std::string TargetSummaryJson(const OperatorEntry& op,
                              const TargetResult& result);
/// Writes `dir`/summary.json atomically (marks the folder complete).
void WriteSummary(const std::filesystem::path& dir, const std::string& json);

/// Frames for a contact sheet: the frame of largest mean displacement from
/// `neutral` in each of `count` equal parts of the animation (sorted,
/// distinct; all frames if there are fewer).
std::vector<int> ChooseSheetFrames(const Animation& animation,
                                   const Vertices& neutral, int count);

}  // namespace exclone::pipeline
