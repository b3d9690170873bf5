// Scene: what the viewer and the offscreen renderer show, with no VTK types.
//
// A Scene is a list of meshes placed in one or more views (side by side in
// the viewer, stacked in contact-sheet tiles). Each mesh has a topology and
// its rest (neutral) positions, and per frame either
//  - the frames of an Animation (a PC2 file), or
//  - positions *derived* from another mesh's current frame by a FrameMapper:
//    this is how cloning is plugged in live (the paper's real-time claim,
//    Noh & Neumann 2001 §5) without the viewer depending on clone/: apps
//    wrap a clone operator in a std::function and hand it over.
// Overlays: named landmarks (spheres + labels), correspondence lines between
// same-named landmarks of meshes in different views, motion vectors
// (current − rest, the paper's figure 13), a per-vertex error colour map
// against a reference animation (figure 10: yellow = 0 %, red ≥ 10 %, blue =
// vertex without reference motion), static per-vertex scalars, marker
// points, and wireframe meshes (the deformed source over the target,
// figure 12).
//
// Frames: +Y up, faces looking toward +Z (the camera looks from +Z at the
// face). Lengths are in mesh units.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/animation.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::viewer {

/// A colour, each channel in [0, 1].
struct Rgb {
  double r = 0.8;
  double g = 0.8;
  double b = 0.8;
};

/// Maps the current frame of one mesh (#Vs×3) to the positions of another
/// (#Vt×3): live cloning (source frame → target frame) or the deformed source
/// (source frame → source morphed onto the target). Called once per shown
/// frame; it must be fast and must not keep references to its argument.
using FrameMapper = std::function<Vertices(const Vertices& source_frame)>;

/// A named landmark on a mesh vertex.
struct Landmark {
  std::string name;
  VertexId vertex;               ///< vertex of the mesh it belongs to
  Vec3 position = Vec3::Zero();  ///< rest position of that vertex
};

enum class Representation { kSurface, kWireframe };

/// Colour maps for per-vertex scalars.
enum class ColorMap {
  /// The paper's figure 10 error map: value in percent, yellow at 0 %, red
  /// at ≥ `max` (10 % by default), NaN (no motion) blue.
  kError,
  /// Blue → white → red over [min, max].
  kCoolWarm,
};

/// Static per-vertex scalars shown as colours with a legend.
struct ScalarField {
  Eigen::VectorXd values;  ///< #V (NaN = no value: blue for kError)
  ColorMap map = ColorMap::kCoolWarm;
  double min = 0.0;
  double max = 1.0;
  std::string title;  ///< legend title
};

/// One mesh of a scene.
struct SceneMesh {
  std::string name;  ///< e.g. "source"; shown in the view title
  MeshTopology topology;
  Vertices rest_positions;  ///< #V×3, mesh units

  /// Frames (optional). Frame f shows animation->frames row
  /// min(f, #frames − 1). \pre num_vertices() == rest_positions.rows()
  std::shared_ptr<const Animation> animation;
  /// Live derivation (optional): if `derive` is set and `derived_from` is
  /// the index of an earlier mesh of the scene, this mesh's positions at
  /// frame f are derive(positions of meshes[derived_from] at f).
  int derived_from = -1;
  FrameMapper derive;

  int view = 0;  ///< which view it is drawn in (0-based)
  Representation representation = Representation::kSurface;
  Rgb color{0.85, 0.78, 0.70};
  double opacity = 1.0;
  double line_width = 1.0;  ///< pixels, for kWireframe
  /// True for overlays (e.g. the deformed source wireframe): toggled with the
  /// wireframe overlay key, never pickable, not used to frame the camera.
  bool is_overlay = false;
  /// Skip triangles facing away from the camera. Cheaper on software GL
  /// (llvmpipe) but shows the background through holes (mouth, eyes) where
  /// the mesh's inside would be seen.
  bool cull_backfaces = false;

  std::vector<Landmark> landmarks;  ///< editable in the viewer

  /// Error colour map (optional): per-vertex error of this mesh's frame f
  /// against reference frame f in percent of the reference motion (eq. 20):
  /// 100·‖p − ref‖ / ‖ref − rest‖; vertices whose reference motion is below
  /// `min_motion` (mesh units) are "no motion" (blue).
  std::shared_ptr<const Animation> reference;
  double min_motion = 1e-6;
  double error_red_at = 10.0;  ///< percent shown fully red

  ScalarField scalars;  ///< static per-vertex scalars (if values non-empty)

  /// Motion vectors (current − rest) of every `motion_vector_stride`-th
  /// vertex, scaled by `motion_vector_scale`.
  int motion_vector_stride = 1;
  double motion_vector_scale = 1.0;

  int num_vertices() const { return static_cast<int>(rest_positions.rows()); }
};

/// Points drawn as small spheres (recorded markers, bound positions).
struct MarkerSet {
  std::string name;
  int view = 0;
  /// One #M×3 matrix per frame (frame f shows min(f, size − 1)); rows with a
  /// NaN are not drawn (occluded marker).
  std::vector<Vertices> frames;
  Rgb color{0.1, 0.8, 0.2};
  /// Sphere radius (mesh units); ≤ 0: 0.6 × the landmark radius.
  double radius = 0.0;
  /// Shade the spheres (false: flat colour, like paint seen head-on).
  bool lighting = true;
};

/// What is drawn; the viewer toggles these with keys.
struct Overlays {
  bool landmarks = true;       ///< spheres
  bool landmark_labels = true; ///< names beside the spheres
  bool correspondence_lines = false;
  bool wireframe = true;  ///< meshes with is_overlay
  bool motion_vectors = false;
  bool error_map = true;  ///< colour maps (error or scalars) and legend
  bool markers = true;
};

struct Scene {
  std::vector<SceneMesh> meshes;
  std::vector<MarkerSet> markers;
  /// One title per view; its size is the number of views (at least one is
  /// assumed when empty).
  std::vector<std::string> view_titles;
  double frame_rate = 30.0;  ///< playback rate, frames per second

  int num_views() const;
  /// Largest frame count among animations (and marker sets); 1 if none.
  int num_frames() const;
  /// Checks indices (views, derived_from before the mesh itself),
  /// vertex counts of animations and references, landmark vertex ids.
  bool Check(std::string* why) const;
};

/// Positions of every mesh at `frame`, resolving animations and derivations
/// in order (#V×3 each). \pre scene.Check()
std::vector<Vertices> ScenePositions(const Scene& scene, int frame);

/// Per-vertex error of `positions` against `reference` in percent of the
/// reference motion (eq. 20 before averaging): 100·‖p − ref‖ / ‖ref − rest‖,
/// NaN where ‖ref − rest‖ < min_motion. All #V×3.
/// \throws InvalidInputError on mismatched sizes.
Eigen::VectorXd RelativeErrorPercent(const Vertices& positions,
                                     const Vertices& reference,
                                     const Vertices& rest, double min_motion);

/// The figure-10 colour of an error in percent: yellow (1,1,0) at 0, linear
/// to red (1,0,0) at `red_at` and above; blue (0,0,1) for NaN (no motion).
Rgb ErrorColor(double percent, double red_at = 10.0);

/// A camera: position, point looked at and up direction (world frame), and
/// the vertical view angle in degrees.
struct Camera {
  Vec3 position = Vec3(0, 0, 1);
  Vec3 focal_point = Vec3::Zero();
  Vec3 view_up = Vec3::UnitY();
  double view_angle_deg = 30.0;
};

/// The camera that frames a face: looks along −Z from in front (+Z) at the
/// box centre, +Y up, far enough that the box (grown by `margin`) fits a
/// viewport of the given aspect (width / height).
/// \pre !box.isEmpty(), aspect > 0
Camera FrameFace(const Box3& box, double aspect, double view_angle_deg = 30.0,
                 double margin = 1.1);

/// Reads a landmark file {"landmarks":[{"name":…, "vertex": id,
/// "position":[x,y,z]}]}: entries with "vertex" take that vertex (and its
/// rest position from `rest_positions`); entries with only "position" snap
/// to the nearest vertex. Other keys are ignored.
/// \throws IoError naming the file and entry on malformed JSON, missing
///         names, or vertex ids outside [0, #V).
std::vector<Landmark> ReadLandmarks(const std::filesystem::path& path,
                                    const Vertices& rest_positions);
/// Writes landmarks in that format (name, vertex, position), atomically.
void WriteLandmarks(const std::filesystem::path& path,
                    const std::vector<Landmark>& landmarks);

/// True if a window can be opened: $DISPLAY is set and an X connection to it
/// succeeds. VTK aborts the process when it cannot open a display, so check
/// this before rendering; `why` receives the reason when false.
bool DisplayAvailable(std::string* why = nullptr);

}  // namespace exclone::viewer
