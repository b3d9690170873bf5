#include "exclone/viewer/viewer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <sstream>

#include <vtkCallbackCommand.h>
#include <vtkCellPicker.h>
#include <vtkInteractorEventRecorder.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkObjectFactory.h>
#include <vtkProperty2D.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkSliderRepresentation2D.h>
#include <vtkSliderWidget.h>
#include <vtkTextProperty.h>

#include "exclone/core/errors.h"
#include "scene_pipeline.h"

namespace exclone::viewer {
namespace internal {
Image CaptureWindowImage(vtkRenderWindow* window);
}  // namespace internal

namespace {

using internal::Ptr;
using Clock = std::chrono::steady_clock;

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

constexpr const char* kHelp =
    "space  play / pause        Right / Left  step      Home / End  first / last\n"
    "l  loop on/off             ]  [  speed x2 / /2     r  reset camera\n"
    "m  landmarks   n  labels   c  correspondence lines\n"
    "w  deformed-source wireframe   v  motion vectors   k  markers\n"
    "e  error colour map (yellow 0 %, red >= 10 %, blue no motion)\n"
    "a  add landmark under the cursor      d  delete nearest landmark\n"
    "g  grab nearest landmark, g again: move it under the cursor\n"
    "s  save landmarks   u  re-clone from the landmarks\n"
    "p  screenshot   h  this help   q  quit";

}  // namespace

// Keys and picking; camera motion is the trackball style's (one camera for
// every view, so the views stay linked).
class ViewerStyle : public vtkInteractorStyleTrackballCamera {
 public:
  static ViewerStyle* New();
  vtkTypeMacro(ViewerStyle, vtkInteractorStyleTrackballCamera)
  void OnChar() override {
    if (on_char) on_char(GetInteractor()->GetKeyCode());
  }
  void OnKeyPress() override {
    const char* sym = GetInteractor()->GetKeySym();
    if (on_key_sym && sym != nullptr) on_key_sym(sym);
  }
  std::function<void(char)> on_char;
  std::function<void(const std::string&)> on_key_sym;
};
vtkStandardNewMacro(ViewerStyle)

struct Viewer::Impl {
  Scene scene;
  ViewerOptions options;
  Ptr<vtkRenderWindow> window;
  Ptr<vtkRenderWindowInteractor> interactor;
  Ptr<ViewerStyle> style;
  std::unique_ptr<internal::ScenePipeline> pipeline;
  Ptr<vtkSliderRepresentation2D> slider_rep;
  Ptr<vtkSliderWidget> slider;
  Ptr<vtkTextActor> hud, help, status;
  Ptr<vtkCellPicker> picker;
  Overlays overlays;
  ViewerSummary summary;
  bool initialized = false;
  bool playing = false;
  bool loop = true;
  double speed = 1.0;
  int anchor_frame = 0;
  Clock::time_point anchor_time;
  std::deque<Clock::time_point> render_times;
  double play_seconds = 0;
  int play_frames = 0;
  Clock::time_point last_play_tick;
  int grabbed_mesh = -1, grabbed_landmark = -1;
  int screenshot_counter = 0;

  void Initialize();
  void ShowFrame(int frame, bool lod = false);
  void UpdateHud();
  void SetStatus(const std::string& text);
  void Tick();
  void TogglePlay();
  void Step(int delta);
  bool PickVertex(int* mesh, int* vertex);
  int NearestLandmark(int mesh, int vertex) const;
  void AddLandmark();
  void DeleteLandmark();
  void GrabLandmark();
  void SaveLandmarks();
  void Screenshot();
  void Reclone();
  std::string NewLandmarkName(int mesh);
  void HandleChar(char key);
  void HandleKeySym(const std::string& sym);
};

bool ViewerOptions::Check(std::string* why) const {
  if (width < 64 || height < 64) return Fail(why, "window must be >= 64x64");
  if (!(speed > 0) || speed > 64) return Fail(why, "speed must be in (0, 64]");
  if (!(landmark_radius > 0) || landmark_radius > 0.5) {
    return Fail(why, "landmark_radius must be in (0, 0.5]");
  }
  return true;
}

Viewer::Viewer(Scene scene, ViewerOptions options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("viewer options: " + why);
  if (!scene.Check(&why)) throw InvalidInputError("scene: " + why);
  if (!DisplayAvailable(&why)) throw Error("cannot open the viewer: " + why);
  Impl& d = *impl_;
  d.scene = std::move(scene);
  d.options = std::move(options);
  d.overlays = d.options.overlays;
  d.loop = d.options.loop;
  d.speed = d.options.speed;
  d.window = Ptr<vtkRenderWindow>::New();
  d.window->SetSize(d.options.width, d.options.height);
  d.window->SetWindowName(d.options.window_title.c_str());
  d.window->SetMultiSamples(0);
  if (d.options.offscreen) d.window->SetOffScreenRendering(1);
  internal::PipelineOptions po;
  po.layout = ViewLayout::kSideBySide;
  po.overlays = d.overlays;
  po.landmark_radius = d.options.landmark_radius;
  po.bottom_margin = 0.1;
  po.recompute_normals = d.options.recompute_normals;
  po.playback_lod_vertices = d.options.playback_lod_vertices;
  d.pipeline = std::make_unique<internal::ScenePipeline>(&d.scene, d.window, po);

  vtkRenderer* overlay = d.pipeline->overlay_renderer();
  d.hud = Ptr<vtkTextActor>::New();
  d.hud->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  // In the strip under the views, right of the slider.
  d.hud->SetPosition(0.72, 0.045);
  d.hud->GetTextProperty()->SetVerticalJustificationToCentered();
  d.hud->GetTextProperty()->SetFontSize(15);
  d.hud->GetTextProperty()->SetColor(1, 1, 0.6);
  overlay->AddViewProp(d.hud);
  d.status = Ptr<vtkTextActor>::New();
  d.status->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  d.status->SetPosition(0.99, 0.115);
  d.status->GetTextProperty()->SetJustificationToRight();
  d.status->GetTextProperty()->SetFontSize(14);
  d.status->GetTextProperty()->SetColor(0.8, 0.9, 1.0);
  overlay->AddViewProp(d.status);
  d.help = Ptr<vtkTextActor>::New();
  d.help->SetInput(kHelp);
  d.help->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  d.help->SetPosition(0.18, 0.5);
  d.help->GetTextProperty()->SetJustificationToLeft();
  d.help->GetTextProperty()->SetVerticalJustificationToCentered();
  d.help->GetTextProperty()->SetFontFamilyToCourier();
  d.help->GetTextProperty()->SetFontSize(15);
  d.help->GetTextProperty()->SetColor(1, 1, 1);
  d.help->GetTextProperty()->SetBackgroundColor(0, 0, 0);
  d.help->GetTextProperty()->SetBackgroundOpacity(0.75);
  d.help->SetVisibility(false);
  overlay->AddViewProp(d.help);

  d.picker = Ptr<vtkCellPicker>::New();
  d.picker->SetTolerance(0.0005);
  d.picker->PickFromListOn();

  d.interactor = Ptr<vtkRenderWindowInteractor>::New();
  d.interactor->SetRenderWindow(d.window);
  d.interactor->SetPicker(d.picker);
  d.style = Ptr<ViewerStyle>::New();
  d.style->on_char = [impl = impl_.get()](char key) { impl->HandleChar(key); };
  d.style->on_key_sym = [impl = impl_.get()](const std::string& sym) {
    impl->HandleKeySym(sym);
  };
  d.style->SetAutoAdjustCameraClippingRange(true);
  d.interactor->SetInteractorStyle(d.style);
  d.UpdateHud();
}

Viewer::~Viewer() {
  if (!impl_) return;
  if (impl_->slider) impl_->slider->EnabledOff();
  if (impl_->style) {
    impl_->style->on_char = nullptr;
    impl_->style->on_key_sym = nullptr;
  }
  impl_->pipeline.reset();
  if (impl_->window) impl_->window->Finalize();
}

void Viewer::Impl::Initialize() {
  if (initialized) return;
  initialized = true;
  interactor->Initialize();
  slider_rep = Ptr<vtkSliderRepresentation2D>::New();
  slider_rep->SetMinimumValue(0);
  slider_rep->SetMaximumValue(std::max(1, scene.num_frames() - 1));
  slider_rep->SetValue(pipeline->frame());
  slider_rep->SetTitleText("");
  slider_rep->SetShowSliderLabel(true);
  slider_rep->SetLabelFormat("%.0f");
  slider_rep->GetPoint1Coordinate()->SetCoordinateSystemToNormalizedDisplay();
  slider_rep->GetPoint1Coordinate()->SetValue(0.05, 0.04);
  slider_rep->GetPoint2Coordinate()->SetCoordinateSystemToNormalizedDisplay();
  slider_rep->GetPoint2Coordinate()->SetValue(0.7, 0.04);
  slider_rep->SetSliderLength(0.015);
  slider_rep->SetSliderWidth(0.03);
  slider_rep->SetTubeWidth(0.006);
  slider_rep->SetEndCapWidth(0.01);
  slider_rep->GetLabelProperty()->SetColor(1, 1, 0.6);
  slider = Ptr<vtkSliderWidget>::New();
  slider->SetInteractor(interactor);
  slider->SetCurrentRenderer(pipeline->overlay_renderer());
  slider->SetRepresentation(slider_rep);
  slider->SetAnimationModeToJump();
  auto on_slide = Ptr<vtkCallbackCommand>::New();
  on_slide->SetClientData(this);
  on_slide->SetCallback([](vtkObject*, unsigned long event, void* self, void*) {
    auto* d = static_cast<Impl*>(self);
    if (event == vtkCommand::StartInteractionEvent) d->playing = false;
    const int f = static_cast<int>(std::lround(d->slider_rep->GetValue()));
    if (f != d->pipeline->frame()) d->ShowFrame(f);
  });
  slider->AddObserver(vtkCommand::StartInteractionEvent, on_slide);
  slider->AddObserver(vtkCommand::InteractionEvent, on_slide);
  slider->EnabledOn();
  auto on_timer = Ptr<vtkCallbackCommand>::New();
  on_timer->SetClientData(this);
  on_timer->SetCallback([](vtkObject*, unsigned long, void* self, void*) {
    static_cast<Impl*>(self)->Tick();
  });
  interactor->AddObserver(vtkCommand::TimerEvent, on_timer);
  window->Render();
}

void Viewer::Impl::ShowFrame(int frame, bool lod) {
  pipeline->SetFrame(frame, lod);
  const internal::Stopwatch render_start = internal::Stopwatch::Now();
  if (slider_rep) slider_rep->SetValue(pipeline->frame());
  const auto now = Clock::now();
  render_times.push_back(now);
  while (render_times.size() > 2 &&
         now - render_times.front() > std::chrono::seconds(1)) {
    render_times.pop_front();
  }
  UpdateHud();
  window->Render();
  window->WaitForCompletion();
  const internal::Stopwatch render_end = internal::Stopwatch::Now();
  ++summary.frames_shown;
  FrameStageTimes& t = summary.times;
  const internal::SetFrameTimes& s = pipeline->last_times();
  ++t.frames;
  t.positions_cpu_ms += s.positions_cpu_ms;
  t.positions_wall_ms += s.positions_wall_ms;
  t.update_cpu_ms += s.update_cpu_ms;
  t.update_wall_ms += s.update_wall_ms;
  t.render_cpu_ms += 1e3 * (render_end.cpu - render_start.cpu);
  t.render_wall_ms += 1e3 * (render_end.wall - render_start.wall);
}

void Viewer::Impl::UpdateHud() {
  double fps = 0;
  if (render_times.size() >= 2) {
    const double dt = std::chrono::duration<double>(render_times.back() -
                                                    render_times.front())
                          .count();
    if (dt > 0) fps = (render_times.size() - 1) / dt;
  }
  char text[256];
  const int f = std::max(0, pipeline->frame());
  std::snprintf(text, sizeof text,
                "frame %d / %d   t = %.2f s   %.1f fps\nspeed x%g   %s%s",
                f, scene.num_frames() - 1, f / scene.frame_rate, fps, speed,
                playing ? "playing" : "paused", loop ? "   loop" : "");
  hud->SetInput(text);
}

void Viewer::Impl::SetStatus(const std::string& text) {
  status->SetInput(text.c_str());
}

void Viewer::Impl::Tick() {
  if (!playing) return;
  const auto now = Clock::now();
  play_seconds += std::chrono::duration<double>(now - last_play_tick).count();
  last_play_tick = now;
  const int n = scene.num_frames();
  const double elapsed = std::chrono::duration<double>(now - anchor_time).count();
  int target = anchor_frame +
               static_cast<int>(std::floor(elapsed * scene.frame_rate * speed));
  if (target >= n) {
    if (loop) {
      anchor_frame = 0;
      anchor_time = now;
      target = 0;
    } else {
      target = n - 1;
      playing = false;
    }
  }
  if (target != pipeline->frame()) {
    ShowFrame(target, playing);
    ++play_frames;
  } else if (!playing) {
    ShowFrame(target);  // stopped at the end: full detail
  }
}

void Viewer::Impl::TogglePlay() {
  playing = !playing;
  if (playing) {
    if (pipeline->frame() >= scene.num_frames() - 1) pipeline->SetFrame(0);
    anchor_frame = pipeline->frame();
    anchor_time = Clock::now();
    last_play_tick = anchor_time;
  } else if (pipeline->lod_active()) {
    ShowFrame(pipeline->frame());  // paused: full detail
    return;
  }
  UpdateHud();
  window->Render();
}

void Viewer::Impl::Step(int delta) {
  playing = false;
  const int n = scene.num_frames();
  int f = pipeline->frame() + delta;
  if (loop) f = ((f % n) + n) % n;
  ShowFrame(std::clamp(f, 0, n - 1));
}

bool Viewer::Impl::PickVertex(int* mesh, int* vertex) {
  if (pipeline->lod_active()) {  // pick on the full meshes
    pipeline->SetFrame(pipeline->frame(), false);
    window->Render();
  }
  const int* pos = interactor->GetEventPosition();
  vtkRenderer* r = interactor->FindPokedRenderer(pos[0], pos[1]);
  if (r == nullptr) return false;
  // A pick list is searched whatever renderer is given, so restrict it to
  // the meshes of the view under the cursor (views share world positions).
  picker->InitializePickList();
  for (int i = 0; i < static_cast<int>(scene.meshes.size()); ++i) {
    const SceneMesh& m = scene.meshes[i];
    if (!m.is_overlay && pipeline->view_renderer(m.view) == r) {
      picker->AddPickList(pipeline->mesh_actor(i));
    }
  }
  if (!picker->Pick(pos[0], pos[1], 0, r)) return false;
  const int m = pipeline->MeshOfActor(picker->GetActor());
  const vtkIdType cell = picker->GetCellId();
  if (m < 0 || cell < 0) return false;
  const SceneMesh& sm = scene.meshes[m];
  if (cell >= sm.topology.num_faces()) return false;
  double world[3];
  picker->GetPickPosition(world);
  const Vec3 p =
      pipeline->MeshFromDisplay(sm.view, Vec3(world[0], world[1], world[2]));
  const Vertices& positions = pipeline->positions()[m];
  int best = -1;
  double best_d = 0;
  for (int v : sm.topology.FaceVertices(FaceId(static_cast<int>(cell)))) {
    const double dist = (positions.row(v).transpose() - p).squaredNorm();
    if (best < 0 || dist < best_d) {
      best = v;
      best_d = dist;
    }
  }
  *mesh = m;
  *vertex = best;
  return best >= 0;
}

int Viewer::Impl::NearestLandmark(int mesh, int vertex) const {
  const auto& lms = scene.meshes[mesh].landmarks;
  const Vertices& p = pipeline->positions()[mesh];
  int best = -1;
  double best_d = 0;
  for (int k = 0; k < static_cast<int>(lms.size()); ++k) {
    const double dist = (p.row(lms[k].vertex.value()) - p.row(vertex)).squaredNorm();
    if (best < 0 || dist < best_d) {
      best = k;
      best_d = dist;
    }
  }
  return best;
}

std::string Viewer::Impl::NewLandmarkName(int mesh) {
  const SceneMesh& self = scene.meshes[mesh];
  auto has = [](const SceneMesh& m, const std::string& name) {
    return std::any_of(m.landmarks.begin(), m.landmarks.end(),
                       [&](const Landmark& l) { return l.name == name; });
  };
  for (const SceneMesh& other : scene.meshes) {
    if (other.is_overlay || other.view == self.view) continue;
    for (const Landmark& l : other.landmarks) {
      if (!has(self, l.name)) return l.name;
    }
  }
  if (options.name_prompt) {
    std::string name = options.name_prompt();
    if (!name.empty() && !has(self, name)) return name;
  }
  for (int k = static_cast<int>(self.landmarks.size());; ++k) {
    const std::string name = "landmark_" + std::to_string(k);
    if (!has(self, name)) return name;
  }
}

void Viewer::Impl::AddLandmark() {
  int mesh = -1, vertex = -1;
  if (!PickVertex(&mesh, &vertex)) {
    SetStatus("add: no mesh under the cursor");
    window->Render();
    return;
  }
  SceneMesh& m = scene.meshes[mesh];
  Landmark l;
  l.name = NewLandmarkName(mesh);
  l.vertex = VertexId(vertex);
  l.position = m.rest_positions.row(vertex).transpose();
  m.landmarks.push_back(l);
  ++summary.landmarks_added;
  pipeline->UpdateLandmarks();
  SetStatus("added '" + l.name + "' on " + m.name + " at vertex " +
            std::to_string(vertex));
  window->Render();
}

void Viewer::Impl::DeleteLandmark() {
  int mesh = -1, vertex = -1;
  if (!PickVertex(&mesh, &vertex)) return;
  const int k = NearestLandmark(mesh, vertex);
  if (k < 0) return;
  auto& lms = scene.meshes[mesh].landmarks;
  SetStatus("deleted '" + lms[k].name + "' on " + scene.meshes[mesh].name);
  lms.erase(lms.begin() + k);
  grabbed_mesh = grabbed_landmark = -1;
  ++summary.landmarks_deleted;
  pipeline->UpdateLandmarks();
  window->Render();
}

void Viewer::Impl::GrabLandmark() {
  int mesh = -1, vertex = -1;
  if (!PickVertex(&mesh, &vertex)) return;
  if (grabbed_mesh < 0) {
    const int k = NearestLandmark(mesh, vertex);
    if (k < 0) return;
    grabbed_mesh = mesh;
    grabbed_landmark = k;
    SetStatus("moving '" + scene.meshes[mesh].landmarks[k].name +
              "': press g at its new place");
  } else if (mesh != grabbed_mesh) {
    SetStatus("move: pick on the same mesh (" + scene.meshes[grabbed_mesh].name +
              ")");
  } else {
    Landmark& l = scene.meshes[mesh].landmarks[grabbed_landmark];
    l.vertex = VertexId(vertex);
    l.position = scene.meshes[mesh].rest_positions.row(vertex).transpose();
    ++summary.landmarks_moved;
    SetStatus("moved '" + l.name + "' to vertex " + std::to_string(vertex));
    grabbed_mesh = grabbed_landmark = -1;
    pipeline->UpdateLandmarks();
  }
  window->Render();
}

void Viewer::Impl::SaveLandmarks() {
  int saved = 0;
  std::string errors;
  for (std::size_t i = 0; i < scene.meshes.size() &&
                          i < options.landmark_files.size();
       ++i) {
    const auto& path = options.landmark_files[i];
    if (path.empty()) continue;
    try {
      WriteLandmarks(path, scene.meshes[i].landmarks);
      summary.files_written.push_back(path);
      ++saved;
    } catch (const Error& e) {
      errors += std::string(" ") + e.what();
    }
  }
  SetStatus(errors.empty() ? "saved " + std::to_string(saved) + " landmark file(s)"
                           : "save failed:" + errors);
  window->Render();
}

void Viewer::Impl::Screenshot() {
  std::filesystem::path path;
  do {
    path = options.screenshot_dir /
           ("screenshot_" + std::to_string(screenshot_counter++) + ".png");
  } while (std::filesystem::exists(path));
  try {
    WritePng(path, internal::CaptureWindowImage(window));
    summary.files_written.push_back(path);
    SetStatus("wrote " + path.string());
  } catch (const Error& e) {
    SetStatus(std::string("screenshot failed: ") + e.what());
  }
  window->Render();
}

void Viewer::Impl::Reclone() {
  if (!options.reclone) {
    SetStatus("re-clone: not available (no operator to rebuild)");
    window->Render();
    return;
  }
  // The callback replaces mappers inside `scene`; keep the old ones so a
  // failed rebuild leaves playback as it was.
  std::vector<FrameMapper> before;
  for (const SceneMesh& m : scene.meshes) before.push_back(m.derive);
  try {
    const std::string message = options.reclone(&scene);
    std::string why;
    if (!scene.Check(&why)) throw InvalidInputError(why);
    ++summary.reclones;
    SetStatus(message.empty() ? "re-cloned" : message);
  } catch (const Error& e) {
    for (std::size_t i = 0; i < scene.meshes.size() && i < before.size(); ++i) {
      scene.meshes[i].derive = before[i];
    }
    SetStatus(std::string("re-clone failed: ") + e.what());
  }
  ShowFrame(pipeline->frame());
}

void Viewer::Impl::HandleChar(char key) {
  Overlays& o = overlays;
  bool overlay_changed = true;
  switch (key) {
    case ' ': TogglePlay(); return;
    case 'l': loop = !loop; overlay_changed = false; break;
    case ']': speed = std::min(64.0, speed * 2); overlay_changed = false; break;
    case '[': speed = std::max(1.0 / 64, speed / 2); overlay_changed = false; break;
    case 'r': pipeline->ResetCamera(); overlay_changed = false; break;
    case 'm': o.landmarks = !o.landmarks; break;
    case 'n': o.landmark_labels = !o.landmark_labels; break;
    case 'c': o.correspondence_lines = !o.correspondence_lines; break;
    case 'w': o.wireframe = !o.wireframe; break;
    case 'v': o.motion_vectors = !o.motion_vectors; break;
    case 'e': o.error_map = !o.error_map; break;
    case 'k': o.markers = !o.markers; break;
    case 'h': help->SetVisibility(!help->GetVisibility()); overlay_changed = false; break;
    case 'a': AddLandmark(); return;
    case 'd': DeleteLandmark(); return;
    case 'g': GrabLandmark(); return;
    case 's': SaveLandmarks(); return;
    case 'p': Screenshot(); return;
    case 'u': Reclone(); return;
    case 'q': interactor->TerminateApp(); return;
    default: return;
  }
  if (overlay_changed) pipeline->SetOverlays(o);
  if (playing) {  // speed changes re-anchor the clock at the current frame
    anchor_frame = pipeline->frame();
    anchor_time = Clock::now();
  }
  UpdateHud();
  window->Render();
}

void Viewer::Impl::HandleKeySym(const std::string& sym) {
  if (sym == "Right") Step(1);
  else if (sym == "Left") Step(-1);
  else if (sym == "Home") { playing = false; ShowFrame(0); }
  else if (sym == "End") { playing = false; ShowFrame(scene.num_frames() - 1); }
  else if (sym == "Escape") interactor->TerminateApp();
}

ViewerSummary Viewer::Run() {
  Impl& d = *impl_;
  d.Initialize();
  d.interactor->CreateRepeatingTimer(5);
  if (d.options.start_playing && d.scene.num_frames() > 1 && !d.playing) {
    d.TogglePlay();
  }
  d.ShowFrame(d.pipeline->frame());
  d.interactor->Start();
  d.summary.mean_fps = d.play_seconds > 0 ? d.play_frames / d.play_seconds : 0;
  return d.summary;
}

void Viewer::ShowFrame(int frame) {
  impl_->Initialize();
  impl_->ShowFrame(frame);
}

void Viewer::PlayFrame(int frame) {
  impl_->Initialize();
  impl_->ShowFrame(frame, /*lod=*/true);
}

int Viewer::PlaybackVertices(int mesh) const {
  const int lod = impl_->pipeline->LodVertices(mesh);
  return lod > 0 ? lod : impl_->scene.meshes.at(mesh).num_vertices();
}

int Viewer::current_frame() const { return impl_->pipeline->frame(); }

void Viewer::PlayEvents(const std::string& events) {
  impl_->Initialize();
  auto recorder = Ptr<vtkInteractorEventRecorder>::New();
  recorder->SetInteractor(impl_->interactor);
  recorder->ReadFromInputStringOn();
  recorder->SetInputString(events.c_str());
  recorder->Play();
  recorder->Stop();
  recorder->SetInteractor(nullptr);
}

const Scene& Viewer::scene() const { return impl_->scene; }
const ViewerSummary& Viewer::summary() const { return impl_->summary; }
Eigen::Matrix4d Viewer::WorldToNdc(int view) const {
  return impl_->pipeline->WorldToNdc(view);
}
PixelRect Viewer::ViewRect(int view) const {
  return impl_->pipeline->ViewRect(view);
}
Image Viewer::Capture() const {
  return internal::CaptureWindowImage(impl_->window);
}

}  // namespace exclone::viewer
