#include "exclone/viewer/scene_files.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>

#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"

namespace exclone::viewer {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

std::shared_ptr<const Animation> LoadAnimation(const std::filesystem::path& path,
                                               const Mesh& mesh,
                                               double frame_rate) {
  if (path.empty()) return nullptr;
  auto animation = std::make_shared<Animation>(ReadPc2(path, frame_rate));
  if (animation->num_vertices() != mesh.num_vertices()) {
    throw InvalidInputError(path.string() + ": " +
                            std::to_string(animation->num_vertices()) +
                            " points per frame, the mesh has " +
                            std::to_string(mesh.num_vertices()) + " vertices");
  }
  return animation;
}

SceneMesh MakeMesh(const std::string& name, const Mesh& mesh, int view) {
  SceneMesh m;
  m.name = name;
  m.topology = mesh.topology;
  m.rest_positions = mesh.positions;
  m.view = view;
  // About 2000 motion vectors per mesh: denser is unreadable.
  m.motion_vector_stride = std::max(1, mesh.num_vertices() / 2000);
  return m;
}

}  // namespace

bool SceneFiles::Check(std::string* why) const {
  if (source.empty()) return Fail(why, "a source mesh is required");
  if (target.empty() && (!target_animation.empty() ||
                         !target_landmarks.empty() ||
                         !target_reference.empty())) {
    return Fail(why, "target animation/landmarks/reference need a target mesh");
  }
  if (!(frame_rate > 0)) return Fail(why, "frame rate must be > 0");
  return true;
}

Scene LoadScene(const SceneFiles& files) {
  std::string why;
  if (!files.Check(&why)) throw InvalidInputError(why);
  Scene scene;
  scene.frame_rate = files.frame_rate;
  const Mesh source = ReadMesh(files.source);
  SceneMesh s = MakeMesh("source", source, 0);
  s.animation = LoadAnimation(files.source_animation, source, files.frame_rate);
  if (!files.source_landmarks.empty()) {
    s.landmarks = ReadLandmarks(files.source_landmarks, source.positions);
  }
  scene.view_titles.push_back("source: " + files.source.filename().string());
  scene.meshes.push_back(std::move(s));
  if (!files.target.empty()) {
    const Mesh target = ReadMesh(files.target);
    SceneMesh t = MakeMesh("target", target, 1);
    t.color = {0.72, 0.80, 0.88};
    t.animation = LoadAnimation(files.target_animation, target, files.frame_rate);
    t.reference = LoadAnimation(files.target_reference, target, files.frame_rate);
    // "No motion" below 0.1 % of the target's size: eq. 20 divides by the
    // reference motion, which is noise on vertices that barely move.
    t.min_motion = 1e-3 * BoundingBox(target.positions).diagonal().norm();
    if (!files.target_landmarks.empty()) {
      t.landmarks = ReadLandmarks(files.target_landmarks, target.positions);
    }
    scene.view_titles.push_back("target: " + files.target.filename().string());
    scene.meshes.push_back(std::move(t));
  }
  return scene;
}

bool RenderJob::Check(std::string* why) const {
  if (output_dir.empty()) return Fail(why, "an output folder is required");
  if (!render.Check(why)) return false;
  for (int f : frames) {
    if (f < 0) return Fail(why, "frame numbers must be >= 0");
  }
  return true;
}

RenderSummary RenderToFiles(
    const Scene& scene, const RenderJob& job,
    const std::function<void(int frame, const Image& image)>& on_frame) {
  std::string why;
  if (!job.Check(&why)) throw InvalidInputError("render job: " + why);
  const auto start = std::chrono::steady_clock::now();
  RenderSummary summary;
  std::filesystem::create_directories(job.output_dir);
  const int n = scene.num_frames();
  std::vector<int> frames = job.frames;
  if (frames.empty()) {
    for (int f = 0; f < n; ++f) frames.push_back(f);
  }
  if (job.write_frames || on_frame) {
    OffscreenRenderer renderer(scene, job.render);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const int f = std::min(frames[k], n - 1);
      char caption[64];
      std::snprintf(caption, sizeof caption, "frame %d   t = %.2f s", f,
                    f / scene.frame_rate);
      renderer.SetCaption(caption);
      const Image image = renderer.Render(f);
      if (job.write_frames) {
        char name[32];
        std::snprintf(name, sizeof name, "%04d.png", f);
        const auto path = job.output_dir / (job.frame_prefix + name);
        WritePng(path, image);
        summary.files.push_back(path);
        ++summary.frames_written;
      }
      if (on_frame) on_frame(f, image);
      if (job.progress &&
          !job.progress({"render frames", k + 1, frames.size()})) {
        summary.cancelled = true;
        break;
      }
    }
  }
  if (job.contact_sheet && !summary.cancelled) {
    ContactSheetOptions sheet = job.sheet;
    sheet.render = job.render;
    if (sheet.frames.empty()) {
      const int count = std::min(n, 8);
      for (int i = 0; i < count; ++i) {
        sheet.frames.push_back(count == 1 ? 0 : i * (n - 1) / (count - 1));
      }
    }
    if (sheet.title.empty()) {
      sheet.title = scene.view_titles.empty() ? "exclone" : scene.view_titles[0];
      for (std::size_t v = 1; v < scene.view_titles.size(); ++v) {
        sheet.title += "  /  " + scene.view_titles[v];
      }
    }
    const auto path = job.output_dir / "contact_sheet.png";
    WritePng(path, RenderContactSheet(scene, sheet));
    summary.files.push_back(path);
  }
  summary.seconds = std::chrono::duration<double>(
                        std::chrono::steady_clock::now() - start)
                        .count();
  return summary;
}

}  // namespace exclone::viewer
