// File-level cloning jobs behind `exclone clone` and `exclone evaluate`:
// read meshes, landmarks, blendshapes or PC2 animations, build or load a
// CloneOperator, write the results and a summary.json. The CLI only parses
// arguments and calls these (STYLE.md §14).
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "exclone/clone/clone_operator.h"
#include "exclone/clone/evaluate.h"
#include "exclone/core/progress.h"

namespace exclone::clone {

struct CloneJobOptions {
  // Build mode: the meshes (and landmark files, or neither). Operator mode:
  // operator_path instead, and optionally `target`, the operator's target
  // mesh (checked against its neutral): blendshape outputs and the repair
  // of inverted triangles need its faces.
  std::filesystem::path source;            ///< source neutral mesh
  std::filesystem::path source_landmarks;  ///< JSON (landmarks.h)
  std::filesystem::path target;            ///< target neutral mesh
  std::filesystem::path target_landmarks;
  std::filesystem::path operator_path;     ///< a saved operator to apply
  // Exactly one input motion.
  std::filesystem::path blendshapes;  ///< folder of OBJs in the source order
  std::filesystem::path animation;    ///< PC2 of absolute source positions
  std::filesystem::path out;           ///< output folder (created)
  std::filesystem::path save_operator;  ///< optional: where to save it
  double frame_rate = 30.0;  ///< recorded for PC2 input (PC2 has none)
  CloneOptions clone;
  /// The up and forward axes of each mesh ("x", "-y", …; both empty: the
  /// convention, +Y up and +Z forward). They orient the automatic landmark
  /// search (without landmark files; without axes a mesh clearly not in
  /// the convention is refused), set CloneOptions::source_up / target_up
  /// (the lips) and, for the target, the projection axis if it was left
  /// vertical. The meshes are not rotated: the landmarks and every output
  /// stay in each mesh's own frame (the morph's affine term and the
  /// global-affine adjustment carry the rotation between the two).
  std::string source_up, source_forward, target_up, target_forward;
  /// Threads applying the operator (ApplyAnimation over ranges of frames,
  /// ApplyMotion per blendshape; 0: one per hardware thread). The outputs
  /// do not depend on it.
  int apply_threads = 0;
  /// Outputs (each blendshape, each frame of an animation cloned from a
  /// built operator; a saved operator has no target faces): where one turns
  /// triangles inside out
  /// (InvertedTriangles, core/flip_repair.h: against the surface on their
  /// side of any fold, so a hinge that opens is not counted), the rings
  /// around them are re-solved as-rigid-as-possible with the border held,
  /// growing up to this many rings (RepairInvertedTriangles); 0: off. The
  /// repair is not linear (shapes mixed later may fold again where their
  /// sum does).
  int flip_repair_rings = 6;
  /// Operator mode: replace the saved operator's part rules by
  /// clone.part_motion and clone.part_motion_overrides (build mode always
  /// uses them).
  bool set_part_rules = false;

  bool Check(std::string* why = nullptr) const;
};

struct CloneJobResult {
  CloneSummary summary;     ///< empty counts in operator mode
  int num_outputs = 0;      ///< blendshapes or frames written
  double seconds_apply = 0;  ///< applying the operator to all inputs
  int flipped_triangles_max = 0;  ///< largest count over the outputs
  /// Triangles inside out (flip_repair.h) summed over the outputs
  /// (blendshapes or frames) before and after the repair, and the outputs
  /// repaired.
  int inverted_before = 0, inverted_after = 0, outputs_repaired = 0;
  std::filesystem::path summary_path;
  /// Without landmark files: the automatic search's report (§3,
  /// landmark_search.h); its landmarks are written to
  /// <out>/source_landmarks.json and <out>/target_landmarks.json.
  std::string automatic_landmarks;
};

/// The clone options of meshes whose up and forward axes are named ("z",
/// "-y", …; empty: not named), as `exclone clone --source-up/--target-up`
/// or the landmark search's auto_orient give them: the lips' up of each
/// (source_up / target_up, target_up_from_landmarks off), and the target's
/// projection axis along its up when it was the default +Y.
/// \throws InvalidInputError for an unknown name or parallel axes.
void SetMeshAxes(const std::string& source_up, const std::string& source_forward,
                 const std::string& target_up, const std::string& target_forward,
                 CloneOptions* options);

/// Runs the job and writes <out>/<blendshape>.obj (target topology) or
/// <out>/<animation stem>.pc2, plus <out>/summary.json.
/// \throws InvalidInputError / IoError naming the file or the option.
CloneJobResult RunCloneJob(const CloneJobOptions& options,
                           const ProgressCallback& progress = {});

/// How ClonePc2Animation went.
struct StreamedAnimation {
  int num_frames = 0;     ///< frames cloned and written
  int block_frames = 0;   ///< frames held in memory at a time
  double frame_rate = 0;  ///< of the input (PC2 sample rate applied)
};

/// Clones the PC2 animation of absolute source positions at `in` into a PC2
/// of absolute target positions at `out`, a block of frames at a time, so
/// that memory holds one block (about `block_bytes` of source and target
/// frames together, at least one frame) instead of the whole take: the
/// output file equals WritePc2(out, op.ApplyAnimation(ReadPc2(in))) byte
/// for byte. `out` appears only when every frame was written (atomically);
/// a failure or a cancel (progress returning false: InvalidInputError
/// "cancelled") leaves no file there.
/// \param num_threads as ApplyAnimation's.
/// \throws IoError naming `in` (malformed, short, non-finite) or `out`;
///         InvalidInputError if the vertex count is not the operator's
///         source count (naming `in`).
/// \param per_block if set, called on every block of cloned frames before
///        it is written (frames × 3·#V_target floats of absolute target
///        positions, xyz interleaved, and the frame count; it may change
///        them): the clone job's repair of inverted triangles
///        (RepairFrames). The file then holds what it left.
StreamedAnimation ClonePc2Animation(const CloneOperator& op,
                                    const std::filesystem::path& in,
                                    const std::filesystem::path& out,
                                    double frame_rate = 30.0,
                                    int num_threads = 0,
                                    const ProgressCallback& progress = {},
                                    std::size_t block_bytes = std::size_t(64) << 20,
                                    const std::function<void(float*, int)>& per_block = {});

/// What RepairFrames did, summed over the frames.
struct FrameRepairStats {
  int inverted_before = 0;  ///< triangles inside out (core/flip_repair.h)
  int inverted_after = 0;
  int frames_repaired = 0;  ///< frames that had any
};
/// Repairs the inverted triangles of cloned frames in place: per frame
/// RepairInvertedTriangles(target, ..., max_rings) against the target
/// neutral; frames without an inverted triangle are left as they are.
/// \param frames num_frames × 3·#V floats of absolute positions (xyz
///        interleaved, the layout of Animation::frames).
/// \param num_threads frames repaired in parallel (0: one per hardware
///        thread); the result does not depend on it.
/// \pre target has faces; max_rings >= 1.
FrameRepairStats RepairFrames(const Mesh& target, int max_rings, float* frames,
                              int num_frames, int num_threads = 0);

struct EvaluateJobOptions {
  std::filesystem::path result;     ///< folder of result OBJs
  std::filesystem::path reference;  ///< folder of reference OBJs (same names)
  std::filesystem::path mesh;       ///< the target neutral (faces optional)
  EvaluationOptions evaluation;
};

/// Scores every reference OBJ against the result OBJ of the same name.
/// \throws IoError naming the missing or malformed files.
EvaluationReport RunEvaluateJob(const EvaluateJobOptions& options);

/// The report as JSON text (per expression and means).
std::string EvaluationReportJson(const EvaluationReport& report);
/// The summary as JSON text (what summary.json holds).
std::string CloneSummaryJson(const CloneJobResult& result);

}  // namespace exclone::clone
