// glTF 2.0 binary (.glb) export: one mesh (triangulated; vertex i of the
// file is vertex i of the neutral, no welding or splitting), its blendshapes
// as named morph targets, and animations of the morph weights.
//
// Morph target names are stored as mesh.extras.targetNames (the convention
// three.js, Blender and Assimp read), in order: the blendshapes (names kept,
// e.g. ARKit "jawOpen"), then the dense animation's targets.
//
// Dense animations (core Animation, #frames × #V×3) are stored by one of:
//  - DenseScheme::kPcaBasis (default): K morph targets = a principal motion
//    basis (dense_basis.h) chosen so the largest per-vertex error is at most
//    DenseAnimationOptions::max_error, plus one weight curve per target,
//    LINEAR-interpolated (positions are linear in the weights, so frames are
//    reproduced within the bound and in-between times interpolate
//    linearly). Size ≈ 12·K·#V + 4·K·#frames bytes (K = 24 for 11k vertices
//    ⇒ ~3 MB for any length).
//  - DenseScheme::kPerFrameMorphs: one morph target per frame (exact up to
//    float32) and STEP-interpolated one-hot weights. Size ≈ 12·#V·#frames
//    (40 MB for 300 frames of 11k vertices); meant for short clips.
// The scheme, K and the measured error are written to
// asset.extras.exclone_dense so readers can tell.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"

#include <cstdint>
#include <filesystem>
#include <string>

#include <Eigen/Core>

namespace exclone::interchange {

enum class DenseScheme { kPcaBasis, kPerFrameMorphs };

struct DenseAnimationOptions {
  DenseScheme scheme = DenseScheme::kPcaBasis;
  /// kPcaBasis: largest allowed per-vertex error (mesh units; 1e-3 cm =
  /// 0.01 mm for the ICT and built-in heads).
  double max_error = 1e-3;
  /// kPcaBasis: cap on K (K ≤ #frames always). A solved-and-cloned take
  /// is linear in its markers' displacements, so K ≈ 3 × #markers (≈ 120)
  /// reproduces it; 64 left ≈ 0.9 mm errors on the demo's targets.
  int max_components = 256;
  bool Check(std::string* why = nullptr) const;
};

struct GlbContent {
  Mesh neutral;               ///< polygons are fan-triangulated for glTF
  BlendshapeSet blendshapes;  ///< may be empty
  /// #frames×#shapes blendshape weights over time (may be empty).
  Eigen::MatrixXd blendshape_weights;
  Animation
      dense;  ///< dense animation on the neutral's vertices (may be empty)
  /// Frame rate of blendshape_weights (the dense animation has its own).
  double weights_frame_rate = 30.0;
  std::string name = "exclone";  ///< mesh, node and animation name
};

struct GlbExportSummary {
  int num_vertices = 0;
  int num_triangles = 0;
  int num_blendshape_targets = 0;
  int num_dense_targets = 0;   ///< K (PCA) or #frames (per-frame)
  int num_frames = 0;          ///< keyframes of the animation (0: none)
  double dense_max_error = 0;  ///< measured, mesh units (PCA; 0 per-frame)
  double dense_rms_error = 0;
  bool dense_met_tolerance = true;
  std::uintmax_t file_bytes = 0;
};

/// True when this build has tinygltf.
bool HaveGltfExport();

/// Writes a .glb atomically.
/// \throws InvalidInputError if the neutral has no faces or non-finite
///         positions, a blendshape or the dense animation has another vertex
///         count, blendshape_weights has a column count other than the
///         number of shapes, both weights and a dense animation are given
///         with different frame counts, or options.Check() fails; IoError if
///         writing fails or this build has no tinygltf.
GlbExportSummary WriteGlb(const std::filesystem::path& path,
                          const GlbContent& content,
                          const DenseAnimationOptions& options = {});

}  // namespace exclone::interchange
