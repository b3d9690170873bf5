// The file-level jobs of `exclone clone` / `exclone evaluate`.
#include "exclone/clone/clone_job.h"

#include "exclone/core/flip_repair.h"
#include "exclone/core/geometry.h"
#include "exclone/core/log.h"
#include "parallel.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include <nlohmann/json.hpp>

#include "exclone/clone/landmark_search.h"
#include "exclone/clone/orientation.h"
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

namespace exclone::clone {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

std::vector<fs::path> ObjFiles(const fs::path& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw IoError(folder.string() + ": not a folder");
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && ext == ".obj") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool CloneJobOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  // With --operator, --target may still be given: the operator's target
  // mesh, whose faces blendshape outputs and the repair need.
  const bool build = !source.empty() || !source_landmarks.empty() ||
                     !target_landmarks.empty() ||
                     (!target.empty() && operator_path.empty());
  if (build && !operator_path.empty()) {
    return fail("give either --operator (and optionally --target, its target mesh) or the "
                "source/target meshes and landmarks, not both");
  }
  if (!build && operator_path.empty()) {
    return fail("give --source, --source-landmarks, --target and "
                "--target-landmarks (or --operator)");
  }
  if (build && (source.empty() || target.empty() ||
                source_landmarks.empty() != target_landmarks.empty())) {
    return fail("building an operator needs --source and --target, and "
                "either both --source-landmarks and --target-landmarks or "
                "neither (then the landmarks are searched automatically)");
  }
  if (blendshapes.empty() == animation.empty()) {
    return fail("give exactly one of --blendshapes and --animation");
  }
  if (source_up.empty() != source_forward.empty() ||
      target_up.empty() != target_forward.empty()) {
    return fail("give a mesh's up and forward axes together "
                "(--source-up with --source-forward, --target-up with "
                "--target-forward)");
  }
  if (apply_threads < 0) return fail("--threads must be >= 0");
  if (!operator_path.empty() && !blendshapes.empty() && target.empty()) {
    return fail("blendshape outputs of a saved operator need its target mesh "
                "(--target: the faces of the OBJs written)");
  }
  if (out.empty()) return fail("--out is required");
  if (!(frame_rate > 0)) return fail("frame rate must be > 0");
  std::string w;
  if (!clone.Check(&w)) return fail(w);
  return true;
}

void SetMeshAxes(const std::string& source_up, const std::string& source_forward,
                 const std::string& target_up, const std::string& target_forward,
                 CloneOptions* options) {
  if (!source_up.empty()) {
    options->source_up = RotationFromAxisNames(source_up, source_forward).row(1).transpose();
  }
  if (!target_up.empty()) {
    options->target_up = RotationFromAxisNames(target_up, target_forward).row(1).transpose();
    options->target_up_from_landmarks = false;
    if (options->projection.axis_direction == Vec3::UnitY()) {
      options->projection.axis_direction = options->target_up;
    }
  }
}

CloneJobResult RunCloneJob(const CloneJobOptions& o,
                           const ProgressCallback& progress) {
  std::string why;
  if (!o.Check(&why)) throw InvalidInputError("clone: " + why);
  CloneJobResult result;
  CloneOperator op;
  Mesh source, target;
  if (o.operator_path.empty()) {
    source = ReadMesh(o.source);
    target = ReadMesh(o.target);
    LandmarkSet sl, tl;
    std::string source_auto_up, source_auto_forward, target_auto_up, target_auto_forward;
    if (o.source_landmarks.empty()) {
      // No landmark files: the paper's §3 search on both meshes.
      AutomaticCorrespondences c;
      try {
        FindLandmarksOptions so, to;
        so.up = o.source_up;
        so.forward = o.source_forward;
        to.up = o.target_up;
        to.forward = o.target_forward;
        c = FindCorrespondences(source, target, so, to);
      } catch (const InvalidInputError& e) {
        // "source mesh: …" / "target mesh: …" → the file's name.
        std::string m = e.what();
        for (const auto& [which, path] : {std::pair{"source mesh: ", &o.source},
                                          std::pair{"target mesh: ", &o.target}}) {
          if (m.rfind(which, 0) == 0) {
            m = path->string() + ": " + m.substr(std::strlen(which));
          }
        }
        throw InvalidInputError(m);
      }
      fs::create_directories(o.out);
      WriteLandmarkSearch(o.out / "source_landmarks.json", c.source_search);
      WriteLandmarkSearch(o.out / "target_landmarks.json", c.target_search);
      result.automatic_landmarks = c.BriefReport();
      source_auto_up = c.source_search.auto_up;
      source_auto_forward = c.source_search.auto_forward;
      target_auto_up = c.target_search.auto_up;
      target_auto_forward = c.target_search.auto_forward;
      sl = c.source;
      tl = c.target;
    } else {
      sl = ReadLandmarks(o.source_landmarks, source);
      tl = ReadLandmarks(o.target_landmarks, target);
    }
    // Axes named (--source-up …) or found by the search on its own
    // (auto_orient): the lips' up, the target's projection axis.
    CloneOptions co = o.clone;
    const bool named_source = !o.source_up.empty(), named_target = !o.target_up.empty();
    SetMeshAxes(named_source ? o.source_up : source_auto_up,
                named_source ? o.source_forward : source_auto_forward,
                named_target ? o.target_up : target_auto_up,
                named_target ? o.target_forward : target_auto_forward, &co);
    op = CloneOperator::Build(source, sl, target, tl, co, &result.summary);
    if (!o.save_operator.empty()) op.Save(o.save_operator);
  } else {
    op = CloneOperator::Load(o.operator_path);
    if (o.set_part_rules) {
      try {
        op.SetPartMotion(o.clone.part_motion, o.clone.part_motion_overrides);
      } catch (const InvalidInputError& e) {
        throw InvalidInputError(o.operator_path.string() + ": " + e.what());
      }
    }
    for (const PartMotionRules::Part& p : op.part_rules().parts()) {
      result.summary.parts.push_back({static_cast<int>(p.vertices.size()), p.motion});
    }
    source.positions = op.source_neutral();
    if (!o.target.empty()) {
      // The operator's own target: same vertices, same rest positions.
      target = ReadMesh(o.target);
      if (target.num_vertices() != op.num_target_vertices()) {
        throw InvalidInputError(o.target.string() + ": " +
                                std::to_string(target.num_vertices()) +
                                " vertices, the operator's target has " +
                                std::to_string(op.num_target_vertices()));
      }
      const double diff = (target.positions - op.target_neutral()).cwiseAbs().maxCoeff();
      const double size = BoundingBox(op.target_neutral()).diagonal().norm();
      if (!(diff <= 1e-5 * size)) {
        throw InvalidInputError(o.target.string() + ": not the operator's target (a vertex is " +
                                std::to_string(diff) + " away from the operator's neutral)");
      }
      target.positions = op.target_neutral();
    }
  }
  fs::create_directories(o.out);
  const auto start = Clock::now();
  if (!o.blendshapes.empty()) {
    const BlendshapeSet shapes = ReadBlendshapeFolder(o.blendshapes, source.positions);
    BlendshapeSet cloned;
    const Vertices normals = o.flip_repair_rings > 0
                                 ? TriangleNormals(target.topology, target.positions)
                                 : Vertices();
    for (int i = 0; i < shapes.size(); ++i) {
      cloned.names.push_back(shapes.names[i]);
      // Linear: blendshapes are mixed downstream, and the lip contact push
      // is only right on the mixed frame.
      cloned.deltas.push_back(
          op.ApplyMotion(shapes.deltas[i], /*lip_contact=*/false,
                         o.apply_threads));
      if (o.flip_repair_rings > 0) {
        Vertices shape = target.positions + cloned.deltas.back();
        const FlipRepairResult fr = RepairInvertedTriangles(
            target.topology, target.positions, normals, &shape, o.flip_repair_rings);
        result.inverted_before += fr.inverted_before;
        result.inverted_after += fr.inverted_after;
        if (fr.inverted_before > 0) {
          ++result.outputs_repaired;
          cloned.deltas.back() = shape - target.positions;
        }
      }
      if (progress && !progress({"clone blendshapes", std::size_t(i + 1),
                                 std::size_t(shapes.size())})) {
        throw InvalidInputError("clone: cancelled");
      }
    }
    result.seconds_apply = std::chrono::duration<double>(Clock::now() - start).count();
    for (const Vertices& d : cloned.deltas) {
      result.flipped_triangles_max = std::max(
          result.flipped_triangles_max,
          CountFlippedTriangles(target.topology, target.positions,
                                target.positions + d));
    }
    WriteBlendshapeFolder(o.out, target.topology, target.positions, cloned);
    result.num_outputs = cloned.size();
  } else {
    // Streamed: a long take onto a dense target does not fit in memory
    // (3000 frames of 100k vertices are 3.7 GB of output).
    // A saved operator has no target faces: nothing to repair against.
    std::function<void(float*, int)> repair;
    FrameRepairStats stats;
    if (target.topology.num_faces() == 0 && o.flip_repair_rings > 0) {
      const std::string w =
          "frames not checked for inverted triangles: a saved operator has no target faces "
          "(give its target mesh with --target to repair them)";
      result.summary.warnings.push_back(w);
      LogWarning(w);
    }
    if (target.topology.num_faces() > 0 && o.flip_repair_rings > 0) {
      repair = [&](float* frames, int count) {
        const FrameRepairStats s =
            RepairFrames(target, o.flip_repair_rings, frames, count, o.apply_threads);
        stats.inverted_before += s.inverted_before;
        stats.inverted_after += s.inverted_after;
        stats.frames_repaired += s.frames_repaired;
      };
    }
    const StreamedAnimation streamed = ClonePc2Animation(
        op, o.animation, o.out / (o.animation.stem().string() + ".pc2"),
        o.frame_rate, o.apply_threads, progress, std::size_t(64) << 20, repair);
    result.inverted_before = stats.inverted_before;
    result.inverted_after = stats.inverted_after;
    result.outputs_repaired = stats.frames_repaired;
    result.seconds_apply = std::chrono::duration<double>(Clock::now() - start).count();
    result.num_outputs = streamed.num_frames;
  }
  result.summary_path = o.out / "summary.json";
  const std::string json = CloneSummaryJson(result);
  WriteFileAtomically(result.summary_path,
                      [&](std::ostream& os) { os << json; }, false);
  return result;
}

StreamedAnimation ClonePc2Animation(const CloneOperator& op, const fs::path& in,
                                    const fs::path& out, double frame_rate,
                                    int num_threads,
                                    const ProgressCallback& progress,
                                    std::size_t block_bytes,
                                    const std::function<void(float*, int)>& per_block) {
  Pc2Reader reader(in, frame_rate);
  if (reader.num_vertices() != op.num_source_vertices()) {
    throw InvalidInputError(in.string() + ": the animation has " +
                            std::to_string(reader.num_vertices()) +
                            " vertices per frame, the operator's source mesh " +
                            std::to_string(op.num_source_vertices()));
  }
  if (num_threads < 0) {
    throw InvalidInputError("clone: the number of threads must be >= 0");
  }
  const std::size_t ns = 3 * std::size_t(op.num_source_vertices());
  const std::size_t nt = 3 * std::size_t(op.num_target_vertices());
  const std::size_t frame_bytes = sizeof(float) * (ns + nt);
  StreamedAnimation r;
  r.frame_rate = reader.frame_rate();
  r.block_frames = static_cast<int>(std::clamp<std::size_t>(
      block_bytes / std::max<std::size_t>(frame_bytes, 1), 1,
      std::size_t(std::max(reader.num_frames(), 1))));
  std::vector<float> source(ns * r.block_frames), target(nt * r.block_frames);
  Pc2Writer writer(out, op.num_target_vertices(), reader.num_frames(),
                   reader.start_frame());
  while (reader.next_frame() < reader.num_frames()) {
    const int count =
        std::min(r.block_frames, reader.num_frames() - reader.next_frame());
    reader.Read(count, source.data());
    op.ApplyFrames(source.data(), count, target.data(), num_threads);
    if (per_block) per_block(target.data(), count);
    writer.Write(count, target.data());
    if (progress && !progress({"clone frames", std::size_t(reader.next_frame()),
                               std::size_t(reader.num_frames())})) {
      throw InvalidInputError("clone: cancelled");
    }
  }
  writer.Commit();
  r.num_frames = reader.num_frames();
  return r;
}

FrameRepairStats RepairFrames(const Mesh& target, int max_rings, float* frames,
                              int num_frames, int num_threads) {
  if (max_rings < 1 || target.topology.num_faces() == 0 || num_frames < 0) {
    throw InvalidInputError("RepairFrames: needs a target with faces and max_rings >= 1");
  }
  const int n = target.num_vertices();
  const Vertices normals = TriangleNormals(target.topology, target.positions);
  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
  // Per chunk, summed in chunk order (the sums do not depend on threads).
  std::vector<FrameRepairStats> per_chunk(
      static_cast<std::size_t>(std::max(1, internal::ResolveThreads(num_threads))));
  internal::ParallelChunks(num_frames, num_threads, 1, [&](int chunk, int begin, int end) {
    FrameRepairStats& s = per_chunk[chunk];
    for (int f = begin; f < end; ++f) {
      float* frame = frames + 3 * std::size_t(n) * std::size_t(f);
      Vertices p = Eigen::Map<const FloatRows>(frame, n, 3).cast<double>();
      const FlipRepairResult fr =
          RepairInvertedTriangles(target.topology, target.positions, normals, &p, max_rings);
      if (fr.inverted_before == 0) continue;
      s.inverted_before += fr.inverted_before;
      s.inverted_after += fr.inverted_after;
      ++s.frames_repaired;
      Eigen::Map<FloatRows>(frame, n, 3) = p.cast<float>();
    }
  });
  FrameRepairStats total;
  for (const FrameRepairStats& s : per_chunk) {
    total.inverted_before += s.inverted_before;
    total.inverted_after += s.inverted_after;
    total.frames_repaired += s.frames_repaired;
  }
  return total;
}

std::string CloneSummaryJson(const CloneJobResult& r) {
  const CloneSummary& s = r.summary;
  nlohmann::json j;
  j["source_vertices"] = s.num_source_vertices;
  j["target_vertices"] = s.num_target_vertices;
  j["landmarks"] = s.num_landmarks;
  j["lip_correspondences"] = s.num_lip_correspondences;
  // Mesh units per centimetre of a face (DetectFaceUnit: 10 = mm).
  j["units"] = {{"source_per_cm", s.source_unit}, {"target_per_cm", s.target_unit}};
  // The landmarks' affine map target = A·source + t
  // (CloneOptions::correspond_in_source_frame), A row-major, whether the
  // correspondence used it ("used") and its leave-one-out change; null when
  // the option is off.
  if (s.frame_fitted) {
    const Mat3& A = s.frame_linear;
    j["correspondence_frame"] = {
        {"used", s.in_source_frame},
        {"linear", {A(0, 0), A(0, 1), A(0, 2), A(1, 0), A(1, 1), A(1, 2), A(2, 0), A(2, 1), A(2, 2)}},
        {"translation", Vec(s.frame_translation)},
        {"leave_one_out_change", std::isfinite(s.frame_change) ? nlohmann::json(s.frame_change)
                                                                : nlohmann::json(nullptr)}};
  } else {
    j["correspondence_frame"] = nullptr;
  }
  j["rbf"] = {{"lambda", Vec(s.lambda)},
              {"gcv", Vec(s.gcv)},
              {"gcv_iterations", {s.gcv_iterations.x(), s.gcv_iterations.y(),
                                  s.gcv_iterations.z()}},
              {"max_landmark_residual", s.max_landmark_residual}};
  j["icp"] = {{"samples", s.icp_samples},
              {"on_target_boundary", s.icp_boundary_samples},
              {"lambda", Vec(s.icp_lambda)}};
  j["dense_refinement"] = {{"iterations", s.dense.iterations},
                           {"rejected", s.dense.rejected},
                           {"mean_distance_before", s.dense.mean_distance_before},
                           {"mean_distance_after", s.dense.mean_distance_after}};
  j["projection"] = {{"forward_ray_hits", s.forward_ray_hits},
                     {"forward_misses", s.forward_misses},
                     {"forward_far_hits", s.forward_far_hits},
                     {"reverse_ray_hits", s.reverse_ray_hits},
                     {"reverse_misses", s.reverse_misses},
                     {"reverse_far_hits", s.reverse_far_hits}};
  j["lips"] = {{"source", s.source_lips},
               {"target", s.target_lips},
               {"flipped_before", s.lip_flipped_before},
               {"flipped_after", s.lip_flipped_after},
               {"flips_fixed", s.lip_flipped_before - s.lip_flipped_after},
               {"propagation_rings", s.lip_propagation_rings},
               {"contact_vertices", s.lip_contact_vertices}};
  j["adjustment"] = {{"outlier_factors", s.adjustment.num_outlier_factors},
                     {"degenerate_boxes", s.adjustment.num_degenerate_boxes},
                     {"degenerate_frames", s.adjustment.num_degenerate_frames},
                     {"mean_scale", Vec(s.adjustment.mean_scale)}};
  // Secondary parts of the target (all but the largest, largest first).
  auto& parts = j["target_parts"] = nlohmann::json::array();
  for (std::size_t k = 0; k < s.parts.size(); ++k) {
    parts.push_back({{"part", k + 1},
                     {"vertices", s.parts[k].vertices},
                     {"motion", PartMotionName(s.parts[k].motion)}});
  }
  j["operator_nonzeros"] = s.nonzeros;
  j["outputs"] = r.num_outputs;
  j["flipped_triangles_in_outputs_max"] = r.flipped_triangles_max;
  j["flip_repair"] = {{"outputs_repaired", r.outputs_repaired},
                      {"inverted_before", r.inverted_before},
                      {"inverted_after", r.inverted_after}};
  j["warnings"] = s.warnings;
  j["seconds"] = {{"validation", s.seconds_validation},
                  {"morph", s.seconds_morph},
                  {"projection", s.seconds_projection},
                  {"lips", s.seconds_lips},
                  {"reverse_projection", s.seconds_reverse},
                  {"adjustment", s.seconds_adjustment},
                  {"assembly", s.seconds_assembly},
                  {"build_total", s.seconds_total},
                  {"apply", r.seconds_apply}};
  return j.dump(2) + "\n";
}

EvaluationReport RunEvaluateJob(const EvaluateJobOptions& o) {
  const Mesh mesh = ReadMesh(o.mesh);
  const int n = mesh.num_vertices();
  std::vector<ExpressionError> errors;
  std::vector<std::string> missing;
  for (const fs::path& ref : ObjFiles(o.reference)) {
    const fs::path res = o.result / ref.filename();
    if (!fs::exists(res)) {
      missing.push_back(ref.filename().string());
      continue;
    }
    errors.push_back(EvaluateExpression(mesh.positions, ReadObjPositions(ref, n),
                                        ReadObjPositions(res, n), o.evaluation,
                                        ref.stem().string()));
  }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 10; ++i) {
      list += (i ? ", " : "") + missing[i];
    }
    throw IoError(o.result.string() + ": no result for " +
                  std::to_string(missing.size()) + " reference file(s): " + list);
  }
  if (errors.empty()) {
    throw IoError(o.reference.string() + ": no reference OBJ files");
  }
  return Summarise(std::move(errors));
}

std::string EvaluationReportJson(const EvaluationReport& r) {
  nlohmann::json j;
  j["mean_eq20_percent"] = r.mean_percent_of_motion;
  j["mean_eq21_percent"] = Vec(r.mean_percent_of_face);
  auto& list = j["expressions"] = nlohmann::json::array();
  for (const ExpressionError& e : r.expressions) {
    list.push_back({{"name", e.name},
                    {"eq20_percent", e.percent_of_motion},
                    {"eq21_percent", Vec(e.percent_of_face)},
                    {"moving_vertices", e.num_moving},
                    {"max_reference_motion", e.max_reference_motion},
                    {"max_position_error", e.max_position_error},
                    {"rms_position_error", e.rms_position_error}});
  }
  return j.dump(2) + "\n";
}

}  // namespace exclone::clone
