// A recording synthesised from ICT-FaceKit blendshape performances (issue 6,
// accuracy item 2): ~40 face markers at ICT vertices in a usual facial mocap
// layout (brows, forehead, eyelids, under-eyes, cheeks, nose, lips, jaw,
// chin) plus 4 rigid head markers, a smooth random performance, rigid head
// motion, markers in mm in a Z-up capture frame. Truth = the blendshape
// combination (cm, ICT frame).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/transform.h"

namespace exclone::test {

struct IctFace {
  Mesh mesh;
  BlendshapeSet shapes;
  std::vector<int> landmarks;        ///< the 68 Multi-PIE landmark vertices
  std::vector<int> mouth_loop;       ///< the 74-vertex mouth slit loop
  int corner_right = 6648, corner_left = 6684;
};

/// Loads neutral.obj, the expressions and regions_and_landmarks.txt from
/// the ICT folder (e.g. SharedData("faces/ict_facekit")).
IctFace LoadIctFace(const std::filesystem::path& folder);

struct IctMarker {
  std::string label;
  int vertex = -1;
};

/// ~40 face marker vertices (labels like "brow_in_R", "lip_up_mid").
std::vector<IctMarker> IctFaceMarkers(const IctFace& face);
/// 4 rigid head vertices that no blendshape moves (top, back, temples).
std::vector<IctMarker> IctRigidMarkers(const IctFace& face);

struct IctTakeOptions {
  int num_frames = 150;
  double noise_mm = 0.0;
  double dropout = 0.0;
  unsigned seed = 7;
};

struct IctTake {
  MarkerSequence sequence;
  std::vector<IctMarker> face_markers, rigid_markers;
  Sim3 capture_from_source;
  std::vector<Vertices> truth;  ///< per frame, ICT frame (cm), no head motion
  /// per frame, the blendshape weights of the truth (IctFace::shapes order)
  std::vector<std::vector<double>> weights;
};

IctTake MakeIctTake(const IctFace& face, const IctTakeOptions& options = {});

}  // namespace exclone::test
