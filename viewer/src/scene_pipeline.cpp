#include "scene_pipeline.h"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <ctime>
#include <map>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCoordinate.h>
#include <vtkLookupTable.h>
#include <vtkMatrix4x4.h>
#include <vtkPointData.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkTextProperty.h>
#include <vtkTransform.h>

#include "exclone/core/errors.h"

namespace exclone::viewer::internal {
namespace {

constexpr double kLandmarkColor[3] = {1.0, 0.1, 0.9};  // magenta
constexpr double kVectorColor[3] = {0.1, 0.9, 1.0};    // cyan
constexpr double kLineColor[3] = {0.6, 1.0, 0.3};      // light green

Rgb CoolWarm(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const Rgb lo{0.23, 0.30, 0.75}, mid{0.87, 0.87, 0.87}, hi{0.71, 0.02, 0.15};
  const Rgb& a = t < 0.5 ? lo : mid;
  const Rgb& b = t < 0.5 ? mid : hi;
  const double s = t < 0.5 ? 2 * t : 2 * t - 1;
  return {a.r + s * (b.r - a.r), a.g + s * (b.g - a.g), a.b + s * (b.b - a.b)};
}

std::uint8_t ToByte(double c) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255));
}

// Area-weighted vertex normals over the triangulation, straight into VTK's
// float array: this runs every frame on 100k-vertex meshes, so it avoids
// vtkPolyDataNormals and temporary double matrices.
void ComputeNormals(const Triangles& tris, const Vertices& p,
                    vtkFloatArray* normals) {
  const int nv = static_cast<int>(p.rows());
  normals->SetNumberOfTuples(nv);
  float* n = normals->GetPointer(0);
  std::fill(n, n + 3 * nv, 0.0f);
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const int a = tris(t, 0), b = tris(t, 1), c = tris(t, 2);
    const Vec3 e1 = p.row(b) - p.row(a);
    const Vec3 e2 = p.row(c) - p.row(a);
    const Vec3 w = e1.cross(e2);
    for (int v : {a, b, c}) {
      n[3 * v] += static_cast<float>(w.x());
      n[3 * v + 1] += static_cast<float>(w.y());
      n[3 * v + 2] += static_cast<float>(w.z());
    }
  }
  for (int v = 0; v < nv; ++v) {
    float* q = n + 3 * v;
    const float len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (len > 0) {
      q[0] /= len;
      q[1] /= len;
      q[2] /= len;
    }
  }
  normals->Modified();
}

void ComputeNormals(const MeshTopology& topology, const Vertices& p,
                    vtkFloatArray* normals) {
  ComputeNormals(topology.triangles(), p, normals);
}

// A coarser proxy of a mesh for playback: greedy one-ring clustering (each
// unclustered vertex, in order, takes its unclustered neighbours; for a
// regular triangulation about 1/4 of the vertices stay), repeated until at
// most `max_vertices` remain; triangles keep the corners' cluster
// representatives and those that collapse are dropped. Clusters follow
// the connectivity, so the lips of a closed mouth (neighbours in space,
// not in the mesh) never merge. Representatives are original vertices:
// the proxy's positions are a gather from the full frame.
void BuildProxy(const MeshTopology& topology, int max_vertices,
                std::vector<int>* vertices, Triangles* triangles) {
  const int nv = topology.num_vertices();
  std::vector<int> alive(nv);
  for (int v = 0; v < nv; ++v) alive[v] = v;
  Triangles tris = topology.triangles();
  while (static_cast<int>(alive.size()) > max_vertices) {
    // Adjacency between the current representatives.
    std::vector<std::vector<int>> adj(nv);
    for (Eigen::Index t = 0; t < tris.rows(); ++t) {
      for (int k = 0; k < 3; ++k) {
        adj[tris(t, k)].push_back(tris(t, (k + 1) % 3));
        adj[tris(t, (k + 1) % 3)].push_back(tris(t, k));
      }
    }
    std::vector<int> owner(nv, -1);
    std::vector<int> next;
    for (int v : alive) {
      if (owner[v] >= 0) continue;
      owner[v] = v;
      next.push_back(v);
      for (int w : adj[v]) {
        if (owner[w] < 0) owner[w] = v;
      }
    }
    if (next.size() == alive.size()) break;  // no edge left to collapse
    Triangles kept(tris.rows(), 3);
    Eigen::Index n = 0;
    for (Eigen::Index t = 0; t < tris.rows(); ++t) {
      const int a = owner[tris(t, 0)], b = owner[tris(t, 1)],
                c = owner[tris(t, 2)];
      if (a == b || b == c || a == c) continue;
      kept.row(n++) << a, b, c;
    }
    tris = kept.topRows(n);
    alive = std::move(next);
  }
  std::vector<int> index(nv, -1);
  vertices->clear();
  for (int v : alive) {
    index[v] = static_cast<int>(vertices->size());
    vertices->push_back(v);
  }
  triangles->resize(tris.rows(), 3);
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    for (int k = 0; k < 3; ++k) (*triangles)(t, k) = index[tris(t, k)];
  }
}

Box3 ViewBox(const Scene& scene, int view) {
  Box3 box;
  for (const SceneMesh& m : scene.meshes) {
    if (m.view != view || m.is_overlay) continue;
    box.extend(BoundingBox(m.rest_positions));
  }
  if (box.isEmpty()) {
    for (const SceneMesh& m : scene.meshes) box.extend(BoundingBox(m.rest_positions));
  }
  return box;
}

}  // namespace

Stopwatch Stopwatch::Now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  Stopwatch s;
  s.cpu = ts.tv_sec + 1e-9 * ts.tv_nsec;
  s.wall = std::chrono::duration<double>(
               std::chrono::steady_clock::now().time_since_epoch())
               .count();
  return s;
}

void CopyPositions(const Vertices& positions, vtkPoints* points) {
  const Eigen::Index n = positions.rows();
  points->SetNumberOfPoints(n);
  float* dst = static_cast<float*>(points->GetVoidPointer(0));
  const double* src = positions.data();
  for (Eigen::Index i = 0; i < 3 * n; ++i) dst[i] = static_cast<float>(src[i]);
  points->Modified();
}

ScenePipeline::ScenePipeline(Scene* scene, vtkRenderWindow* window,
                             PipelineOptions options)
    : scene_(scene), window_(window), options_(options) {
  std::string why;
  if (!scene_->Check(&why)) throw InvalidInputError("scene: " + why);
  camera_ = Ptr<vtkCamera>::New();
  window_->SetNumberOfLayers(2);
  for (int v = 0; v < scene_->num_views(); ++v) {
    auto r = Ptr<vtkRenderer>::New();
    r->SetActiveCamera(camera_);
    r->SetBackground(options_.background.r, options_.background.g,
                     options_.background.b);
    r->SetLayer(0);
    window_->AddRenderer(r);
    views_.push_back(r);
    auto title = Ptr<vtkTextActor>::New();
    title->SetInput(v < static_cast<int>(scene_->view_titles.size())
                        ? scene_->view_titles[v].c_str()
                        : "");
    title->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    title->SetPosition(0.5, 0.97);
    title->GetTextProperty()->SetJustificationToCentered();
    title->GetTextProperty()->SetVerticalJustificationToTop();
    title->GetTextProperty()->SetFontSize(18);
    title->GetTextProperty()->SetColor(0.95, 0.95, 0.95);
    title->SetVisibility(options_.view_titles);
    r->AddViewProp(title);
    titles_.push_back(title);
  }
  if (options_.bottom_margin > 0) {  // the strip under the views (slider)
    strip_ = Ptr<vtkRenderer>::New();
    strip_->SetBackground(options_.background.r, options_.background.g,
                          options_.background.b);
    strip_->SetViewport(0, 0, 1, options_.bottom_margin);
    strip_->SetLayer(0);
    strip_->InteractiveOff();
    window_->AddRenderer(strip_);
  }
  overlay_ = Ptr<vtkRenderer>::New();
  overlay_->SetLayer(1);
  overlay_->SetViewport(0, 0, 1, 1);
  overlay_->InteractiveOff();
  overlay_->SetPreserveDepthBuffer(0);
  window_->AddRenderer(overlay_);
  LayoutViewports();

  const Box3 box = ViewBox(*scene_, 0);
  box_diagonal_ = std::max(box.diagonal().norm(), 1e-9);
  for (int v = 0; v < scene_->num_views(); ++v) {
    DisplaySimilarity d;
    const Box3 b = ViewBox(*scene_, v);
    const double ratio = box_diagonal_ / std::max(b.diagonal().norm(), 1e-12);
    const double apart = (b.center() - box.center()).norm() / box_diagonal_;
    if (ratio < 2.0 / 3.0 || ratio > 1.5 || apart > 0.25) {
      d.scale = ratio;
      d.offset = box.center() - ratio * b.center();
    }
    d.matrix = Ptr<vtkMatrix4x4>::New();
    for (int k = 0; k < 3; ++k) {
      d.matrix->SetElement(k, k, d.scale);
      d.matrix->SetElement(k, 3, d.offset[k]);
    }
    display_.push_back(d);
    // Landmark spheres are a fixed fraction of view 0's box on screen.
    auto sphere = Ptr<vtkSphereSource>::New();
    sphere->SetRadius(options_.landmark_radius * box_diagonal_ / d.scale);
    sphere->SetThetaResolution(16);
    sphere->SetPhiResolution(12);
    view_spheres_.push_back(sphere);
  }

  meshes_.resize(scene_->meshes.size());
  for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) BuildMesh(i);
  markers_.resize(scene_->markers.size());
  for (int i = 0; i < static_cast<int>(markers_.size()); ++i) BuildMarkers(i);

  lines_ = Ptr<vtkPolyData>::New();
  lines_->SetPoints(Ptr<vtkPoints>::New());
  lines_->SetLines(Ptr<vtkCellArray>::New());
  auto lines_mapper = Ptr<vtkPolyDataMapper2D>::New();
  lines_mapper->SetInputData(lines_);
  lines_actor_ = Ptr<vtkActor2D>::New();
  lines_actor_->SetMapper(lines_mapper);
  lines_actor_->GetProperty()->SetColor(kLineColor[0], kLineColor[1],
                                        kLineColor[2]);
  lines_actor_->GetProperty()->SetLineWidth(1.5);
  overlay_->AddViewProp(lines_actor_);
  BuildLegend();

  // Correspondence lines live in window pixels, so they follow the camera:
  // recompute them (and a clipping range covering every view, since the
  // interactor only fits the poked view's) whenever the window renders.
  auto observer = Ptr<vtkCallbackCommand>::New();
  observer->SetClientData(this);
  observer->SetCallback([](vtkObject*, unsigned long, void* self, void*) {
    auto* p = static_cast<ScenePipeline*>(self);
    double bounds[6] = {1, -1, 1, -1, 1, -1};
    for (auto& r : p->views_) {
      double b[6];
      r->ComputeVisiblePropBounds(b);
      if (b[0] > b[1]) continue;
      for (int k = 0; k < 3; ++k) {
        if (bounds[2 * k] > bounds[2 * k + 1]) {
          bounds[2 * k] = b[2 * k];
          bounds[2 * k + 1] = b[2 * k + 1];
        } else {
          bounds[2 * k] = std::min(bounds[2 * k], b[2 * k]);
          bounds[2 * k + 1] = std::max(bounds[2 * k + 1], b[2 * k + 1]);
        }
      }
    }
    if (bounds[0] <= bounds[1] && !p->fixed_clipping_) {
      p->views_[0]->ResetCameraClippingRange(bounds);
    }
    p->UpdateCorrespondenceLines();
  });
  start_observer_ = observer;
  start_observer_tag_ = window_->AddObserver(vtkCommand::StartEvent, observer);

  ResetCamera();
  SetFrame(0);
}

ScenePipeline::~ScenePipeline() {
  window_->RemoveObserver(start_observer_tag_);
  for (auto& r : views_) window_->RemoveRenderer(r);
  window_->RemoveRenderer(overlay_);
  if (strip_) window_->RemoveRenderer(strip_);
}

void ScenePipeline::LayoutViewports() {
  const int n = num_views();
  const double bottom = options_.bottom_margin;
  for (int v = 0; v < n; ++v) {
    if (options_.layout == ViewLayout::kSideBySide) {
      views_[v]->SetViewport(double(v) / n, bottom, double(v + 1) / n, 1.0);
    } else {
      const double h = (1.0 - bottom) / n;
      views_[v]->SetViewport(0.0, 1.0 - (v + 1) * h, 1.0, 1.0 - v * h);
    }
  }
}

void ScenePipeline::BuildMesh(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  a.points = Ptr<vtkPoints>::New();
  a.points->SetDataTypeToFloat();
  CopyPositions(m.rest_positions, a.points);
  auto polys = Ptr<vtkCellArray>::New();
  std::vector<vtkIdType> ids;
  for (int f = 0; f < m.topology.num_faces(); ++f) {
    const IndexRange face = m.topology.FaceVertices(FaceId(f));
    ids.assign(face.begin(), face.end());
    polys->InsertNextCell(static_cast<vtkIdType>(ids.size()), ids.data());
  }
  a.poly = Ptr<vtkPolyData>::New();
  a.poly->SetPoints(a.points);
  a.poly->SetPolys(polys);
  a.normals = Ptr<vtkFloatArray>::New();
  a.normals->SetNumberOfComponents(3);
  a.normals->SetName("Normals");
  ComputeNormals(m.topology, m.rest_positions, a.normals);
  a.poly->GetPointData()->SetNormals(a.normals);
  a.colors = Ptr<vtkUnsignedCharArray>::New();
  a.colors->SetNumberOfComponents(3);
  a.colors->SetName("Colors");
  a.colors->SetNumberOfTuples(m.num_vertices());
  a.poly->GetPointData()->SetScalars(a.colors);
  a.has_colour_map = m.reference != nullptr || m.scalars.values.size() != 0;

  a.mapper = Ptr<vtkPolyDataMapper>::New();
  a.mapper->SetInputData(a.poly);
  a.mapper->SetColorModeToDirectScalars();
  a.mapper->SetScalarModeToUsePointData();
  a.mapper->SetScalarVisibility(false);
  a.actor = Ptr<vtkActor>::New();
  a.actor->SetMapper(a.mapper);
  vtkProperty* prop = a.actor->GetProperty();
  prop->SetColor(m.color.r, m.color.g, m.color.b);
  prop->SetOpacity(m.opacity);
  prop->SetAmbient(0.15);
  prop->SetDiffuse(0.85);
  prop->SetSpecular(0.0);
  prop->SetBackfaceCulling(m.cull_backfaces);
  if (m.representation == Representation::kWireframe) {
    prop->SetRepresentationToWireframe();
    prop->SetLineWidth(static_cast<float>(m.line_width));
    prop->LightingOff();
  }
  if (m.is_overlay) a.actor->PickableOff();
  a.actor->SetUserMatrix(display_[m.view].matrix);
  views_[m.view]->AddActor(a.actor);
  BuildLod(i);

  // Landmarks: spheres glyphed at the landmark vertices, labels beside them.
  a.landmark_points = Ptr<vtkPolyData>::New();
  a.landmark_points->SetPoints(Ptr<vtkPoints>::New());
  auto glyph = Ptr<vtkGlyph3D>::New();
  glyph->SetInputData(a.landmark_points);
  glyph->SetSourceConnection(view_spheres_[m.view]->GetOutputPort());
  glyph->ScalingOff();
  glyph->OrientOff();
  auto glyph_mapper = Ptr<vtkPolyDataMapper>::New();
  glyph_mapper->SetInputConnection(glyph->GetOutputPort());
  glyph_mapper->ScalarVisibilityOff();
  a.landmark_actor = Ptr<vtkActor>::New();
  a.landmark_actor->SetMapper(glyph_mapper);
  a.landmark_actor->GetProperty()->SetColor(kLandmarkColor[0], kLandmarkColor[1],
                                            kLandmarkColor[2]);
  a.landmark_actor->GetProperty()->SetAmbient(0.3);
  a.landmark_actor->GetProperty()->SetDiffuse(0.7);
  a.landmark_actor->PickableOff();
  a.landmark_actor->SetUserMatrix(display_[m.view].matrix);
  views_[m.view]->AddActor(a.landmark_actor);
  a.label_mapper = Ptr<vtkLabeledDataMapper>::New();
  a.label_mapper->SetInputData(a.landmark_points);
  a.label_mapper->SetLabelModeToLabelFieldData();
  a.label_mapper->SetFieldDataName("names");
  a.label_mapper->GetLabelTextProperty()->SetFontSize(13);
  a.label_mapper->GetLabelTextProperty()->SetColor(1, 1, 1);
  a.label_mapper->GetLabelTextProperty()->SetBold(false);
  a.label_mapper->GetLabelTextProperty()->SetShadow(true);
  auto label_transform = Ptr<vtkTransform>::New();
  label_transform->SetMatrix(display_[m.view].matrix);
  a.label_mapper->SetTransform(label_transform);
  a.label_actor = Ptr<vtkActor2D>::New();
  a.label_actor->SetMapper(a.label_mapper);
  a.label_actor->PickableOff();
  views_[m.view]->AddViewProp(a.label_actor);

  a.vectors = Ptr<vtkPolyData>::New();
  a.vectors->SetPoints(Ptr<vtkPoints>::New());
  a.vectors->SetLines(Ptr<vtkCellArray>::New());
  auto vector_mapper = Ptr<vtkPolyDataMapper>::New();
  vector_mapper->SetInputData(a.vectors);
  vector_mapper->ScalarVisibilityOff();
  a.vector_actor = Ptr<vtkActor>::New();
  a.vector_actor->SetMapper(vector_mapper);
  a.vector_actor->GetProperty()->SetColor(kVectorColor[0], kVectorColor[1],
                                          kVectorColor[2]);
  a.vector_actor->GetProperty()->LightingOff();
  a.vector_actor->GetProperty()->SetLineWidth(1.5);
  a.vector_actor->PickableOff();
  a.vector_actor->SetUserMatrix(display_[m.view].matrix);
  views_[m.view]->AddActor(a.vector_actor);

  if (m.scalars.values.size() != 0) UpdateColours(i);
  UpdateLandmarks();
}

void ScenePipeline::BuildLod(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  const int limit = options_.playback_lod_vertices;
  // Colour-mapped meshes keep full detail: their colours are per vertex.
  if (limit <= 0 || m.num_vertices() <= limit || m.is_overlay ||
      m.representation != Representation::kSurface || a.has_colour_map) {
    return;
  }
  BuildProxy(m.topology, limit, &a.lod_vertices, &a.lod_triangles);
  a.lod_points = Ptr<vtkPoints>::New();
  a.lod_points->SetDataTypeToFloat();
  a.lod_points->SetNumberOfPoints(static_cast<vtkIdType>(a.lod_vertices.size()));
  auto polys = Ptr<vtkCellArray>::New();
  for (Eigen::Index t = 0; t < a.lod_triangles.rows(); ++t) {
    const vtkIdType ids[3] = {a.lod_triangles(t, 0), a.lod_triangles(t, 1),
                              a.lod_triangles(t, 2)};
    polys->InsertNextCell(3, ids);
  }
  a.lod_poly = Ptr<vtkPolyData>::New();
  a.lod_poly->SetPoints(a.lod_points);
  a.lod_poly->SetPolys(polys);
  a.lod_normals = Ptr<vtkFloatArray>::New();
  a.lod_normals->SetNumberOfComponents(3);
  a.lod_normals->SetName("Normals");
  a.lod_poly->GetPointData()->SetNormals(a.lod_normals);
  auto mapper = Ptr<vtkPolyDataMapper>::New();
  mapper->SetInputData(a.lod_poly);
  mapper->ScalarVisibilityOff();
  a.lod_actor = Ptr<vtkActor>::New();
  a.lod_actor->SetMapper(mapper);
  a.lod_actor->SetProperty(a.actor->GetProperty());  // same look
  a.lod_actor->PickableOff();
  a.lod_actor->SetVisibility(false);
  a.lod_actor->SetUserMatrix(display_[m.view].matrix);
  views_[m.view]->AddActor(a.lod_actor);
}

void ScenePipeline::BuildMarkers(int i) {
  const MarkerSet& s = scene_->markers[i];
  MarkerActors& a = markers_[i];
  a.points = Ptr<vtkPolyData>::New();
  a.points->SetPoints(Ptr<vtkPoints>::New());
  auto sphere = Ptr<vtkSphereSource>::New();
  sphere->SetRadius(s.radius > 0 ? s.radius
                                 : 0.6 * options_.landmark_radius *
                                       box_diagonal_ / display_[s.view].scale);
  sphere->SetThetaResolution(s.radius > 0 ? 16 : 10);
  sphere->SetPhiResolution(s.radius > 0 ? 12 : 8);
  auto glyph = Ptr<vtkGlyph3D>::New();
  glyph->SetInputData(a.points);
  glyph->SetSourceConnection(sphere->GetOutputPort());
  glyph->ScalingOff();
  auto mapper = Ptr<vtkPolyDataMapper>::New();
  mapper->SetInputConnection(glyph->GetOutputPort());
  mapper->ScalarVisibilityOff();
  a.actor = Ptr<vtkActor>::New();
  a.actor->SetMapper(mapper);
  a.actor->GetProperty()->SetColor(s.color.r, s.color.g, s.color.b);
  if (!s.lighting) a.actor->GetProperty()->LightingOff();
  a.actor->PickableOff();
  a.actor->SetUserMatrix(display_[s.view].matrix);
  views_[s.view]->AddActor(a.actor);
}

void ScenePipeline::BuildLegend() {
  const SceneMesh* coloured = nullptr;
  for (const SceneMesh& m : scene_->meshes) {
    if (m.reference || m.scalars.values.size() != 0) {
      coloured = &m;
      break;
    }
  }
  legend_ = Ptr<vtkScalarBarActor>::New();
  legend_note_ = Ptr<vtkTextActor>::New();
  legend_->SetVisibility(false);
  legend_note_->SetVisibility(false);
  if (coloured == nullptr) return;
  auto lut = Ptr<vtkLookupTable>::New();
  const int n = 256;
  lut->SetNumberOfTableValues(n);
  const bool error = coloured->reference != nullptr ||
                     coloured->scalars.map == ColorMap::kError;
  const double lo = error ? 0.0 : coloured->scalars.min;
  const double hi = coloured->reference ? coloured->error_red_at
                                        : coloured->scalars.max;
  for (int k = 0; k < n; ++k) {
    const double t = double(k) / (n - 1);
    const Rgb c = error ? ErrorColor(t * hi, hi) : CoolWarm(t);
    lut->SetTableValue(k, c.r, c.g, c.b, 1.0);
  }
  lut->SetTableRange(lo, hi);
  legend_->SetLookupTable(lut);
  legend_->SetTitle(error ? "error %" : coloured->scalars.title.c_str());
  legend_->SetNumberOfLabels(3);
  legend_->SetMaximumWidthInPixels(90);
  legend_->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  legend_->SetPosition(0.92, 0.25);
  legend_->SetWidth(0.07);
  legend_->SetHeight(0.5);
  overlay_->AddViewProp(legend_);
  if (error) {
    legend_note_->SetInput("blue: no motion");
    legend_note_->GetPositionCoordinate()
        ->SetCoordinateSystemToNormalizedViewport();
    legend_note_->SetPosition(0.99, 0.2);
    legend_note_->GetTextProperty()->SetJustificationToRight();
    legend_note_->GetTextProperty()->SetFontSize(13);
    legend_note_->GetTextProperty()->SetColor(0.4, 0.55, 1.0);
    overlay_->AddViewProp(legend_note_);
  }
}

void ScenePipeline::SetFrame(int frame, bool lod) {
  frame_ = std::clamp(frame, 0, scene_->num_frames() - 1);
  lod_active_ = lod;
  const Stopwatch t0 = Stopwatch::Now();
  positions_ = ScenePositions(*scene_, frame_);
  const Stopwatch t1 = Stopwatch::Now();
  for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) {
    UpdateMeshGeometry(i);
    if (scene_->meshes[i].reference) UpdateColours(i);
    UpdateLandmarkPositions(i);
    if (options_.overlays.motion_vectors) UpdateMotionVectors(i);
  }
  for (int i = 0; i < static_cast<int>(markers_.size()); ++i) UpdateMarkers(i);
  ApplyVisibility();
  const Stopwatch t2 = Stopwatch::Now();
  last_times_.positions_cpu_ms = 1e3 * (t1.cpu - t0.cpu);
  last_times_.positions_wall_ms = 1e3 * (t1.wall - t0.wall);
  last_times_.update_cpu_ms = 1e3 * (t2.cpu - t1.cpu);
  last_times_.update_wall_ms = 1e3 * (t2.wall - t1.wall);
}

void ScenePipeline::UpdateMeshGeometry(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  if (lod_active_ && a.lod_actor) {
    // Only the proxy is drawn: gather its vertices, its normals.
    const int n = static_cast<int>(a.lod_vertices.size());
    Vertices p(n, 3);
    for (int k = 0; k < n; ++k) p.row(k) = positions_[i].row(a.lod_vertices[k]);
    CopyPositions(p, a.lod_points);
    ComputeNormals(a.lod_triangles, p, a.lod_normals);
    a.lod_poly->Modified();
    return;
  }
  CopyPositions(positions_[i], a.points);
  if (m.representation == Representation::kSurface &&
      options_.recompute_normals) {
    ComputeNormals(m.topology, positions_[i], a.normals);
  }
  a.poly->Modified();
}

void ScenePipeline::UpdateColours(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  std::uint8_t* c = a.colors->GetPointer(0);
  if (m.reference) {
    const int f = std::clamp(frame_, 0, m.reference->num_frames() - 1);
    Vertices ref(m.num_vertices(), 3);
    const float* src = m.reference->frames.row(f).data();
    for (int k = 0; k < 3 * m.num_vertices(); ++k) ref.data()[k] = src[k];
    const Eigen::VectorXd e = RelativeErrorPercent(
        positions_.empty() ? m.rest_positions : positions_[i], ref,
        m.rest_positions, m.min_motion);
    for (int v = 0; v < m.num_vertices(); ++v) {
      const Rgb col = ErrorColor(e[v], m.error_red_at);
      c[3 * v] = ToByte(col.r);
      c[3 * v + 1] = ToByte(col.g);
      c[3 * v + 2] = ToByte(col.b);
    }
  } else {
    const ScalarField& s = m.scalars;
    const double range = std::max(s.max - s.min, 1e-300);
    for (int v = 0; v < m.num_vertices(); ++v) {
      const double x = s.values[v];
      const Rgb col = s.map == ColorMap::kError
                          ? ErrorColor(x, s.max)
                          : (std::isnan(x) ? Rgb{0.3, 0.3, 0.3}
                                           : CoolWarm((x - s.min) / range));
      c[3 * v] = ToByte(col.r);
      c[3 * v + 1] = ToByte(col.g);
      c[3 * v + 2] = ToByte(col.b);
    }
  }
  a.colors->Modified();
}

void ScenePipeline::UpdateLandmarks() {
  for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) {
    MeshActors& a = meshes_[i];
    if (!a.landmark_points) continue;
    auto names = Ptr<vtkStringArray>::New();
    names->SetName("names");
    for (const Landmark& l : scene_->meshes[i].landmarks) {
      names->InsertNextValue(l.name);
    }
    a.landmark_points->GetPointData()->Initialize();
    a.landmark_points->GetPointData()->AddArray(names);
    UpdateLandmarkPositions(i);
  }
}

void ScenePipeline::UpdateLandmarkPositions(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  const Vertices& p =
      positions_.size() > std::size_t(i) ? positions_[i] : m.rest_positions;
  vtkPoints* pts = a.landmark_points->GetPoints();
  pts->SetNumberOfPoints(static_cast<vtkIdType>(m.landmarks.size()));
  for (std::size_t k = 0; k < m.landmarks.size(); ++k) {
    const auto row = p.row(m.landmarks[k].vertex.value());
    pts->SetPoint(static_cast<vtkIdType>(k), row(0), row(1), row(2));
  }
  pts->Modified();
  a.landmark_points->Modified();
}

void ScenePipeline::UpdateMotionVectors(int i) {
  const SceneMesh& m = scene_->meshes[i];
  MeshActors& a = meshes_[i];
  if (m.is_overlay) return;
  const Vertices& p = positions_[i];
  auto points = Ptr<vtkPoints>::New();
  auto lines = Ptr<vtkCellArray>::New();
  for (int v = 0; v < m.num_vertices(); v += m.motion_vector_stride) {
    const Vec3 r = m.rest_positions.row(v).transpose();
    const Vec3 d = (p.row(v) - m.rest_positions.row(v)).transpose();
    if (d.squaredNorm() == 0) continue;
    const Vec3 tip = r + m.motion_vector_scale * d;
    const vtkIdType id0 = points->InsertNextPoint(r.x(), r.y(), r.z());
    const vtkIdType id1 = points->InsertNextPoint(tip.x(), tip.y(), tip.z());
    const vtkIdType ids[2] = {id0, id1};
    lines->InsertNextCell(2, ids);
  }
  a.vectors->SetPoints(points);
  a.vectors->SetLines(lines);
  a.vectors->Modified();
}

void ScenePipeline::UpdateMarkers(int i) {
  const MarkerSet& s = scene_->markers[i];
  MarkerActors& a = markers_[i];
  vtkPoints* pts = a.points->GetPoints();
  pts->Reset();
  if (!s.frames.empty()) {
    const Vertices& f =
        s.frames[std::min<std::size_t>(frame_, s.frames.size() - 1)];
    for (Eigen::Index k = 0; k < f.rows(); ++k) {
      if (!f.row(k).allFinite()) continue;
      pts->InsertNextPoint(f(k, 0), f(k, 1), f(k, 2));
    }
  }
  pts->Modified();
  a.points->Modified();
}

void ScenePipeline::UpdateCorrespondenceLines() {
  auto points = Ptr<vtkPoints>::New();
  auto lines = Ptr<vtkCellArray>::New();
  if (options_.overlays.correspondence_lines && !positions_.empty()) {
    auto to_display = [&](int mesh, VertexId v, double out[3]) {
      const int view = scene_->meshes[mesh].view;
      vtkRenderer* r = views_[view];
      const Vec3 p = display_[view].scale *
                         positions_[mesh].row(v.value()).transpose() +
                     display_[view].offset;
      r->SetWorldPoint(p(0), p(1), p(2), 1.0);
      r->WorldToDisplay();
      r->GetDisplayPoint(out);
      out[2] = 0;
    };
    const int n = static_cast<int>(scene_->meshes.size());
    for (int i = 0; i < n; ++i) {
      const SceneMesh& a = scene_->meshes[i];
      if (a.is_overlay) continue;
      for (int j = i + 1; j < n; ++j) {
        const SceneMesh& b = scene_->meshes[j];
        if (b.is_overlay || b.view == a.view) continue;
        for (const Landmark& la : a.landmarks) {
          for (const Landmark& lb : b.landmarks) {
            if (la.name != lb.name) continue;
            double pa[3], pb[3];
            to_display(i, la.vertex, pa);
            to_display(j, lb.vertex, pb);
            const vtkIdType ids[2] = {points->InsertNextPoint(pa),
                                      points->InsertNextPoint(pb)};
            lines->InsertNextCell(2, ids);
          }
        }
      }
    }
  }
  lines_->SetPoints(points);
  lines_->SetLines(lines);
  lines_->Modified();
}

void ScenePipeline::SetOverlays(const Overlays& overlays) {
  const bool vectors_on =
      overlays.motion_vectors && !options_.overlays.motion_vectors;
  options_.overlays = overlays;
  if (vectors_on && !positions_.empty()) {
    for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) {
      UpdateMotionVectors(i);
    }
  }
  ApplyVisibility();
}

void ScenePipeline::ApplyVisibility() {
  const Overlays& o = options_.overlays;
  bool any_colour = false;
  for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) {
    const SceneMesh& m = scene_->meshes[i];
    MeshActors& a = meshes_[i];
    const bool lod = lod_active_ && a.lod_actor;
    a.actor->SetVisibility((!m.is_overlay || o.wireframe) && !lod);
    if (a.lod_actor) a.lod_actor->SetVisibility(lod);
    const bool colour = a.has_colour_map && o.error_map;
    any_colour = any_colour || colour;
    a.mapper->SetScalarVisibility(colour);
    a.landmark_actor->SetVisibility(o.landmarks && !m.is_overlay);
    a.label_actor->SetVisibility(o.landmarks && o.landmark_labels &&
                                 !m.is_overlay);
    a.vector_actor->SetVisibility(o.motion_vectors && !m.is_overlay);
  }
  for (auto& mk : markers_) mk.actor->SetVisibility(o.markers);
  lines_actor_->SetVisibility(o.correspondence_lines);
  const bool legend = any_colour && options_.legend &&
                      legend_->GetLookupTable() != nullptr;
  legend_->SetVisibility(legend);
  legend_note_->SetVisibility(legend && legend_note_->GetInput() != nullptr);
}

void ScenePipeline::ResetCamera() {
  const Box3 box = ViewBox(*scene_, 0);
  const int* size = window_->GetSize();
  const double* vp = views_[0]->GetViewport();
  const double aspect = std::max(1.0, double(size[0])) * (vp[2] - vp[0]) /
                        (std::max(1.0, double(size[1])) * (vp[3] - vp[1]));
  const Camera c = FrameFace(box, aspect);
  camera_->SetFocalPoint(c.focal_point.data());
  camera_->SetPosition(c.position.data());
  camera_->SetViewUp(c.view_up.data());
  camera_->SetViewAngle(c.view_angle_deg);
  const double d = (c.position - c.focal_point).norm();
  camera_->SetClippingRange(std::max(1e-6, d - 2 * box_diagonal_),
                            d + 2 * box_diagonal_);
}

void ScenePipeline::SetPinholeCamera(const PinholeView& view) {
  // OpenCV camera axes in the world: x right, y down, z forward. VTK wants
  // the position, a point ahead and the up direction (−y).
  const Mat3 world_from_camera = view.rotation.transpose();
  const Vec3 centre = -world_from_camera * view.translation;
  const Vec3 ahead = centre + world_from_camera.col(2);
  const Vec3 up = -world_from_camera.col(1);
  camera_->SetPosition(centre.data());
  camera_->SetFocalPoint(ahead.data());
  camera_->SetViewUp(up.data());
  // VTK's view angle is vertical: tan(angle/2) = (h/2) / fy. The principal
  // point shifts the image: VTK translates NDC by −WindowCenter after the
  // projection, and pixel centre v sits at NDC 2(v + 0.5)/w − 1 (x) and
  // 1 − 2(v + 0.5)/h (y, up).
  camera_->SetViewAngle(2.0 * std::atan(0.5 * view.height / view.fy) * 180.0 /
                        3.14159265358979323846);
  const double ndc_x = 2.0 * (view.cx + 0.5) / view.width - 1.0;
  const double ndc_y = 1.0 - 2.0 * (view.cy + 0.5) / view.height;
  camera_->SetWindowCenter(-ndc_x, -ndc_y);
  fixed_clipping_ = view.near_clip > 0 && view.far_clip > view.near_clip;
  if (fixed_clipping_) camera_->SetClippingRange(view.near_clip, view.far_clip);
}

Camera ScenePipeline::camera() const {
  Camera c;
  camera_->GetPosition(c.position.data());
  camera_->GetFocalPoint(c.focal_point.data());
  camera_->GetViewUp(c.view_up.data());
  c.view_angle_deg = camera_->GetViewAngle();
  return c;
}

int ScenePipeline::MeshOfActor(vtkProp* prop) const {
  for (int i = 0; i < static_cast<int>(meshes_.size()); ++i) {
    if (meshes_[i].actor.Get() == prop) return i;
  }
  return -1;
}

Eigen::Matrix4d ScenePipeline::WorldToNdc(int view) const {
  vtkRenderer* r = views_.at(view);
  vtkMatrix4x4* m = camera_->GetCompositeProjectionTransformMatrix(
      r->GetTiledAspectRatio(), -1, 1);
  Eigen::Matrix4d out;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) out(i, j) = m->GetElement(i, j);
  }
  Eigen::Matrix4d display = Eigen::Matrix4d::Identity();
  display.topLeftCorner<3, 3>() *= display_.at(view).scale;
  display.topRightCorner<3, 1>() = display_.at(view).offset;
  return out * display;
}

PixelRect ScenePipeline::ViewRect(int view) const {
  const int* size = window_->GetSize();
  const double* vp = views_.at(view)->GetViewport();
  PixelRect r;
  r.x = static_cast<int>(std::lround(vp[0] * size[0]));
  r.width = static_cast<int>(std::lround(vp[2] * size[0])) - r.x;
  const int y_bottom = static_cast<int>(std::lround(vp[1] * size[1]));
  const int y_top = static_cast<int>(std::lround(vp[3] * size[1]));
  r.y = size[1] - y_top;
  r.height = y_top - y_bottom;
  return r;
}

}  // namespace exclone::viewer::internal
