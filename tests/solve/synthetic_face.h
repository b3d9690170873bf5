// A synthetic face for solve tests with known dense truth (STYLE §11): a
// dome-shaped face mask (cm, +Y up, facing +Z) with a closed mouth slit
// (duplicated vertices along the lip contact line, so the lips touch in
// space but not in connectivity), analytic expression fields (jaw open,
// smile, brow raise), a rigid head motion and markers recorded in mm in a
// Z-up capture frame.
#pragma once

#include <random>
#include <vector>

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/transform.h"

namespace exclone::test {

struct SyntheticFace {
  Mesh mesh;
  /// Side of each vertex: +1 upper lip side (y > 0 or the upper copy of a
  /// slit vertex), −1 lower, 0 on y = 0 outside the slit.
  std::vector<int> side;
  double slit_half_width = 2.5;  ///< mouth corners at x = ±2.5 cm
  std::vector<int> upper_lip_vertices;  ///< middle 60 % of the upper lip, 1 cm deep
  std::vector<int> lower_lip_vertices;
};

/// `spacing` cm between grid vertices (0.5 → ~1100 vertices).
SyntheticFace MakeSyntheticFace(double spacing = 0.5);

/// Displacement (cm, #V×3) of expression e at weight 1: 0 jaw open (lower
/// face down 1 cm at the lip midline), 1 smile (corners up/out), 2 brow
/// raise, 3 lips pucker (both lips forward).
Vertices ExpressionField(const SyntheticFace& face, int expression);
constexpr int kNumSyntheticExpressions = 4;

struct SyntheticTakeOptions {
  int num_frames = 60;
  double noise_mm = 0.0;        ///< Gaussian noise per coordinate
  double dropout = 0.0;         ///< probability a sample is missing
  bool head_motion = true;
  unsigned seed = 42;
};

struct SyntheticTake {
  MarkerSequence sequence;         ///< mm, capture frame (Z up)
  std::vector<SurfacePoint> sites;  ///< true marker sites (face markers)
  std::vector<std::string> face_labels;
  std::vector<std::string> rigid_labels;
  Sim3 capture_from_source;         ///< at the neutral head pose
  std::vector<Vertices> truth;      ///< per frame, source frame (cm), no head motion
  std::vector<Rigid3> head_motion;  ///< capture_from_head per frame (frame 0 identity)
};

/// Frames 0..num_frames/10 are neutral (a hold); later frames mix the expressions with smooth weights.
/// Face markers: a regular pattern over the face plus lip markers on both
/// lips; four rigid markers off the surface (a head band).
SyntheticTake MakeSyntheticTake(const SyntheticFace& face,
                                const SyntheticTakeOptions& options = {});

/// The solve issue's dense error: RMS over the vertices that move in the
/// take (> 1e-3 cm from the neutral in some frame) of ‖solved − truth‖,
/// divided by the RMS of ‖truth − neutral‖ over the same vertices and
/// frames. \pre animation has take.truth.size() frames of mesh's vertices.
double DenseRelativeError(const SyntheticTake& take, const Mesh& mesh,
                          const Animation& animation);

}  // namespace exclone::test
