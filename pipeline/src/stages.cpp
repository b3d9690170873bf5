// The solve / operator / clone stages shared by run, batch and demo.
#include "exclone/pipeline/stages.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <nlohmann/json.hpp>

#include "exclone/clone/clone_job.h"
#include "exclone/clone/evaluate.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/clone/landmarks.h"
#include "exclone/clone/lip_contact_line.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"
#include "exclone/pipeline/face_binding.h"
#include "exclone/interchange/gltf_export.h"
#include "clock.h"

namespace exclone::pipeline {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

using internal::Clock;
using internal::Since;

// Bumped whenever the operator's file format or build changes meaning, so
// stale cache entries are never reused.
// v2: operators with the target-parts section and the skin-only
// correspondence of several-part targets (session 10).
constexpr const char* kOperatorFormat = "exclone-operator-cache-v2";

void WriteText(const fs::path& path, const std::string& text) {
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; },
                      /*binary=*/false);
}

json ParseOrThrow(const std::string& text, const fs::path& where) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw IoError(where.string() + ": malformed JSON: " + e.what());
  }
}

// Same head generator settings: the recording was performed on this source.
bool SameHead(const synth::HeadOptions& a, const synth::HeadOptions& b) {
  return a.style == b.style && a.tessellation == b.tessellation &&
         a.resolution == b.resolution &&
         (a.tessellation == synth::Tessellation::kRegular || a.seed == b.seed);
}

// Vertices count as moving (eq. 20) when their reference motion exceeds this
// fraction of the frame's largest: at the 1 %, vertices moving a few
// hundredths of a millimetre dominate the mean with relative errors in the
// thousands of percent, whatever the cloning does.
constexpr double kMovingFraction = 0.1;

// Mean eq. 20 error (%) of `result` against neutral + Σ w_k·delta_k over the
// frames whose reference motion is at least 10 % of the take's largest: in
// near-neutral frames the relative error divides by almost nothing.
double MeanReferenceError(const Vertices& neutral,
                          const BlendshapeSet& expressions,
                          const std::vector<std::vector<double>>& weights,
                          const Animation& result) {
  if (weights.empty() || static_cast<int>(weights.size()) != result.num_frames()) {
    return -1;
  }
  // One pass, one reference frame at a time (a take onto a 100k-vertex
  // target held every reference frame: 750 MB for 300 frames); the frames
  // moving less than 10 % of the largest are dropped afterwards.
  std::vector<double> motion(weights.size(), 0.0);
  std::vector<clone::ExpressionError> all(weights.size());
  double largest = 0;
  clone::EvaluationOptions eo;
  eo.moving_fraction = kMovingFraction;
  for (std::size_t f = 0; f < weights.size(); ++f) {
    const Vertices ref = expressions.Combine(neutral, weights[f]);
    motion[f] = (ref - neutral).rowwise().norm().maxCoeff();
    largest = std::max(largest, motion[f]);
    if (motion[f] > 0) {
      all[f] = clone::EvaluateExpression(neutral, ref, result.Frame(static_cast<int>(f)), eo,
                                         "frame " + std::to_string(f));
    }
  }
  if (!(largest > 0)) return -1;
  std::vector<clone::ExpressionError> errors;
  for (std::size_t f = 0; f < weights.size(); ++f) {
    if (motion[f] >= 0.1 * largest) errors.push_back(std::move(all[f]));
  }
  if (errors.empty()) return -1;
  return clone::Summarise(std::move(errors)).mean_percent_of_motion;
}

std::string CloneOptionsKey(const clone::CloneOptions& o) {
  json j;
  j["morph"] = {o.morph.estimate_lambda, o.morph.lambda, o.morph.gcv_tolerance,
                o.morph.gcv_max_iterations, o.morph.affine, o.morph.shape,
                o.lambda_along_source_axes};
  j["frame"] = {o.correspond_in_source_frame, o.source_frame_max_change};
  const auto& p = o.projection;
  j["projection"] = {p.axis_through_centroid,
                     {p.axis_point.x(), p.axis_point.y(), p.axis_point.z()},
                     {p.axis_direction.x(), p.axis_direction.y(),
                      p.axis_direction.z()},
                     p.barycentric_tolerance, p.max_hit_distance_ratio,
                     p.max_hit_distance_floor};
  const auto& a = o.adjustment;
  j["adjustment"] = {a.adjust_direction, a.adjust_magnitude,
                     a.normal_smoothing_passes, a.bounding_box_rings,
                     a.outlier_sigmas, a.scale_smoothing_passes};
  j["estimator"] = static_cast<int>(o.estimator);
  j["jacobian_smoothing"] = o.jacobian_smoothing_passes;
  j["lips"] = {o.lips.duplicate_tolerance, o.lips.lip_region_radius,
               o.lips.max_propagation_rings};
  j["flags"] = {o.project_source, static_cast<int>(o.reverse),
                o.use_lip_contact_line, o.lip_points_in_morph,
                o.lip_point_stride, o.icp_iterations, o.icp_samples,
                o.lip_corner_right, o.lip_corner_left};
  // The interpolation changes the operator (its default changed from
  // linear to gradient-corrected: a cached linear operator must not serve).
  j["interpolation"] = {static_cast<int>(o.interpolation),
                        o.gradient.min_eigenvalue_ratio,
                        o.gradient.boundary_vertices};
  j["icp"] = {o.icp_point_to_plane, o.icp_lambda_start, o.icp_lambda_end,
              o.icp_reject_boundary, o.icp_lambda};
  // The lips' up (which lip is which, the contact's push).
  j["up"] = {{o.source_up.x(), o.source_up.y(), o.source_up.z()},
             {o.target_up.x(), o.target_up.y(), o.target_up.z()},
             o.target_up_from_landmarks};
  j["boundary"] = {o.boundary_loop_points, o.boundary.spacing,
                   o.boundary.max_centroid_distance};
  j["contact"] = {o.lip_contact, o.contact.samples, o.contact.falloff,
                  o.contact.passes};
  const auto& d = o.dense;
  j["dense"] = {d.iterations, d.stiffness_start, d.stiffness_end,
                d.max_distance, d.max_normal_angle_degrees, d.point_to_plane};
  json parts = json::array();
  for (const auto& [part, rule] : o.part_motion_overrides) {
    parts.push_back({part, static_cast<int>(rule)});
  }
  j["parts"] = {static_cast<int>(o.part_motion), parts, o.correspond_on_skin_only};
  // num_threads (here and in dense) is left out: the operator does not
  // depend on it.
  return j.dump();
}

OperatorFigures FiguresFromSummary(const json& s) {
  OperatorFigures f;
  f.num_landmarks = s.value("landmarks", 0);
  f.num_lip_correspondences = s.value("lip_correspondences", 0);
  if (s.contains("projection")) {
    f.forward_misses = s["projection"].value("forward_misses", 0);
    f.reverse_misses = s["projection"].value("reverse_misses", 0);
  }
  return f;
}

}  // namespace

bool PipelineOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string w;
  if (!binding.Check(&w)) return fail("binding: " + w);
  if (!solve.Check(&w)) return fail("solve: " + w);
  if (!clone.Check(&w)) return fail("clone: " + w);
  if (target_flip_repair_rings < 0) return fail("target_flip_repair_rings must be >= 0");
  if (sheet_frames < 1) return fail("contact sheet frames must be >= 1");
  if (sheet_columns < 1) return fail("contact sheet columns must be >= 1");
  if (tile_width < 32 || view_height < 32) {
    return fail("contact sheet tiles must be at least 32 pixels");
  }
  return true;
}

SolvedRecording SolveRecording(const RecordingInput& recording,
                               const FaceInput& source,
                               const PipelineOptions& options,
                               const fs::path& dir,
                               const ProgressCallback& progress) {
  SolvedRecording out;
  fs::create_directories(dir);
  const auto t0 = Clock::now();
  solve::MarkerMap map;
  const bool own_head = source.head && recording.head_options &&
                        source.head_options &&
                        SameHead(*recording.head_options, *source.head_options);
  if (recording.map || (recording.builtin_map && own_head)) {
    map = recording.map ? *recording.map : *recording.builtin_map;
    map.CheckAgainstMesh(source.mesh.topology, source.mesh.positions,
                         recording.map ? recording.map_path.string()
                                       : recording.spec);
    // A map without source_from_capture (the synthetic recorder's) is
    // completed by solve::SolveTake, which fits it on its neutral frame and
    // says so in the solution's warnings.
  } else {
    // On the whole mesh and within the face region the landmark search
    // finds (a bust binds on its face), the closer fit kept.
    FaceBindingOptions fo;
    fo.binding = options.binding;
    fo.face_region = options.bind_to_face_region;
    const FaceBindingResult fb = BindToFace(recording.sequence, source.mesh, fo);
    const solve::BindingResult& b = fb.binding;
    map = b.map;
    out.bound = true;
    json j;
    j["neutral_frame"] = b.neutral_frame;
    j["rigid_markers"] = b.rigid.size();
    j["scale"] = b.scale;
    j["mesh_unit"] = b.mesh_unit;
    j["marker_unit"] = b.marker_unit;
    j["relative_size"] = b.relative_size;
    j["mean_distance_mm"] = b.mean_distance_mm;
    j["max_distance_mm"] = b.max_distance_mm;
    j["icp_rms_mm"] = b.icp_rms_mm;
    j["num_far"] = b.num_far;
    j["warnings"] = b.warnings;
    j["face_region"] = fb.report;
    for (const auto& m : b.markers) {
      j["markers"].push_back({{"label", m.label},
                              {"role", solve::ToString(m.role)},
                              {"distance_mm", m.distance_mm},
                              {"never_visible", m.never_visible}});
    }
    WriteText(dir / "binding.json", j.dump(1) + "\n");
    out.warnings.insert(out.warnings.end(), b.warnings.begin(),
                        b.warnings.end());
  }
  solve::WriteMarkerMap(dir / "marker_map.json", map);
  out.bind_seconds = Since(t0);

  const auto t1 = Clock::now();
  solve::SolveTakeOptions so = options.solve;
  so.progress = progress;
  solve::TakeSolution sol =
      solve::SolveTake(recording.sequence, source.mesh, map, so);
  out.solve_seconds = Since(t1);
  sol.animation.frame_rate = recording.sequence.frame_rate;
  WritePc2(dir / "animation.pc2", sol.animation);
  solve::WritePoseTrackCsv(dir / "head_pose.csv", sol.head);
  solve::WritePoseTrackJson(dir / "head_pose.json", sol.head);

  double sum2 = 0;
  int n = 0;
  for (const auto& f : sol.frames) {
    if (!f.solved) continue;
    sum2 += f.rms_residual_mm * f.rms_residual_mm;
    ++n;
  }
  out.rms_residual_mm = n ? std::sqrt(sum2 / n) : 0.0;
  out.num_markers = static_cast<int>(sol.labels.size());
  if (own_head) {
    out.reference_error_percent =
        MeanReferenceError(source.mesh.positions, source.head->expressions,
                           recording.weights, sol.animation);
  }
  out.warnings.insert(out.warnings.end(), sol.warnings.begin(),
                      sol.warnings.end());
  json summary = ParseOrThrow(solve::TakeSummaryJson(sol), dir / "summary.json");
  // Timings vary from run to run; they belong in the reports.
  summary.erase("setup_seconds");
  summary.erase("solve_seconds");
  summary.erase("frames_per_second");
  summary["recording"] = recording.name;
  summary["bound_automatically"] = out.bound;
  summary["rms_residual_mm"] = out.rms_residual_mm;
  summary["reference_error_percent"] =
      out.reference_error_percent >= 0 ? json(out.reference_error_percent)
                                       : json(nullptr);
  out.animation = std::move(sol.animation);
  WriteSummary(dir, summary.dump(1) + "\n");
  return out;
}

std::optional<SolvedRecording> LoadSolvedRecording(const fs::path& dir,
                                                   const FaceInput& source,
                                                   double frame_rate) {
  std::error_code ec;
  if (!fs::exists(dir / "summary.json", ec)) return std::nullopt;
  const json s = ParseOrThrow(ReadFileToString(dir / "summary.json"),
                              dir / "summary.json");
  SolvedRecording out;
  out.loaded = true;
  out.animation = ReadPc2(dir / "animation.pc2", frame_rate);
  if (out.animation.num_vertices() != source.mesh.num_vertices()) {
    throw IoError((dir / "animation.pc2").string() + ": " +
                  std::to_string(out.animation.num_vertices()) +
                  " vertices, the source has " +
                  std::to_string(source.mesh.num_vertices()) +
                  " (delete the folder to solve again)");
  }
  out.bound = s.value("bound_automatically", false);
  out.rms_residual_mm = s.value("rms_residual_mm", 0.0);
  out.num_markers = s.value("num_markers", 0);
  if (s.contains("reference_error_percent") &&
      s["reference_error_percent"].is_number()) {
    out.reference_error_percent = s["reference_error_percent"].get<double>();
  }
  return out;
}

std::string OperatorKey(const FaceInput& source, const FaceInput& target,
                        const clone::CloneOptions& options) {
  ContentHash h;
  h.Add(std::string(kOperatorFormat));
  h.Add(source.mesh);
  h.Add(target.mesh);
  const bool given = !source.landmarks.empty() && !target.landmarks.empty();
  h.Add(std::string(given ? "landmark files" : "automatic landmarks"));
  if (given) {
    h.AddFile(source.landmarks);
    h.AddFile(target.landmarks);
  }
  h.Add(CloneOptionsKey(options));
  return h.Hex();
}

OperatorEntry BuildOrLoadOperator(const FaceInput& source,
                                  const FaceInput& target,
                                  const clone::CloneOptions& base_options,
                                  const fs::path& cache_dir) {
  OperatorEntry e;
  e.key = OperatorKey(source, target, base_options);
  const fs::path entry = cache_dir.empty() ? fs::path() : cache_dir / e.key;
  std::error_code ec;
  if (!entry.empty() && fs::exists(entry / "entry.json", ec)) {
    const auto t0 = Clock::now();
    const json info = ParseOrThrow(ReadFileToString(entry / "entry.json"),
                                   entry / "entry.json");
    e.op = clone::CloneOperator::Load(entry / "operator.bin");
    e.summary_json = ReadFileToString(entry / "clone_summary.json");
    if (info.value("automatic_landmarks", false)) {
      e.source_landmarks_json = ReadFileToString(entry / "source_landmarks.json");
      e.target_landmarks_json = ReadFileToString(entry / "target_landmarks.json");
    }
    e.figures = FiguresFromSummary(
        ParseOrThrow(e.summary_json, entry / "clone_summary.json"));
    e.figures.landmark_report = info.value("landmark_report", "");
    e.build_seconds = info.value("build_seconds", 0.0);
    e.from_cache = true;
    e.load_seconds = Since(t0);
    return e;
  }

  const auto t0 = Clock::now();
  if (source.landmarks.empty() != target.landmarks.empty()) {
    throw InvalidInputError(
        "give landmarks for both the source and the target, or for neither "
        "(then both are searched automatically)");
  }
  clone::LandmarkSet sl, tl;
  clone::CloneOptions options = base_options;
  if (source.landmarks.empty()) {
    const clone::AutomaticCorrespondences c =
        clone::FindCorrespondences(source.mesh, target.mesh);
    sl = c.source;
    tl = c.target;
    // Meshes the search turned on its own (a Z-up export), as exclone
    // clone treats them: their lips' up, the projection axis.
    clone::SetMeshAxes(c.source_search.auto_up, c.source_search.auto_forward,
                       c.target_search.auto_up, c.target_search.auto_forward, &options);
    e.source_landmarks_json = clone::LandmarkSearchJson(c.source_search);
    e.target_landmarks_json = clone::LandmarkSearchJson(c.target_search);
    e.figures.landmark_report = c.BriefReport();
  } else {
    sl = clone::ReadLandmarks(source.landmarks, source.mesh);
    tl = clone::ReadLandmarks(target.landmarks, target.mesh);
  }
  clone::CloneJobResult jr;
  std::string fallback;
  try {
    e.op = clone::CloneOperator::Build(source.mesh, sl, target.mesh, tl,
                                       options, &jr.summary);
  } catch (const Error& error) {
    // The closest-point refinement can place two extra centres on one
    // target point on coarse meshes (a singular RBF system): fall back to
    // the paper's landmark morph, deterministically, and say so.
    if (options.icp_iterations == 0) throw;
    fallback = error.what();
    clone::CloneOptions plain = options;
    plain.icp_iterations = 0;
    jr = clone::CloneJobResult();
    e.op = clone::CloneOperator::Build(source.mesh, sl, target.mesh, tl, plain,
                                       &jr.summary);
    LogWarning(target.name, ": refinement disabled: ", fallback);
  }
  e.build_seconds = Since(t0);
  json s = ParseOrThrow(clone::CloneSummaryJson(jr), "clone summary");
  s["refinement_disabled"] = fallback.empty() ? json(nullptr) : json(fallback);
  for (const char* k : {"seconds", "outputs", "flipped_triangles_in_outputs_max"}) {
    s.erase(k);
  }
  e.summary_json = s.dump(1) + "\n";
  e.figures = FiguresFromSummary(s);
  const std::string report = e.figures.landmark_report;

  if (!entry.empty()) {
    // Two workers (or two shards) may build the same entry at once: every
    // file is written atomically with identical bytes, and entry.json, which
    // makes the entry visible, comes last.
    e.op.Save(entry / "operator.bin");
    WriteText(entry / "clone_summary.json", e.summary_json);
    if (source.landmarks.empty()) {
      WriteText(entry / "source_landmarks.json", e.source_landmarks_json);
      WriteText(entry / "target_landmarks.json", e.target_landmarks_json);
    }
    json info;
    info["key"] = e.key;
    info["source"] = source.spec;
    info["target"] = target.spec;
    info["automatic_landmarks"] = source.landmarks.empty();
    info["landmark_report"] = report;
    info["build_seconds"] = e.build_seconds;
    WriteText(entry / "entry.json", info.dump(1) + "\n");
  }
  return e;
}

TargetResult CloneToTarget(const OperatorEntry& op, const FaceInput& target,
                           const SolvedRecording& solved,
                           const RecordingInput& recording,
                           const PipelineOptions& options,
                           const fs::path& dir) {
  TargetResult r;
  r.name = target.name;
  r.num_vertices = target.mesh.num_vertices();
  fs::create_directories(dir);
  const auto t0 = Clock::now();
  // The clone's threads (a batch of several jobs at once runs each with
  // one); the frames do not depend on it.
  r.animation = op.op.ApplyAnimation(solved.animation, options.clone.num_threads);
  r.animation.frame_rate = solved.animation.frame_rate;
  if (options.target_flip_repair_rings > 0 && target.mesh.topology.num_faces() > 0) {
    const clone::FrameRepairStats s = clone::RepairFrames(
        target.mesh, options.target_flip_repair_rings, r.animation.frames.data(),
        r.animation.num_frames(), options.clone.num_threads);
    r.inverted_before = s.inverted_before;
    r.inverted_after = s.inverted_after;
  }
  r.apply_seconds = Since(t0);
  r.num_frames = r.animation.num_frames();

  const auto t1 = Clock::now();
  WritePc2(dir / "animation.pc2", r.animation);
  if (!op.source_landmarks_json.empty()) {
    WriteText(dir / "source_landmarks.json", op.source_landmarks_json);
    WriteText(dir / "target_landmarks.json", op.target_landmarks_json);
  }
  if (options.write_glb && interchange::HaveGltfExport()) {
    interchange::GlbContent c;
    c.neutral = target.mesh;
    c.name = target.name;
    // Lent to the export and taken back (a copy doubled the take in memory).
    c.dense = std::move(r.animation);
    try {
      interchange::WriteGlb(dir / "target.glb", c);
    } catch (...) {
      r.animation = std::move(c.dense);
      throw;
    }
    r.animation = std::move(c.dense);
    r.glb_written = true;
  }
  r.write_seconds = Since(t1);

  for (int f = 0; f < r.num_frames; ++f) {
    r.flipped_triangles_max = std::max(
        r.flipped_triangles_max,
        clone::CountFlippedTriangles(target.mesh.topology, target.mesh.positions,
                                     r.animation.Frame(f)));
  }
  if (target.head && !recording.weights.empty()) {
    r.reference_error_percent =
        MeanReferenceError(target.mesh.positions, target.head->expressions,
                           recording.weights, r.animation);
  }
  return r;
}

std::string TargetSummaryJson(const OperatorEntry& op, const TargetResult& r) {
  json j;
  j["target"] = r.name;
  j["operator_key"] = op.key;
  j["vertices"] = r.num_vertices;
  j["frames"] = r.num_frames;
  j["glb"] = r.glb_written;
  j["flipped_triangles_max"] = r.flipped_triangles_max;
  j["flip_repair"] = {{"inverted_before", r.inverted_before},
                      {"inverted_after", r.inverted_after}};
  j["reference_error_percent"] = r.reference_error_percent >= 0
                                     ? json(r.reference_error_percent)
                                     : json(nullptr);
  j["landmark_report"] = op.figures.landmark_report;
  j["clone"] = ParseOrThrow(op.summary_json, "clone summary");
  return j.dump(1) + "\n";
}

void WriteSummary(const fs::path& dir, const std::string& json_text) {
  WriteText(dir / "summary.json", json_text);
}

std::vector<int> ChooseSheetFrames(const Animation& animation,
                                   const Vertices& neutral, int count) {
  const int n = animation.num_frames();
  std::vector<int> frames;
  if (n <= 0 || count <= 0) return frames;
  if (n <= count) {
    for (int f = 0; f < n; ++f) frames.push_back(f);
    return frames;
  }
  std::vector<double> motion(n);
  for (int f = 0; f < n; ++f) {
    motion[f] = (animation.Frame(f) - neutral).rowwise().norm().mean();
  }
  for (int k = 0; k < count; ++k) {
    const int a = static_cast<int>(static_cast<long long>(k) * n / count);
    const int b = static_cast<int>(static_cast<long long>(k + 1) * n / count);
    int best = a;
    for (int f = a; f < b; ++f) {
      if (motion[f] > motion[best]) best = f;
    }
    frames.push_back(best);
  }
  return frames;
}

}  // namespace exclone::pipeline
