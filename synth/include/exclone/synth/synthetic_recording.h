// Synthetic marker recordings: markers at chosen surface points of a
// procedural head, moved by a scripted performance (expression weights over
// time) and rigid head motion, with noise and dropouts, together with the
// exact truth a solver should recover (dense animation, head poses, weights,
// marker map). After COLMAP's scene/synthetic.h: known truth in library code.
//
// Units and frames:
//  - the head and the dense animation are in the head frame, centimetres
//    (procedural_head.h: +Y up, face toward +Z, subject's left +X);
//  - markers are in millimetres in the capture frame (MarkerSequence):
//    marker = capture_from_head.Apply(10 · point_in_head_cm), with the
//    translation of capture_from_head in millimetres.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/transform.h"
#include "exclone/synth/procedural_head.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace exclone::synth {

/// Where one marker sits on a procedural head.
struct MarkerSite {
  std::string label;
  Vec2 parameter = Vec2(0.5, 0.5);  ///< (u, v) on the head surface
  /// For a site exactly on the lip contact line: +1 upper lip, −1 lower.
  int lip_side = 0;
  /// A head-stabilisation marker (forehead top, temples): no built-in
  /// expression moves it by more than 0.01 mm, only the head's motion does.
  bool rigid = false;
};

struct MarkerLayout {
  std::vector<MarkerSite> markers;
  int num_rigid() const;
};

/// A facial mocap layout of 40 face markers (brows, lids, cheeks, nose,
/// lips, mouth corners, chin, jaw) and 5 rigid markers (three on the top of
/// the forehead, one on each temple), placed by landmark or by angle so it
/// follows each style's proportions.
MarkerLayout DefaultMarkerLayout(HeadStyle style);

/// Parses a layout:
///   {"markers": [
///      {"label": "nose_tip", "landmark": "nose_tip"},
///      {"label": "cheek_L", "angles_deg": [azimuth, elevation]},
///      {"label": "lower_lip", "mouth": [fraction, elevation_deg]},
///      {"label": "forehead_C", "angles_deg": [0, 55], "rigid": true},
///      {"label": "p", "parameter": [u, v], "lip_side": 1}]}
/// `landmark` is a LandmarkNames() entry; `angles_deg` is the azimuth
/// (0 = front, +90 = subject's left) and elevation (+90 = top) from the head
/// centre; `mouth` is a fraction of the mouth half-width (+ toward +X) and an
/// elevation offset from the contact line, in degrees.
/// \throws IoError "<name>: <problem>" for malformed JSON, a missing label,
///         duplicate labels, an unknown landmark or no position.
MarkerLayout ParseMarkerLayout(const std::string& json,
                               const std::string& name,
                               HeadStyle style);
MarkerLayout ReadMarkerLayout(const std::filesystem::path& path,
                              HeadStyle style);
/// The layout as JSON (parameter form), readable by ParseMarkerLayout.
std::string MarkerLayoutJson(const MarkerLayout& layout);

/// Expression weights at one time; expressions not named are 0.
struct WeightKey {
  double time = 0;  ///< seconds
  std::vector<std::pair<std::string, double>> weights;
};
/// A rigid head pose at one time: rotation as XYZ Euler angles in degrees
/// (R = Rz·Ry·Rx, about the head centre) and translation in millimetres,
/// applied after `RecordingOptions::capture_from_head_rest`.
struct PoseKey {
  double time = 0;
  Vec3 rotation_deg = Vec3::Zero();
  Vec3 translation_mm = Vec3::Zero();
};

/// A scripted performance: keys sorted by time, interpolated with a smooth
/// (C1, cubic ease) curve between neighbouring keys and held before the first
/// and after the last key.
struct Performance {
  double frame_rate = 60.0;  ///< Hz
  double duration = 4.0;     ///< seconds; frames = round(duration·rate) + 1
  std::vector<WeightKey> weight_keys;
  std::vector<PoseKey> pose_keys;

  int num_frames() const;
  /// Weights in ExpressionNames() order at time t (seconds).
  std::vector<double> WeightsAt(double t) const;
  /// The head motion at time t (translation in mm).
  Rigid3 MotionAt(double t) const;
  /// False (with the reason) for a non-positive rate or duration, unsorted
  /// keys, unknown expression names or non-finite values.
  bool Check(std::string* why = nullptr) const;
};

/// A 4 s performance at 60 Hz: neutral, jaw open, smiles, brow raise and
/// furrow, pucker, surprise, squint, back to neutral; the head turns ±10°,
/// nods ±6° and sways ±15 mm.
Performance DefaultPerformance();

/// Parses {"frame_rate": 60, "duration": 4,
///         "keys": [{"time": 0, "weights": {"jaw_open": 1, ...}}, ...],
///         "head_motion": [{"time": 0, "rotation_deg": [rx, ry, rz],
///                          "translation_mm": [x, y, z]}, ...]}.
/// \throws IoError "<name>: <problem>" for malformed JSON or a performance
///         that fails Check().
Performance ParsePerformance(const std::string& json, const std::string& name);
Performance ReadPerformance(const std::filesystem::path& path);
std::string PerformanceJson(const Performance& performance);

struct RecordingOptions {
  /// Standard deviation of the Gaussian noise added to each coordinate (mm).
  double noise_mm = 0.0;
  /// Fraction of (frame, marker) samples missing, in bursts, in [0, 0.9).
  double dropout_fraction = 0.0;
  /// Mean length of a dropout burst (frames, ≥ 1).
  double dropout_mean_frames = 6.0;
  /// Seed of noise and dropouts.
  std::uint64_t seed = 1;
  /// Where the head rests in the capture volume (translation in mm):
  /// default 1.6 m up, as a standing actor.
  Rigid3 capture_from_head_rest = [] {
    Rigid3 r;
    r.translation = Vec3(0, 1600, 0);
    return r;
  }();

  bool Check(std::string* why = nullptr) const;
};

/// Where a marker of the recording is bound on the head mesh.
struct MarkerBinding {
  std::string label;
  SurfacePoint point;  ///< on head.mesh's triangulation
  VertexId nearest_vertex;
  Vec2 parameter;
  bool rigid = false;
};

/// A synthetic recording and its truth.
struct SyntheticRecording {
  /// Noisy markers with dropouts (mm, capture frame); metadata records the
  /// head style, noise, dropouts and seed.
  MarkerSequence markers;
  /// The same markers without noise or dropouts.
  MarkerSequence clean_markers;
  /// Dense truth in the head frame (cm), no rigid motion: the mesh vertices
  /// of every frame (#frames × #V), same vertex order as the head.
  Animation dense;
  /// Per frame: capture_from_head (translation in mm, for points in mm).
  std::vector<Rigid3> capture_from_head;
  /// Per frame: expression weights in ExpressionNames() order.
  std::vector<std::vector<double>> weights;
  /// One per marker, in the markers' order.
  std::vector<MarkerBinding> marker_map;
};

/// Records `layout` on `head` through `performance`.
/// Marker truth = capture_from_head · (10 × the barycentric point of the
/// bound triangle on that frame's dense mesh), so markers and the dense
/// animation agree exactly.
/// \throws InvalidInputError if the options or performance fail Check(), the
///         layout is empty, or a site cannot be located on the head.
SyntheticRecording MakeRecording(const SynthHead& head,
                                 const MarkerLayout& layout,
                                 const Performance& performance,
                                 const RecordingOptions& options = {});

/// The triangle of head.mesh containing parameter `uv` (in parameter space)
/// and its barycentric coordinates; `lip_side` picks the lip for a point on
/// the contact line. \throws InvalidInputError if no triangle contains it
/// (the top pole or outside [0,1]²).
SurfacePoint LocateParameter(const SynthHead& head,
                             const Vec2& uv,
                             int lip_side = 0);

/// Writes the truth of a recording to `dir` (created if needed), each file
/// atomically: head.obj (neutral, cm), truth.pc2 (dense animation, cm, head
/// frame), marker_map.json (MarkerMapJson), head_poses.csv (frame, time s,
/// qw qx qy qz, tx ty tz mm of capture_from_head), weights.csv (frame, time,
/// one column per expression). The markers themselves go to a C3D file
/// (capture's writer). Returns the files written.
/// \throws IoError naming a file that cannot be written.
std::vector<std::filesystem::path> WriteRecordingTruth(
    const std::filesystem::path& dir,
    const SynthHead& head,
    const SyntheticRecording& recording);

/// The marker map as JSON: {"markers": [{"label", "triangle", "barycentric":
/// [b0, b1, b2], "vertex", "rigid"}]} (indices into the head mesh).
std::string MarkerMapJson(const SyntheticRecording& recording);

}  // namespace exclone::synth
