// Whole-take solve (see take.h): match labels → stabilise → neutral →
// build the solver → choose λ by GCV → fit every frame → report.
#include "exclone/solve/take.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/transform.h"
#include "exclone/solve/binding.h"
#include "exclone/core/flip_repair.h"
#include "recording_units.h"

namespace exclone::solve {

bool SolveTakeOptions::Check(std::string* why) const {
  if (!fit.Check(why) || !stabilisation.Check(why) || !smoothing.Check(why)) {
    return false;
  }
  if (blendshapes && !blendshape_fit.Check(why)) return false;
  if (gcv_frames < 1 || !(max_displacement_mm > 0) || flip_repair_rings < 0) {
    if (why) {
      *why = "gcv_frames must be >= 1, max_displacement_mm > 0 and "
             "flip_repair_rings >= 0";
    }
    return false;
  }
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

// Valid samples holding NaN/inf become invalid (counted), so nothing
// downstream sees a non-finite "valid" position.
// A copy in mm (× mm_per_unit) with non-finite valid samples dropped.
MarkerSequence Sanitised(const MarkerSequence& in, double mm_per_unit,
                         int* dropped) {
  MarkerSequence s = in;
  internal::ScaleToMm(&s, mm_per_unit);
  *dropped = 0;
  for (int f = 0; f < s.num_frames(); ++f) {
    for (int i = 0; i < s.num_markers(); ++i) {
      if (s.valid(f, i) && !s.Position(f, MarkerId(i)).allFinite()) {
        s.SetInvalid(f, MarkerId(i));
        ++*dropped;
      }
    }
  }
  return s;
}

struct Matched {
  std::vector<MarkerId> driving;  // recording ids, solver order
  std::vector<int> driving_entry;  // map entries
  std::vector<MarkerId> rigid;
};

Matched MatchLabels(const MarkerSequence& s, const MarkerMap& map,
                    TakeSolution* out) {
  Matched m;
  for (std::size_t e = 0; e < map.markers.size(); ++e) {
    const MarkerMapEntry& entry = map.markers[e];
    if (entry.role == MarkerRole::kIgnore) continue;
    const auto id = s.FindMarker(entry.label);
    if (!id) {
      out->missing_labels.push_back(entry.label);
      continue;
    }
    if (s.ValidCount(*id) == 0) {
      out->never_visible.push_back(entry.label);
      continue;
    }
    if (entry.role == MarkerRole::kRigid) {
      m.rigid.push_back(*id);
    } else if (entry.weight > 0) {
      m.driving.push_back(*id);
      m.driving_entry.push_back(static_cast<int>(e));
    }
  }
  for (const std::string& l : s.labels) {
    if (map.Find(l) < 0) out->unmapped_labels.push_back(l);
  }
  if (m.driving.empty()) {
    std::ostringstream os;
    os << "the recording's labels do not match the marker map: none of the "
          "map's face markers is recorded";
    if (!out->missing_labels.empty()) {
      os << " (map labels missing from the recording, e.g. '"
         << out->missing_labels.front() << "'";
      if (!s.labels.empty()) os << "; recording has e.g. '" << s.labels.front() << "'";
      os << ")";
    }
    throw InvalidInputError(os.str());
  }
  return m;
}

// Inversions of `positions` relative to `reference` (same topology).
TriangleFlips CountFlips(const MeshTopology& topo, const Vertices& reference,
                         const Vertices& neutral_normals, const Vertices& positions) {
  TriangleFlips flips;
  flips.flipped = static_cast<int>(
      InvertedTriangles(topo, reference, neutral_normals, positions,
                                  &flips.turned)
          .size());
  return flips;
}

// The neutral frame a map implies when it does not name one: the solve
// takes marker motion relative to the neutral as motion relative to the
// source's neutral shape, so the neutral is the frame whose face markers
// best match their bound sites under a similarity (scale, pose). Density
// or centrality of the take (FindNeutralFrame) cannot tell a rest pose
// from the frames easing out of it; the bound shape can. Among frames with
// the most driving markers visible; -1 if fewer than 4 are.
int NeutralFrameByBinding(const MarkerSequence& s, const Mesh& source,
                          const MarkerMap& map, const Matched& matched) {
  const int m = static_cast<int>(matched.driving.size());
  Vertices bound(m, 3);
  for (int j = 0; j < m; ++j) {
    bound.row(j) = map.markers[matched.driving_entry[j]]
                       .binding.Position(source.topology, source.positions)
                       .transpose();
  }
  int most = 0;
  std::vector<int> count(s.num_frames(), 0);
  for (int f = 0; f < s.num_frames(); ++f) {
    for (MarkerId id : matched.driving) count[f] += s.IsValid(f, id);
    most = std::max(most, count[f]);
  }
  if (most < 4) return -1;
  int best = -1;
  double best_rms = std::numeric_limits<double>::infinity();
  for (int f = 0; f < s.num_frames(); ++f) {
    if (count[f] < most) continue;
    Vertices from = Vertices::Zero(m, 3);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(m);
    for (int j = 0; j < m; ++j) {
      if (!s.IsValid(f, matched.driving[j])) continue;
      from.row(j) = s.Position(f, matched.driving[j]).transpose();
      w[j] = 1.0;
    }
    try {
      const Sim3 fit = FitSimilarity(from, bound, w);
      double r2 = 0;
      for (int j = 0; j < m; ++j) {
        if (w[j] == 0) continue;
        const Vec3 p = from.row(j).transpose();
        r2 += (fit.Apply(p) - bound.row(j).transpose()).squaredNorm();
      }
      if (r2 < best_rms) {
        best_rms = r2;
        best = f;
      }
    } catch (const InvalidInputError&) {
      // Degenerate (collinear) markers in this frame: not a candidate.
    }
  }
  return best;
}

}  // namespace

TriangleFlips CountFlippedTriangles(const Mesh& neutral, const Vertices& positions) {
  if (positions.rows() != neutral.positions.rows()) {
    throw InvalidInputError("CountFlippedTriangles: " + std::to_string(positions.rows()) +
                            " positions for a mesh of " +
                            std::to_string(neutral.positions.rows()) + " vertices");
  }
  return CountFlips(neutral.topology, neutral.positions,
                    TriangleNormals(neutral.topology, neutral.positions), positions);
}

TakeSolution SolveTake(const MarkerSequence& input, const Mesh& source,
                       const MarkerMap& map, const SolveTakeOptions& options) {
  const auto t0 = Clock::now();
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("solve options: " + why);
  map.CheckAgainstMesh(source.topology, source.positions);
  if (input.num_frames() == 0) throw InvalidInputError("solve: empty recording");
  TakeSolution out;
  const MarkerSequence s =
      Sanitised(input, map.capture_mm_per_unit, &out.num_non_finite_samples);
  if (!s.Check(&why)) throw InvalidInputError("solve: recording: " + why);
  if (map.capture_mm_per_unit != 1.0) {
    std::ostringstream os;
    os << "the map says the recording's numbers are in units of "
       << map.capture_mm_per_unit << " mm: read as such";
    out.warnings.push_back(os.str());
  }
  if (out.num_non_finite_samples > 0) {
    out.warnings.push_back(std::to_string(out.num_non_finite_samples) +
                           " samples marked valid held NaN/inf and were dropped");
  }
  const Matched matched = MatchLabels(s, map, &out);
  for (const std::string& l : out.missing_labels) {
    out.warnings.push_back("map marker '" + l + "' is not in the recording");
  }
  for (const std::string& l : out.never_visible) {
    out.warnings.push_back("marker '" + l + "' is never visible");
  }
  const int nf = s.num_frames();
  const int m = static_cast<int>(matched.driving.size());
  for (MarkerId id : matched.driving) out.labels.push_back(s.labels[id.value()]);

  // Neutral frame and head poses.
  if (options.neutral_frame >= 0) {
    out.neutral_frame = options.neutral_frame;
  } else if (map.neutral_frame && *map.neutral_frame < nf) {
    out.neutral_frame = *map.neutral_frame;
  } else {
    out.neutral_frame = NeutralFrameByBinding(s, source, map, matched);
    if (out.neutral_frame < 0) out.neutral_frame = FindNeutralFrame(s, matched.rigid);
  }
  if (out.neutral_frame < 0 || out.neutral_frame >= nf) {
    throw InvalidInputError("solve: neutral frame " +
                            std::to_string(out.neutral_frame) +
                            " outside the recording");
  }
  int rigid_at_neutral = 0;
  for (MarkerId r : matched.rigid) rigid_at_neutral += s.IsValid(out.neutral_frame, r);
  if (rigid_at_neutral >= 3) {
    out.head = EstimateHeadPoses(s, matched.rigid, out.neutral_frame,
                                 options.stabilisation);
  } else {
    out.warnings.push_back(
        "fewer than 3 rigid markers in the neutral frame: no head "
        "stabilisation (face motion taken in the capture frame)");
    out.head.poses.assign(nf, HeadPose{});
    for (HeadPose& p : out.head.poses) p.valid = true;
  }

  // Face markers in the head frame; neutral positions (missing ones from
  // the nearest frame where they are seen).
  std::vector<Vertices> in_head(nf);
  for (int f = 0; f < nf; ++f) {
    const Rigid3 head_from_capture = out.head.poses[f].capture_from_head.Inverse();
    in_head[f] = Vertices::Constant(m, 3, std::numeric_limits<double>::quiet_NaN());
    for (int j = 0; j < m; ++j) {
      if (s.IsValid(f, matched.driving[j])) {
        in_head[f].row(j) =
            head_from_capture.Apply(s.Position(f, matched.driving[j])).transpose();
      }
    }
  }
  if (options.smooth_trajectories) {
    // Before the neutral positions are taken: their noise would otherwise
    // offset every frame of the take.
    Eigen::MatrixXd track(nf, 3);
    for (int j = 0; j < m; ++j) {
      for (int f = 0; f < nf; ++f) track.row(f) = in_head[f].row(j);
      const SmoothedTrajectory st = SmoothTrajectory(track, options.smoothing);
      for (int f = 0; f < nf; ++f) in_head[f].row(j) = st.values.row(f);
      out.smoothing_lambda.push_back(st.lambda);
    }
  }
  Vertices neutral(m, 3);
  for (int j = 0; j < m; ++j) {
    bool found = false;
    for (int d = 0; d < nf && !found; ++d) {
      for (int f : {out.neutral_frame - d, out.neutral_frame + d}) {
        if (f >= 0 && f < nf && in_head[f].row(j).allFinite()) {
          neutral.row(j) = in_head[f].row(j);
          found = true;
          break;
        }
      }
    }
  }
  // Driving sites and the head → mesh linear map.
  std::vector<SurfacePoint> sites;
  Eigen::VectorXd weights(m);
  for (int j = 0; j < m; ++j) {
    const MarkerMapEntry& e = map.markers[matched.driving_entry[j]];
    sites.push_back(e.binding.AsSurfacePoint(source.topology));
    weights[j] = e.weight;
  }
  Mat3 source_from_head = Mat3::Identity();
  if (map.source_from_capture) {
    source_from_head = map.source_from_capture->scale *
                       map.source_from_capture->rotation.toRotationMatrix();
  } else {
    // Without it, mm in capture axes would be read as mesh units in mesh
    // axes (a cm mesh would move 10× too far, in the wrong directions). The
    // bound sites and the neutral markers are correspondences: fit it.
    Vertices bound(m, 3);
    for (int j = 0; j < m; ++j) {
      bound.row(j) = Evaluate(source.topology, source.positions, sites[j]).transpose();
    }
    Eigen::VectorXd w = Eigen::VectorXd::Zero(m);
    Vertices from = neutral;
    for (int j = 0; j < m; ++j) {
      if (neutral.row(j).allFinite()) w[j] = 1.0;
      else from.row(j).setZero();
    }
    try {
      const Sim3 fitted = FitSimilarity(from, bound, w);
      source_from_head = fitted.scale * fitted.rotation.toRotationMatrix();
      double r2 = 0;
      for (int j = 0; j < m; ++j) {
        if (w[j] == 0) continue;
        const Vec3 p = from.row(j).transpose();
        r2 += (fitted.Apply(p) - bound.row(j).transpose()).squaredNorm();
      }
      std::ostringstream os;
      os << "the map has no source_from_capture: fitted from the neutral "
            "markers and their bindings (scale "
         << fitted.scale << " mesh units per mm, RMS "
         << std::sqrt(r2 / std::max(1.0, w.sum())) << " mesh units)";
      out.warnings.push_back(os.str());
    } catch (const InvalidInputError&) {
      out.warnings.push_back(
          "the map has no source_from_capture and the neutral markers do not "
          "fix one: marker motion is used as is (capture axes and mm taken "
          "as mesh axes and units)");
    }
  }
  MarkerFitSolver solver(source, sites, weights, source_from_head, options.fit);
  out.kernel_radius = solver.kernel_radius();
  std::unique_ptr<BlendshapeFitSolver> layer;
  if (options.blendshapes) {
    layer = std::make_unique<BlendshapeFitSolver>(
        source, *options.blendshapes, sites, weights, source_from_head,
        options.blendshape_fit);
    out.shape_names = layer->shape_names();
    out.unobserved_shapes = layer->unobserved_shapes();
    for (const std::string& w : layer->warnings()) out.warnings.push_back(w);
  }

  std::vector<Vertices> displacement(nf);
  std::vector<double> motion(nf, 0.0);
  for (int f = 0; f < nf; ++f) {
    displacement[f] = in_head[f] - neutral;
    for (int j = 0; j < m; ++j) {
      if (displacement[f].row(j).allFinite() &&
          displacement[f].row(j).norm() > options.max_displacement_mm) {
        displacement[f].row(j).setConstant(std::numeric_limits<double>::quiet_NaN());
        ++out.num_implausible_samples;
      }
    }
    double sum = 0;
    int n = 0;
    for (int j = 0; j < m; ++j) {
      if (!displacement[f].row(j).allFinite()) continue;
      const double d = displacement[f].row(j).norm();
      out.max_marker_motion_mm = std::max(out.max_marker_motion_mm, d);
      sum += d * d;
      ++n;
    }
    motion[f] = n ? std::sqrt(sum / n) : 0.0;
  }
  const double linear_gain = source_from_head.norm() / std::sqrt(3.0);
  out.max_marker_motion = out.max_marker_motion_mm * linear_gain;

  // Blendshape layer: the weights of every frame first (in order, for the
  // temporal term), so GCV sees what the thin shell will fit, the residuals.
  std::vector<BlendshapeFrameFit> layer_fits;
  std::vector<Vertices> field_input;  // what the thin shell fits per frame
  if (layer) {
    std::vector<bool> seen(m);
    layer_fits.resize(nf);
    field_input.resize(nf);
    for (int f = 0; f < nf; ++f) {
      for (int j = 0; j < m; ++j) seen[j] = displacement[f].row(j).allFinite();
      layer_fits[f] = layer->SolveFrame(displacement[f], seen);
      field_input[f] = layer_fits[f].residual_in_head;
    }
  }
  const std::vector<Vertices>& fitted = layer ? field_input : displacement;

  // GCV on the neutral-to-peak frames: the frames of largest motion (with
  // every marker visible), which carry the information about λ.
  out.regularization = options.fit.regularization;
  if (options.gcv) {
    std::vector<int> order(nf);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return motion[a] > motion[b]; });
    std::vector<Vertices> sample;
    for (int f : order) {
      if (static_cast<int>(sample.size()) >= options.gcv_frames) break;
      if (fitted[f].allFinite() && motion[f] > 0) sample.push_back(fitted[f]);
    }
    if (!sample.empty()) {
      out.regularization = solver.EstimateRegularizationGcv(sample);
      solver.SetRegularization(out.regularization);
    } else {
      out.warnings.push_back("GCV: no frame with every marker visible; λ = " +
                             std::to_string(out.regularization));
    }
  }
  out.setup_seconds = Seconds(t0);

  // Per-frame fit.
  const auto t1 = Clock::now();
  const int nv = source.num_vertices();
  out.animation.frame_rate = s.frame_rate > 0 ? s.frame_rate : 30.0;
  out.animation.start_frame = static_cast<double>(s.first_frame);
  out.animation.frames.resize(nf, 3 * nv);
  out.frames.resize(nf);
  std::vector<bool> visible(m);
  const Vertices neutral_normals = TriangleNormals(source.topology, source.positions);
  Eigen::VectorXd neutral_weights;
  if (layer) {
    neutral_weights = Eigen::VectorXd::Constant(
        layer->num_shapes(), std::clamp(0.0, options.blendshape_fit.lower_bound,
                                        options.blendshape_fit.upper_bound));
    out.shape_weights.resize(nf, layer->num_shapes());
  }
  double basis_sum2 = 0;
  int basis_frames = 0;
  for (int f = 0; f < nf; ++f) {
    for (int j = 0; j < m; ++j) visible[j] = fitted[f].row(j).allFinite();
    FrameFit fit = solver.SolveFrame(fitted[f], visible);
    FrameReport& r = out.frames[f];
    // Repairs what `positions` inverts relative to `reference`; returns the
    // inverted triangles left.
    const auto repair = [&](const Vertices& reference, const Vertices& normals,
                            Vertices* positions) {
      const FlipRepairResult result = RepairInvertedTriangles(
          source.topology, reference, normals, positions, options.flip_repair_rings);
      r.repair_rings = result.rings;
      r.repair_max_change = result.max_change;
      out.max_repair_change = std::max(out.max_repair_change, result.max_change);
      return result.inverted_after;
    };
    if (layer) {
      // Σ w_k D_k + field(residual); unsolved frames keep the neutral.
      if (fit.solved) {
        const Vertices rig = layer->DenseDisplacements(layer_fits[f].weights);
        if (fit.displacements.allFinite()) {
          // The rig's own shapes may invert triangles (ICT's do): what the
          // repair undoes is what the field on the residual inverts
          // relative to the rig's pose.
          const Vertices rig_pose = source.positions + rig;
          const Vertices rig_normals = TriangleNormals(source.topology, rig_pose);
          Vertices layered = rig_pose + fit.displacements;
          r.flipped_before_repair =
              CountFlips(source.topology, source.positions, neutral_normals, layered)
                  .flipped;
          r.flipped_vs_rig =
              CountFlips(source.topology, rig_pose, rig_normals, layered).flipped;
          if (r.flipped_vs_rig > 0 && options.flip_repair_rings > 0) {
            r.flipped_vs_rig = repair(rig_pose, rig_normals, &layered);
          }
          if (r.flipped_vs_rig > 0) ++out.num_frames_with_flips_vs_rig;
          fit.displacements = layered - source.positions;
        } else {
          fit.displacements += rig;
        }
        out.shape_weights.row(f) = layer_fits[f].weights.transpose();
        r.basis_rms_mm = layer_fits[f].rms_residual_mm;
        for (int j : layer_fits[f].outliers) r.outliers.push_back(out.labels[j]);
        out.num_outliers += static_cast<int>(layer_fits[f].outliers.size());
        basis_sum2 += r.basis_rms_mm * r.basis_rms_mm;
        ++basis_frames;
      } else {
        out.shape_weights.row(f) = neutral_weights.transpose();
      }
    }
    r.solved = fit.solved;
    r.num_markers = fit.num_markers;
    r.rms_residual_mm = fit.rms_residual_mm;
    r.max_residual_mm = fit.max_residual_mm;
    r.head_valid = out.head.poses[f].valid;
    r.head_rms_mm = out.head.poses[f].rms_residual_mm;
    for (int j : fit.rejected) r.rejected.push_back(out.labels[j]);
    for (int j : fit.outliers) r.outliers.push_back(out.labels[j]);
    out.num_outliers += static_cast<int>(fit.outliers.size());
    out.num_rejections += static_cast<int>(fit.rejected.size());
    if (!fit.solved) ++out.num_unsolved_frames;
    Vertices positions = source.positions + fit.displacements;
    if (!positions.allFinite()) {  // never hand out NaN
      positions = source.positions;
      r.solved = false;
      ++out.num_unsolved_frames;
    }
    r.max_displacement = (positions - source.positions).rowwise().norm().maxCoeff();
    if (r.max_displacement > 0) {
      TriangleFlips flips =
          CountFlips(source.topology, source.positions, neutral_normals, positions);
      if (!layer) {
        r.flipped_before_repair = flips.flipped;
        if (flips.flipped > 0 && options.flip_repair_rings > 0) {
          repair(source.positions, neutral_normals, &positions);
          flips = CountFlips(source.topology, source.positions, neutral_normals,
                             positions);
          r.max_displacement =
              (positions - source.positions).rowwise().norm().maxCoeff();
        }
      }
      if (r.flipped_before_repair > 0) ++out.num_frames_with_flips_before_repair;
      r.turned_triangles = flips.turned;
      r.flipped_triangles = flips.flipped;
      if (r.flipped_triangles > 0) ++out.num_frames_with_flips;
      if (r.turned_triangles > 0) ++out.num_frames_with_turns;
    }
    out.max_vertex_displacement = std::max(out.max_vertex_displacement, r.max_displacement);
    out.animation.frames.row(f) =
        Eigen::Map<const Eigen::RowVectorXd>(positions.data(), 3 * nv).cast<float>();
    if (options.progress && (f % 32 == 0 || f + 1 == nf)) {
      if (!options.progress({"solve frames", static_cast<std::size_t>(f + 1),
                             static_cast<std::size_t>(nf)})) {
        throw Error("solve cancelled at frame " + std::to_string(f));
      }
    }
  }
  out.solve_seconds = Seconds(t1);
  if (basis_frames > 0) out.basis_rms_residual_mm = std::sqrt(basis_sum2 / basis_frames);
  if (out.num_implausible_samples > 0) {
    out.warnings.push_back(std::to_string(out.num_implausible_samples) +
                           " samples moved more than " +
                           std::to_string(options.max_displacement_mm) +
                           " mm from neutral and were dropped");
  }
  if (out.num_unsolved_frames > 0) {
    out.warnings.push_back(std::to_string(out.num_unsolved_frames) +
                           " frames had fewer than " +
                           std::to_string(options.fit.min_markers) +
                           " visible markers (neutral face kept)");
  }
  // The warnings are returned, not logged: every caller (exclone solve,
  // the pipeline) reports them once, from the solution.
  return out;
}

std::string TakeSummaryJson(const TakeSolution& sol) {
  using nlohmann::json;
  json j;
  j["num_frames"] = sol.frames.size();
  j["num_markers"] = sol.labels.size();
  j["markers"] = sol.labels;
  j["neutral_frame"] = sol.neutral_frame;
  j["regularization"] = sol.regularization;
  j["kernel_radius"] = sol.kernel_radius;
  j["frames_without_enough_markers"] = sol.num_unsolved_frames;
  j["num_rejections"] = sol.num_rejections;
  j["num_outliers_dropped"] = sol.num_outliers;
  j["non_finite_samples_dropped"] = sol.num_non_finite_samples;
  j["implausible_samples_dropped"] = sol.num_implausible_samples;
  j["max_marker_motion_mm"] = sol.max_marker_motion_mm;
  j["max_marker_motion"] = sol.max_marker_motion;
  j["max_vertex_displacement"] = sol.max_vertex_displacement;
  j["frames_with_flipped_triangles"] = sol.num_frames_with_flips;
  j["frames_with_flipped_triangles_before_repair"] =
      sol.num_frames_with_flips_before_repair;
  j["max_flip_repair_change"] = sol.max_repair_change;
  j["frames_with_turned_triangles"] = sol.num_frames_with_turns;
  j["missing_labels"] = sol.missing_labels;
  j["unmapped_labels"] = sol.unmapped_labels;
  j["never_visible"] = sol.never_visible;
  j["warnings"] = sol.warnings;
  j["setup_seconds"] = sol.setup_seconds;
  j["solve_seconds"] = sol.solve_seconds;
  j["frames_per_second"] =
      sol.solve_seconds > 0 ? sol.frames.size() / sol.solve_seconds : 0.0;
  j["head"] = {{"rms_residual_mm", sol.head.rms_residual_mm},
               {"max_residual_mm", sol.head.max_residual_mm},
               {"invalid_frames", sol.head.num_invalid_frames}};
  if (!sol.shape_names.empty()) {
    // Only with the layer: the default summary stays as it was.
    const int k = static_cast<int>(sol.shape_names.size());
    std::vector<double> lo(k, 0.0), hi(k, 0.0);
    for (int i = 0; i < k && sol.shape_weights.rows() > 0; ++i) {
      lo[i] = sol.shape_weights.col(i).minCoeff();
      hi[i] = sol.shape_weights.col(i).maxCoeff();
    }
    j["blendshapes"] = {{"shapes", sol.shape_names},
                        {"weight_min", lo},
                        {"weight_max", hi},
                        {"unobserved", sol.unobserved_shapes},
                        {"basis_rms_residual_mm", sol.basis_rms_residual_mm},
                        {"frames_with_triangles_flipped_against_the_rig",
                         sol.num_frames_with_flips_vs_rig}};
  }
  double sum2 = 0, worst = 0;
  int n = 0;
  json frames = json::array();
  for (std::size_t f = 0; f < sol.frames.size(); ++f) {
    const FrameReport& r = sol.frames[f];
    if (r.solved) {
      sum2 += r.rms_residual_mm * r.rms_residual_mm;
      worst = std::max(worst, r.rms_residual_mm);
      ++n;
    }
    frames.push_back({{"frame", f},
                      {"solved", r.solved},
                      {"markers", r.num_markers},
                      {"rms_residual_mm", r.rms_residual_mm},
                      {"max_residual_mm", r.max_residual_mm},
                      {"rejected", r.rejected},
                      {"outliers", r.outliers},
                      {"head_valid", r.head_valid},
                      {"head_rms_mm", r.head_rms_mm},
                      {"max_displacement", r.max_displacement},
                      {"flipped_triangles", r.flipped_triangles},
                      {"flipped_before_repair", r.flipped_before_repair},
                      {"repair_rings", r.repair_rings},
                      {"repair_max_change", r.repair_max_change},
                      {"turned_triangles", r.turned_triangles}});
    if (!sol.shape_names.empty()) {
      frames.back()["basis_rms_residual_mm"] = r.basis_rms_mm;
      frames.back()["flipped_against_the_rig"] = r.flipped_vs_rig;
    }
  }
  j["marker_rms_residual_mm"] = n ? std::sqrt(sum2 / n) : 0.0;
  j["worst_frame_rms_residual_mm"] = worst;
  j["frames"] = frames;
  return j.dump(1) + "\n";
}

namespace {
// A shape name is a file stem and may hold a comma or a quote: RFC 4180
// quoting ("" for a quote) keeps the header one cell per shape.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + '"';
}
}  // namespace

void WriteWeightsCsv(const std::filesystem::path& path, const TakeSolution& sol) {
  if (sol.shape_names.empty()) {
    throw InvalidInputError("weights CSV " + path.string() +
                            ": the solve had no blendshape layer");
  }
  WriteFileAtomically(path, [&](std::ostream& os) {
    os << "frame";
    for (const std::string& n : sol.shape_names) os << ',' << CsvField(n);
    os << '\n' << std::setprecision(9);
    for (Eigen::Index f = 0; f < sol.shape_weights.rows(); ++f) {
      os << f;
      for (Eigen::Index k = 0; k < sol.shape_weights.cols(); ++k) {
        os << ',' << sol.shape_weights(f, k);
      }
      os << '\n';
    }
  }, /*binary=*/false);
}

void WritePoseTrackCsv(const std::filesystem::path& path, const PoseTrack& track) {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os << "frame,valid,markers,rms_mm,qw,qx,qy,qz,tx_mm,ty_mm,tz_mm\n";
    os << std::setprecision(9);
    for (std::size_t f = 0; f < track.poses.size(); ++f) {
      const HeadPose& p = track.poses[f];
      const auto& q = p.capture_from_head.rotation;
      const Vec3& t = p.capture_from_head.translation;
      os << f << ',' << (p.valid ? 1 : 0) << ',' << p.num_markers << ','
         << p.rms_residual_mm << ',' << q.w() << ',' << q.x() << ',' << q.y()
         << ',' << q.z() << ',' << t.x() << ',' << t.y() << ',' << t.z() << '\n';
    }
  }, /*binary=*/false);
}

void WritePoseTrackJson(const std::filesystem::path& path, const PoseTrack& track) {
  using nlohmann::json;
  json frames = json::array();
  for (std::size_t f = 0; f < track.poses.size(); ++f) {
    const HeadPose& p = track.poses[f];
    const auto& q = p.capture_from_head.rotation;
    const Vec3& t = p.capture_from_head.translation;
    frames.push_back({{"frame", f},
                      {"valid", p.valid},
                      {"markers", p.num_markers},
                      {"rms_mm", p.rms_residual_mm},
                      {"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                      {"translation_mm", {t.x(), t.y(), t.z()}}});
  }
  json j = {{"transform", "capture_from_head"},
            {"units", "mm"},
            {"rms_residual_mm", track.rms_residual_mm},
            {"frames", frames}};
  const std::string text = j.dump(1) + "\n";
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; }, false);
}

}  // namespace exclone::solve
