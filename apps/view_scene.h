// The scene behind `exclone view` / `exclone render` when it needs more than
// the viewer module knows: live cloning through a saved (or freshly built)
// clone operator, the deformed source (Noh & Neumann 2001, figure 12),
// recorded markers with their bound positions, and the re-clone step of the
// landmark editing loop. The viewer depends on core only; this glue lives in
// apps because it links clone, capture and solve.
#pragma once

#include "exclone/clone/clone_operator.h"
#include "exclone/viewer/scene_files.h"

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace exclone::cli {

struct ViewSceneOptions {
  viewer::SceneFiles files;  ///< meshes, animations, landmarks, reference
  /// A saved clone operator (CloneOperator::Save): every target frame is
  /// computed from the source frame at playback time (live cloning).
  std::filesystem::path operator_path;
  /// Build the operator from the two landmark files at start (live cloning
  /// without a saved operator).
  bool build_operator = false;
  /// Mesh of the deformed source (source topology, #Vs vertices) for the
  /// figure-12 view when the operator is loaded (a loaded operator does not
  /// store it; a built one does).
  std::filesystem::path deformed_source;
  /// Show the deformed source as a wireframe over the target (key w)
  /// instead of in a third view.
  bool deformed_source_overlay = false;
  /// Marker recording (C3D / TRC / CSV, mm) and its marker map (solve's
  /// JSON, bound to the source mesh): recorded markers (green) and the
  /// bound points on the source (orange) in the source view.
  std::filesystem::path recording;
  std::filesystem::path marker_map;
  clone::CloneOptions clone;  ///< used when (re)building the operator

  bool Check(std::string* why = nullptr) const;
};

struct ViewScene {
  viewer::Scene scene;
  /// Rebuilds the operator from the scene's landmarks (the viewer's key u),
  /// or empty when there is no target. Returns a status line.
  std::function<std::string(viewer::Scene*)> reclone;
  /// The operator in use (nullptr until one is loaded or built); re-cloning
  /// replaces it.
  std::shared_ptr<std::shared_ptr<const clone::CloneOperator>> current;
  std::vector<std::string> notes;  ///< what was set up, for the app to print
};

/// Mesh indices in the scene built by BuildViewScene.
constexpr int kSourceMesh = 0;
constexpr int kTargetMesh = 1;

/// Loads the files and wires the live parts (see ViewSceneOptions).
/// \throws IoError / InvalidInputError naming the file or the mismatch
///         (e.g. an operator for another vertex count).
ViewScene BuildViewScene(const ViewSceneOptions& options);

/// The mapper source frame (#Vs×3, absolute) → target frame (#Vt×3,
/// absolute): target_neutral + M·(frame − source_neutral), one sparse product.
viewer::FrameMapper LiveCloneMapper(
    std::shared_ptr<const clone::CloneOperator> op);

/// Builds an operator from the viewer landmarks of source and target that
/// share a name (the others are listed in `unmatched`).
/// \throws InvalidInputError with fewer than 4 shared names; as
///         CloneOperator::Build.
clone::CloneOperator BuildOperatorFromScene(const viewer::Scene& scene,
                                            const clone::CloneOptions& options,
                                            std::vector<std::string>* unmatched,
                                            clone::CloneSummary* summary);

}  // namespace exclone::cli
