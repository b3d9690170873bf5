#include "view_scene.h"

#include "exclone/capture/recording_io.h"
#include "exclone/clone/landmarks.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/core/transform.h"
#include "exclone/solve/marker_map.h"
#include "exclone/solve/stabilisation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace exclone::cli {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

using OperatorPtr = std::shared_ptr<const clone::CloneOperator>;

// The deformed source of figure 12 in motion: the source morphed onto the
// target, moved by the source's own (unadjusted) displacement.
viewer::FrameMapper DeformedSourceMapper(Vertices deformed, Vertices rest) {
  return [deformed = std::move(deformed),
          rest = std::move(rest)](const Vertices& frame) -> Vertices {
    return deformed + (frame - rest);
  };
}

Mesh SceneMeshAsMesh(const viewer::SceneMesh& m) {
  Mesh mesh;
  mesh.topology = m.topology;
  mesh.positions = m.rest_positions;
  return mesh;
}

// Recorded markers (capture mm) in the source mesh frame, per frame, and the
// bound points on the source surface, per frame.
void AddMarkers(const ViewSceneOptions& options,
                viewer::Scene* scene,
                std::vector<std::string>* notes) {
  const viewer::SceneMesh& source = scene->meshes[kSourceMesh];
  MarkerSequence seq = capture::ReadRecording(options.recording).sequence;
  const solve::MarkerMap map = solve::ReadMarkerMap(options.marker_map);
  // A take in m or cm the binding detected (capture_mm_per_unit): to mm,
  // as SolveTake reads it.
  seq.positions *= map.capture_mm_per_unit;
  map.CheckAgainstMesh(source.topology, source.rest_positions,
                       options.marker_map.string());
  // Map entries by recording marker.
  std::vector<int> entry_of(seq.num_markers(), -1);
  int bound = 0;
  for (int k = 0; k < seq.num_markers(); ++k) {
    const int e = map.Find(seq.labels[k]);
    if (e >= 0 && map.markers[e].role != solve::MarkerRole::kIgnore &&
        map.markers[e].binding.is_bound()) {
      entry_of[k] = e;
      ++bound;
    }
  }
  if (bound == 0) {
    throw InvalidInputError(options.marker_map.string() + ": no marker of " +
                            options.recording.string() +
                            " is bound in the map");
  }
  const int neutral = std::clamp(map.neutral_frame.value_or(0), 0,
                                 std::max(0, seq.num_frames() - 1));
  // Head stabilisation from the rigid markers (when there are enough), so
  // the recorded markers follow the face and not the head's motion.
  std::vector<MarkerId> rigid;
  for (int k = 0; k < seq.num_markers(); ++k) {
    if (entry_of[k] >= 0 &&
        map.markers[entry_of[k]].role == solve::MarkerRole::kRigid) {
      rigid.push_back(MarkerId(k));
    }
  }
  std::vector<Rigid3> head_from_capture(seq.num_frames());
  if (rigid.size() >= 3) {
    const solve::PoseTrack track =
        solve::EstimateHeadPoses(seq, rigid, neutral);
    for (int f = 0; f < seq.num_frames(); ++f) {
      head_from_capture[f] = track.poses[f].capture_from_head.Inverse();
    }
    notes->push_back("markers: head stabilised by " +
                     std::to_string(rigid.size()) + " rigid markers");
  }
  auto bound_rest = [&](int k) {
    return map.markers[entry_of[k]].binding.Position(source.topology,
                                                     source.rest_positions);
  };
  Sim3 source_from_capture;
  if (map.source_from_capture) {
    source_from_capture = *map.source_from_capture;
  } else {
    // Fit it: neutral-frame markers onto their bound rest positions.
    std::vector<int> used;
    for (int k = 0; k < seq.num_markers(); ++k) {
      if (entry_of[k] >= 0 && seq.IsValid(neutral, MarkerId(k)))
        used.push_back(k);
    }
    Vertices from(used.size(), 3), to(used.size(), 3);
    for (std::size_t i = 0; i < used.size(); ++i) {
      from.row(i) = seq.Position(neutral, MarkerId(used[i])).transpose();
      to.row(i) = bound_rest(used[i]).transpose();
    }
    source_from_capture = FitSimilarity(from, to);
    notes->push_back("markers: capture → source similarity fitted on " +
                     std::to_string(used.size()) + " markers of frame " +
                     std::to_string(neutral));
  }
  viewer::MarkerSet recorded, on_mesh;
  recorded.name = "recorded markers";
  recorded.color = {0.1, 0.85, 0.2};
  on_mesh.name = "bound positions";
  on_mesh.color = {1.0, 0.55, 0.0};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int f = 0; f < seq.num_frames(); ++f) {
    Vertices rec(seq.num_markers(), 3), on(seq.num_markers(), 3);
    const Vertices positions = source.animation
                                   ? source.animation->Frame(std::min(
                                         f, source.animation->num_frames() - 1))
                                   : source.rest_positions;
    for (int k = 0; k < seq.num_markers(); ++k) {
      rec.row(k).setConstant(nan);
      on.row(k).setConstant(nan);
      if (entry_of[k] < 0) continue;
      on.row(k) = map.markers[entry_of[k]]
                      .binding.Position(source.topology, positions)
                      .transpose();
      if (!seq.IsValid(f, MarkerId(k))) continue;
      rec.row(k) =
          source_from_capture
              .Apply(head_from_capture[f].Apply(seq.Position(f, MarkerId(k))))
              .transpose();
    }
    recorded.frames.push_back(std::move(rec));
    on_mesh.frames.push_back(std::move(on));
  }
  scene->markers.push_back(std::move(recorded));
  scene->markers.push_back(std::move(on_mesh));
  notes->push_back("markers: " + std::to_string(bound) + " of " +
                   std::to_string(seq.num_markers()) + " bound, " +
                   std::to_string(seq.num_frames()) + " frames");
}

}  // namespace

bool ViewSceneOptions::Check(std::string* why) const {
  if (!files.Check(why)) return false;
  const bool live = !operator_path.empty() || build_operator;
  if (live && files.target.empty()) {
    return Fail(why, "live cloning (--operator / --clone) needs --target");
  }
  if (live && !files.target_animation.empty()) {
    return Fail(why,
                "give either --target-animation (pre-baked) or "
                "--operator / --clone (live cloning), not both");
  }
  if (!operator_path.empty() && build_operator) {
    return Fail(why, "give either --operator or --clone");
  }
  if (build_operator &&
      (files.source_landmarks.empty() || files.target_landmarks.empty())) {
    return Fail(why, "--clone needs --source-landmarks and --target-landmarks");
  }
  if (!deformed_source.empty() && operator_path.empty()) {
    return Fail(why,
                "--deformed-source goes with --operator (a built "
                "operator has its own)");
  }
  if (recording.empty() != marker_map.empty()) {
    return Fail(why, "--recording and --map go together");
  }
  return clone.Check(why);
}

viewer::FrameMapper LiveCloneMapper(OperatorPtr op) {
  if (!op) throw InvalidInputError("LiveCloneMapper: no operator");
  // Scratch buffers shared by the copies of the mapper (the viewer calls it
  // from one thread): no allocation per frame but the returned matrix.
  auto motion = std::make_shared<std::vector<float>>(
      3 * static_cast<std::size_t>(op->num_source_vertices()));
  auto out = std::make_shared<std::vector<float>>(
      3 * static_cast<std::size_t>(op->num_target_vertices()));
  return [op, motion, out](const Vertices& frame) -> Vertices {
    if (frame.rows() != op->num_source_vertices()) {
      throw InvalidInputError("live cloning: source frame has " +
                              std::to_string(frame.rows()) +
                              " vertices, the operator expects " +
                              std::to_string(op->num_source_vertices()));
    }
    const double* p = frame.data();
    const double* rest = op->source_neutral().data();
    float* m = motion->data();
    for (std::size_t i = 0; i < motion->size(); ++i) {
      m[i] = static_cast<float>(p[i] - rest[i]);
    }
    op->Apply(m, out->data());
    op->FinishMotion(out->data());
    Vertices target(op->num_target_vertices(), 3);
    const double* t_rest = op->target_neutral().data();
    double* t = target.data();
    const float* o = out->data();
    for (std::size_t i = 0; i < out->size(); ++i) t[i] = t_rest[i] + o[i];
    return target;
  };
}

clone::CloneOperator BuildOperatorFromScene(const viewer::Scene& scene,
                                            const clone::CloneOptions& options,
                                            std::vector<std::string>* unmatched,
                                            clone::CloneSummary* summary) {
  const viewer::SceneMesh& s = scene.meshes.at(kSourceMesh);
  const viewer::SceneMesh& t = scene.meshes.at(kTargetMesh);
  std::vector<int> s_ids, t_ids;
  std::vector<std::string> names;
  for (const viewer::Landmark& ls : s.landmarks) {
    const auto it = std::find_if(
        t.landmarks.begin(), t.landmarks.end(),
        [&](const viewer::Landmark& lt) { return lt.name == ls.name; });
    if (it == t.landmarks.end()) {
      if (unmatched) unmatched->push_back(ls.name);
      continue;
    }
    names.push_back(ls.name);
    s_ids.push_back(ls.vertex.value());
    t_ids.push_back(it->vertex.value());
  }
  for (const viewer::Landmark& lt : t.landmarks) {
    if (std::find(names.begin(), names.end(), lt.name) == names.end() &&
        unmatched) {
      unmatched->push_back(lt.name);
    }
  }
  if (names.size() < 4) {
    throw InvalidInputError(
        "re-clone needs at least 4 landmarks named on "
        "both meshes, there are " +
        std::to_string(names.size()));
  }
  const Mesh source = SceneMeshAsMesh(s);
  const Mesh target = SceneMeshAsMesh(t);
  return clone::CloneOperator::Build(
      source, clone::LandmarksFromVertices(source, s_ids, names), target,
      clone::LandmarksFromVertices(target, t_ids, names), options, summary);
}

ViewScene BuildViewScene(const ViewSceneOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError(why);
  ViewScene out;
  out.scene = viewer::LoadScene(options.files);
  out.current = std::make_shared<OperatorPtr>();
  viewer::Scene& scene = out.scene;
  const bool has_target =
      scene.meshes.size() > static_cast<std::size_t>(kTargetMesh);

  if (!options.operator_path.empty()) {
    auto op = std::make_shared<clone::CloneOperator>(
        clone::CloneOperator::Load(options.operator_path));
    const int vs = scene.meshes[kSourceMesh].num_vertices();
    const int vt = scene.meshes[kTargetMesh].num_vertices();
    if (op->num_source_vertices() != vs || op->num_target_vertices() != vt) {
      throw InvalidInputError(
          options.operator_path.string() + ": operator for " +
          std::to_string(op->num_source_vertices()) + " source / " +
          std::to_string(op->num_target_vertices()) +
          " target vertices, the meshes have " + std::to_string(vs) + " / " +
          std::to_string(vt));
    }
    *out.current = op;
    out.notes.push_back("live cloning with " + options.operator_path.string() +
                        " (" + std::to_string(op->matrix().nonZeros()) +
                        " non-zeros)");
  } else if (options.build_operator) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::string> unmatched;
    *out.current = std::make_shared<clone::CloneOperator>(
        BuildOperatorFromScene(scene, options.clone, &unmatched, nullptr));
    char line[128];
    std::snprintf(
        line, sizeof line, "live cloning, operator built in %.1f s",
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count());
    out.notes.push_back(line);
  }

  int deformed_mesh = -1;
  if (const OperatorPtr& op = *out.current) {
    viewer::SceneMesh& target = scene.meshes[kTargetMesh];
    target.derived_from = kSourceMesh;
    target.derive = LiveCloneMapper(op);
    const viewer::SceneMesh& source = scene.meshes[kSourceMesh];
    Vertices deformed = op->deformed_source();
    if (!options.deformed_source.empty()) {
      deformed = ReadMesh(options.deformed_source).positions;
      if (deformed.rows() != source.num_vertices()) {
        throw InvalidInputError(options.deformed_source.string() + ": " +
                                std::to_string(deformed.rows()) +
                                " vertices, the source has " +
                                std::to_string(source.num_vertices()));
      }
    }
    if (deformed.rows() == source.num_vertices()) {
      viewer::SceneMesh d;
      d.name = "deformed source";
      d.topology = source.topology;
      d.rest_positions = deformed;
      d.derived_from = kSourceMesh;
      d.derive = DeformedSourceMapper(deformed, source.rest_positions);
      d.motion_vector_stride = source.motion_vector_stride;
      if (options.deformed_source_overlay) {
        d.view = target.view;
        d.representation = viewer::Representation::kWireframe;
        d.is_overlay = true;
        d.color = {0.2, 0.9, 1.0};
        d.opacity = 0.6;
      } else {
        d.view = static_cast<int>(scene.view_titles.size());
        d.color = {0.80, 0.86, 0.72};
        scene.view_titles.push_back("deformed source (fig. 12)");
      }
      deformed_mesh = static_cast<int>(scene.meshes.size());
      scene.meshes.push_back(std::move(d));
    } else {
      out.notes.push_back(
          "no deformed source: a loaded operator does not store it "
          "(--deformed-source MESH, or re-clone with u)");
    }
  }

  if (has_target) {
    const clone::CloneOptions clone_options = options.clone;
    const Vertices source_rest = scene.meshes[kSourceMesh].rest_positions;
    auto current = out.current;
    out.reclone = [clone_options, source_rest, current,
                   deformed_mesh](viewer::Scene* s) -> std::string {
      const auto start = std::chrono::steady_clock::now();
      std::vector<std::string> unmatched;
      clone::CloneSummary summary;
      auto op = std::make_shared<clone::CloneOperator>(
          BuildOperatorFromScene(*s, clone_options, &unmatched, &summary));
      viewer::SceneMesh& target = s->meshes[kTargetMesh];
      target.derived_from = kSourceMesh;
      target.derive = LiveCloneMapper(op);
      if (deformed_mesh >= 0) {
        viewer::SceneMesh& d = s->meshes[deformed_mesh];
        d.rest_positions = op->deformed_source();
        d.derive = DeformedSourceMapper(op->deformed_source(), source_rest);
      }
      *current = op;
      char line[160];
      std::snprintf(line, sizeof line, "re-cloned from %d landmarks in %.1f s",
                    summary.num_landmarks,
                    std::chrono::duration<double>(
                        std::chrono::steady_clock::now() - start)
                        .count());
      std::string text = line;
      if (!unmatched.empty()) {
        text += "; unmatched:";
        for (const auto& n : unmatched) text += " " + n;
      }
      return text;
    };
  }

  if (!options.recording.empty()) AddMarkers(options, &scene, &out.notes);
  return out;
}

}  // namespace exclone::cli
