// ScenePipeline (private): the VTK actors of a Scene inside a render window,
// shared by OffscreenRenderer and Viewer. One vtkRenderer per view (all on
// one vtkCamera: linked cameras) plus a full-window overlay renderer on
// layer 1 for 2D items (correspondence lines, HUD, help, legend).
#pragma once

#include <string>
#include <vector>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCamera.h>
#include <vtkCommand.h>
#include <vtkFloatArray.h>
#include <vtkGlyph3D.h>
#include <vtkLabeledDataMapper.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkMatrix4x4.h>
#include <vtkSphereSource.h>
#include <vtkStringArray.h>
#include <vtkTextActor.h>
#include <vtkUnsignedCharArray.h>

#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/scene.h"

namespace exclone::viewer::internal {

template <typename T>
using Ptr = vtkSmartPointer<T>;

struct PipelineOptions {
  ViewLayout layout = ViewLayout::kSideBySide;
  Rgb background{0.12, 0.13, 0.15};
  Overlays overlays;
  bool view_titles = true;
  bool legend = true;
  double landmark_radius = 0.012;
  /// Fraction of the window height kept free at the bottom (slider).
  double bottom_margin = 0.0;
  /// Recompute vertex normals every frame (false: keep the rest normals).
  bool recompute_normals = true;
  /// Surface meshes with more vertices than this get a coarser proxy
  /// (about this many vertices) drawn instead while playing (0: none).
  int playback_lod_vertices = 0;
};

/// Copies #V×3 doubles into float VTK points.
void CopyPositions(const Vertices& positions, vtkPoints* points);

/// CPU time of the whole process (all threads, llvmpipe's included) and
/// wall-clock time, seconds.
struct Stopwatch {
  double cpu = 0;
  double wall = 0;
  static Stopwatch Now();
};

/// Times of the last SetFrame(), milliseconds.
struct SetFrameTimes {
  double positions_cpu_ms = 0, positions_wall_ms = 0;
  double update_cpu_ms = 0, update_wall_ms = 0;
};

class ScenePipeline {
 public:
  ScenePipeline(Scene* scene, vtkRenderWindow* window, PipelineOptions options);
  ~ScenePipeline();

  /// Updates geometry, colours and overlays for `frame`. With `lod`, meshes
  /// that have a playback proxy show (and update) only the proxy.
  void SetFrame(int frame, bool lod = false);
  bool lod_active() const { return lod_active_; }
  /// Vertices of the playback proxy of mesh i (0: none).
  int LodVertices(int i) const {
    return static_cast<int>(meshes_[i].lod_vertices.size());
  }
  int frame() const { return frame_; }
  const SetFrameTimes& last_times() const { return last_times_; }
  const std::vector<Vertices>& positions() const { return positions_; }

  /// Applies overlay switches (visibility only; cheap).
  void SetOverlays(const Overlays& overlays);
  const Overlays& overlays() const { return options_.overlays; }
  /// Rebuilds landmark glyphs and labels after editing.
  void UpdateLandmarks();

  /// Frames the face of view 0 (FrameFace) on the shared camera.
  void ResetCamera();
  Camera camera() const;
  /// Puts the shared camera at a calibrated pinhole (see PinholeView).
  void SetPinholeCamera(const PinholeView& view);

  vtkRenderer* view_renderer(int view) const { return views_[view]; }
  vtkRenderer* overlay_renderer() const { return overlay_; }
  int num_views() const { return static_cast<int>(views_.size()); }
  /// The surface actor of mesh i (nullptr for overlays).
  vtkActor* mesh_actor(int i) const { return meshes_[i].actor; }
  /// Mesh index of an actor or -1.
  int MeshOfActor(vtkProp* prop) const;

  /// Mesh coordinates of view `view` → NDC: the shared camera after the
  /// view's display similarity (DisplayFromMesh).
  Eigen::Matrix4d WorldToNdc(int view) const;
  PixelRect ViewRect(int view) const;
  /// Where a view's meshes are drawn: display = scale·mesh + offset. The
  /// identity unless the view's box is a different size (ratio outside
  /// [2/3, 3/2]) or place (centres > 1/4 diagonal apart) than view 0's: a
  /// dm MakeHuman next to a cm ICT head, or a scan in metres at y = 1.6. The
  /// views share one camera, so each is then drawn scaled and moved onto
  /// view 0's box; data, picking results and saved landmarks stay in mesh
  /// units.
  double display_scale(int view) const { return display_[view].scale; }
  Vec3 MeshFromDisplay(int view, const Vec3& p) const {
    return (p - display_[view].offset) / display_[view].scale;
  }

 private:
  struct MeshActors {
    Ptr<vtkPolyData> poly;
    Ptr<vtkPoints> points;
    Ptr<vtkFloatArray> normals;
    Ptr<vtkUnsignedCharArray> colors;
    Ptr<vtkPolyDataMapper> mapper;
    Ptr<vtkActor> actor;
    bool has_colour_map = false;
    // Landmarks.
    Ptr<vtkPolyData> landmark_points;
    Ptr<vtkActor> landmark_actor;
    Ptr<vtkLabeledDataMapper> label_mapper;
    Ptr<vtkActor2D> label_actor;
    // Motion vectors.
    Ptr<vtkPolyData> vectors;
    Ptr<vtkActor> vector_actor;
    // Playback proxy: a subset of the vertices (lod_vertices, ids into the
    // mesh) and triangles over them (indices into lod_vertices).
    std::vector<int> lod_vertices;
    Triangles lod_triangles;
    Ptr<vtkPoints> lod_points;
    Ptr<vtkFloatArray> lod_normals;
    Ptr<vtkPolyData> lod_poly;
    Ptr<vtkActor> lod_actor;
  };
  struct MarkerActors {
    Ptr<vtkPolyData> points;
    Ptr<vtkActor> actor;
  };

  void BuildMesh(int i);
  void BuildLod(int i);
  void BuildMarkers(int i);
  void BuildLegend();
  void LayoutViewports();
  void UpdateMeshGeometry(int i);
  void UpdateColours(int i);
  void UpdateLandmarkPositions(int i);
  void UpdateMotionVectors(int i);
  void UpdateMarkers(int i);
  void UpdateCorrespondenceLines();
  void ApplyVisibility();

  Scene* scene_;
  vtkRenderWindow* window_;
  PipelineOptions options_;
  int frame_ = -1;
  bool lod_active_ = false;
  SetFrameTimes last_times_;
  double box_diagonal_ = 1.0;
  struct DisplaySimilarity {
    double scale = 1.0;
    Vec3 offset = Vec3::Zero();
    Ptr<vtkMatrix4x4> matrix;  ///< the same as a VTK user matrix
  };
  std::vector<DisplaySimilarity> display_;
  std::vector<Ptr<vtkSphereSource>> view_spheres_;
  bool fixed_clipping_ = false;
  std::vector<Vertices> positions_;
  Ptr<vtkCamera> camera_;
  std::vector<Ptr<vtkRenderer>> views_;
  std::vector<Ptr<vtkTextActor>> titles_;
  Ptr<vtkRenderer> overlay_;
  Ptr<vtkRenderer> strip_;
  std::vector<MeshActors> meshes_;
  std::vector<MarkerActors> markers_;
  Ptr<vtkPolyData> lines_;
  Ptr<vtkActor2D> lines_actor_;
  Ptr<vtkScalarBarActor> legend_;
  Ptr<vtkTextActor> legend_note_;
  Ptr<vtkCommand> start_observer_;
  unsigned long start_observer_tag_ = 0;
};

}  // namespace exclone::viewer::internal
