// Clone accuracy (issue 3, cases 2–4): builds the operator for each case and
// configuration, clones the 8 issue expressions and prints the paper's eq. 20
// per expression and its mean as JSON. For cases 3 and 4 it also measures the
// correspondence itself against the benchmark's truth (binding.tsv: where
// each target vertex lies on the original ICT surface): the distance from
// the source point a target vertex is bound to (eq. 18) to the true one.
//
//   clone_accuracy [--case 2|3|4|5]... [--config NAME]... [key=value]...
//
// Case 5 is case 3 with the §3 automatic landmarks (FindCorrespondences on
// both meshes, issue 4) instead of the 70 hand-given ones. Without --case:
// 2, 3, 4. Without --config: "default". key=value overrides
// options after the configuration is applied (see Override()). Data from
// $EXCLONE_SHARED_DATA, else the configured EXCLONE_SHARED_DATA.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/flip_repair.h"
#include "exclone/core/geometry.h"
#include "exclone/clone/evaluate.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/clone/motion_gradient.h"
#include "exclone/core/aabb_tree.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/procedural_head.h"
#include "ict_facts.h"

namespace {

using namespace exclone;
namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kExpressions = {
    "jawOpen",     "mouthSmile_L", "browInnerUp_L", "eyeBlink_L",
    "mouthPucker", "mouthFrown_R", "cheekPuff_L",   "noseSneer_L"};

// Overrides that are not clone options: `flip_repair=N` runs the clone
// job's repair of inverted triangles (N rings) on every cloned expression
// before scoring it; `all=1` scores every ICT expression of the reference
// folder instead of the 8 (cases 3-5).
int g_flip_repair_rings = 0;
bool g_all_expressions = false;

fs::path DataDir() {
  if (const char* env = std::getenv("EXCLONE_SHARED_DATA")) return env;
  return EXCLONE_SHARED_DATA_DEFAULT;
}

struct IctFacts {
  std::vector<int> landmarks;  // 68 Multi-PIE + the two mouth corners
  std::vector<std::string> names;
};
IctFacts ReadFacts(const fs::path& regions) {
  IctFacts f;
  test::ReadIctFacts(regions).HandLandmarks(&f.landmarks, &f.names);
  return f;
}

// Landmarks given as positions (the issue: read at the same ICT ids of the
// original-topology mesh of the person) snapped onto a remeshed target.
clone::LandmarkSet PositionLandmarks(const Mesh& target, const Vertices& at,
                                     const IctFacts& f) {
  json j;
  j["landmarks"] = json::array();
  for (std::size_t i = 0; i < f.landmarks.size(); ++i) {
    const auto p = at.row(f.landmarks[i]);
    j["landmarks"].push_back({{"name", f.names[i]}, {"position", {p.x(), p.y(), p.z()}}});
  }
  return clone::ParseLandmarks(j.dump(), "landmarks", target);
}

struct Case {
  std::string name;
  Mesh source, target;
  clone::LandmarkSet source_landmarks, target_landmarks;
  std::vector<std::string> expressions;
  std::vector<Vertices> source_deltas;    // per expression, #source×3
  std::vector<Vertices> reference;        // per expression, target positions
  Vertices true_source_point;             // per target vertex (may be empty)
  /// Case 2: eq. 20 of the source deltas interpolated linearly at the exact
  /// (u, v) of each target vertex (the floor any binding can reach).
  std::vector<clone::ExpressionError> interpolation_floor;
  /// The same location, gradient-corrected interpolation (motion_gradient.h:
  /// Σ b_k [m_k + ½ G_k (p − x_k)]): the floor of CloneOptions::interpolation
  /// = kGradientCorrected.
  std::vector<clone::ExpressionError> gradient_floor;
};

// Barycentric lookup of every target vertex's (u, v) in the source's (u, v)
// triangles (as tests/synth/expressions_test.cpp does); unlocated vertices
// (the u seam, the pole fan) keep their exact delta. `gradient_corrected`:
// the source deltas are interpolated at that point with the gradient
// correction (motion_gradient.h) instead of linearly.
std::vector<clone::ExpressionError> InterpolationFloor(
    const synth::SynthHead& from, const synth::SynthHead& to,
    bool gradient_corrected) {
  const clone::GradientStencil stencil =
      gradient_corrected ? clone::ComputeGradientStencil(from.mesh.topology,
                                                         from.mesh.positions)
                         : clone::GradientStencil{};
  std::vector<std::pair<int, double>> weights;
  const Triangles& tris = from.mesh.topology.triangles();
  constexpr int kBuckets = 128;
  std::vector<std::vector<int>> buckets(kBuckets * kBuckets);
  auto bucket = [](double x) {
    return std::clamp(static_cast<int>(x * kBuckets), 0, kBuckets - 1);
  };
  for (int t = 0; t < tris.rows(); ++t) {
    Eigen::AlignedBox2d box;
    bool pole = false;
    for (int k = 0; k < 3; ++k) {
      box.extend(from.parameters[tris(t, k)]);
      pole |= tris(t, k) == 0;
    }
    if (pole || box.sizes().x() > 0.5) continue;
    for (int i = bucket(box.min().x()); i <= bucket(box.max().x()); ++i)
      for (int j = bucket(box.min().y()); j <= bucket(box.max().y()); ++j)
        buckets[i * kBuckets + j].push_back(t);
  }
  std::vector<clone::ExpressionError> errors;
  for (int e = 0; e < from.expressions.size(); ++e) {
    const Vertices& d = from.expressions.deltas[e];
    Vertices result = to.mesh.positions + to.expressions.deltas[e];
    for (int v = 0; v < to.mesh.num_vertices(); ++v) {
      Vec2 q = to.parameters[v];
      q.y() -= 1e-9 * to.lip_side[v];
      for (int t : buckets[bucket(q.x()) * kBuckets + bucket(q.y())]) {
        const Vec2 a = from.parameters[tris(t, 0)];
        const Vec2 b = from.parameters[tris(t, 1)];
        const Vec2 c = from.parameters[tris(t, 2)];
        Eigen::Matrix2d m;
        m << b - a, c - a;
        const Vec2 w = m.inverse() * (q - a);
        if (w.minCoeff() < -1e-12 || w.sum() > 1 + 1e-12) continue;
        if (gradient_corrected) {
          weights.clear();
          clone::GradientCorrectedWeights(
              stencil, from.mesh.positions,
              {tris(t, 0), tris(t, 1), tris(t, 2)},
              Vec3(1 - w.sum(), w.x(), w.y()), &weights);
          result.row(v) = to.mesh.positions.row(v);
          for (const auto& [u, x] : weights) result.row(v) += x * d.row(u);
        } else {
          result.row(v) = to.mesh.positions.row(v) +
                          (1 - w.sum()) * d.row(tris(t, 0)) +
                          w.x() * d.row(tris(t, 1)) + w.y() * d.row(tris(t, 2));
        }
        break;
      }
    }
    errors.push_back(clone::EvaluateExpression(
        to.mesh.positions, to.mesh.positions + to.expressions.deltas[e], result,
        {}, to.expressions.names[e]));
  }
  return errors;
}

// Case 3: eq. 20 of the source deltas interpolated at the true binding
// (binding.tsv, i.e. where each target vertex really lies on the source):
// the true point's closest point on the source's own triangulation, then
// linear or gradient-corrected interpolation there (T = I). What any
// interpolation on the source mesh costs with a perfect correspondence.
std::vector<clone::ExpressionError> TrueBindingFloor(
    const Case& c, bool gradient_corrected) {
  const clone::GradientStencil stencil =
      gradient_corrected
          ? clone::ComputeGradientStencil(c.source.topology, c.source.positions)
          : clone::GradientStencil{};
  const AabbTree tree(c.source.topology, c.source.positions);
  const Triangles& tris = c.source.topology.triangles();
  std::vector<std::vector<std::pair<int, double>>> w(c.target.num_vertices());
  for (int v = 0; v < c.target.num_vertices(); ++v) {
    const auto hit = tree.ClosestPoint(c.true_source_point.row(v).transpose());
    const int t = hit->triangle.value();
    if (gradient_corrected) {
      clone::GradientCorrectedWeights(stencil, c.source.positions,
                                      {tris(t, 0), tris(t, 1), tris(t, 2)},
                                      hit->barycentric, &w[v]);
    } else {
      for (int k = 0; k < 3; ++k) w[v].emplace_back(tris(t, k), hit->barycentric[k]);
    }
  }
  std::vector<clone::ExpressionError> errors;
  for (std::size_t e = 0; e < c.expressions.size(); ++e) {
    Vertices result = c.target.positions;
    for (int v = 0; v < c.target.num_vertices(); ++v) {
      for (const auto& [u, x] : w[v]) result.row(v) += x * c.source_deltas[e].row(u);
    }
    errors.push_back(clone::EvaluateExpression(c.target.positions, c.reference[e],
                                               result, {}, c.expressions[e]));
  }
  return errors;
}

Case IctCase(int which) {
  const fs::path d = DataDir();
  const fs::path ict = d / "faces/ict_facekit";
  const fs::path bench =
      d / (which == 3 ? "bench/ict_remeshed/identity_sample"
                      : "bench/ict_affine/identity_sample");
  Case c;
  c.name = "case" + std::to_string(which);
  c.source = ReadObj(ict / "neutral.obj");
  c.target = ReadObj(bench / "target.obj");
  const IctFacts f = ReadFacts(ict / "regions_and_landmarks.txt");
  c.source_landmarks = clone::LandmarksFromVertices(c.source, f.landmarks, f.names);
  const Vertices at =
      ReadObj(which == 3 ? ict / "identities/identity_sample.obj"
                         : bench / "identity_affine.obj")
          .positions;
  c.target_landmarks = PositionLandmarks(c.target, at, f);
  std::vector<std::string> names = kExpressions;
  if (g_all_expressions) {
    names.clear();
    for (const auto& entry : fs::directory_iterator(bench / "reference")) {
      if (entry.path().extension() == ".obj") names.push_back(entry.path().stem().string());
    }
    std::sort(names.begin(), names.end());
  }
  for (const std::string& e : names) {
    c.expressions.push_back(e);
    c.source_deltas.push_back(ReadObjPositions(ict / "expressions" / (e + ".obj"),
                                               c.source.num_vertices()) -
                              c.source.positions);
    c.reference.push_back(ReadObjPositions(bench / "reference" / (e + ".obj"),
                                           c.target.num_vertices()));
  }
  // The truth of the correspondence: binding.tsv weights on the source.
  std::ifstream in(d / "bench/ict_remeshed/identity_sample/binding.tsv");
  std::string line;
  c.true_source_point.setZero(c.target.num_vertices(), 3);
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    std::istringstream ss(line);
    int t, face, tri, v0, v1, v2;
    double w0, w1, w2;
    ss >> t >> face >> tri >> v0 >> v1 >> v2 >> w0 >> w1 >> w2;
    c.true_source_point.row(t) = w0 * c.source.positions.row(v0) +
                                 w1 * c.source.positions.row(v1) +
                                 w2 * c.source.positions.row(v2);
  }
  if (which == 3) {
    c.interpolation_floor = TrueBindingFloor(c, false);
    c.gradient_floor = TrueBindingFloor(c, true);
  }
  return c;
}

clone::LandmarkSet SynthLandmarks(const synth::SynthHead& h, bool exact) {
  json j;
  j["landmarks"] = json::array();
  for (const synth::SynthLandmark& l : h.landmarks) {
    if (exact) {
      const Vec3& p = l.surface_position;
      j["landmarks"].push_back({{"name", l.name}, {"position", {p.x(), p.y(), p.z()}}});
    } else {
      j["landmarks"].push_back({{"name", l.name}, {"vertex", l.vertex.value()}});
    }
  }
  return clone::ParseLandmarks(j.dump(), "landmarks", h.mesh);
}

// Built-in human head, regular → jittered tessellation; reference = the
// analytic expressions evaluated on the jittered head. `exact`: landmarks at
// the analytic surface points (else the nearest vertex on each mesh, as
// `exclone synth head` writes them).
Case SynthCase(bool exact) {
  synth::HeadOptions a, b;
  b.tessellation = synth::Tessellation::kJittered;
  const synth::SynthHead ha = synth::MakeHead(a), hb = synth::MakeHead(b);
  Case c;
  c.name = exact ? "case2" : "case2_vertex_landmarks";
  c.source = ha.mesh;
  c.target = hb.mesh;
  c.source_landmarks = SynthLandmarks(ha, exact);
  c.target_landmarks = SynthLandmarks(hb, exact);
  for (int i = 0; i < ha.expressions.size(); ++i) {
    c.expressions.push_back(ha.expressions.names[i]);
    c.source_deltas.push_back(ha.expressions.deltas[i]);
    c.reference.push_back(hb.mesh.positions + hb.expressions.deltas[i]);
  }
  c.interpolation_floor = InterpolationFloor(ha, hb, false);
  c.gradient_floor = InterpolationFloor(ha, hb, true);
  return c;
}

using Config = std::function<void(clone::CloneOptions&)>;

std::map<std::string, Config> Configs() {
  std::map<std::string, Config> m;
  m["default"] = [](clone::CloneOptions&) {};
  m["naive"] = [](clone::CloneOptions& o) { o = clone::NaiveBaselineOptions(); };
  m["paper"] = [](clone::CloneOptions& o) { o = clone::PaperOptions(); };
  return m;
}

bool Override(clone::CloneOptions& o, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq);
  const std::string v = kv.substr(eq + 1);
  const double x = std::atof(v.c_str());
  const bool b = v == "1" || v == "true";
  if (k == "flip_repair") g_flip_repair_rings = static_cast<int>(x);
  else if (k == "all") g_all_expressions = b;
  else if (k == "affine") o.morph.affine = b;
  else if (k == "gcv") o.morph.estimate_lambda = b;
  else if (k == "lambda_source_axes") o.lambda_along_source_axes = b;
  else if (k == "icp_reject_boundary") o.icp_reject_boundary = b;
  else if (k == "lambda") o.morph.lambda = x;
  else if (k == "gcv_tolerance") o.morph.gcv_tolerance = x;
  else if (k == "shape") o.morph.shape = x;
  else if (k == "project") o.project_source = b;
  else if (k == "closest") o.reverse = b ? clone::ReverseProjection::kClosestPoint
                                         : clone::ReverseProjection::kCylindrical;
  else if (k == "lips") o.use_lip_contact_line = b;
  else if (k == "lip_points") o.lip_points_in_morph = b;
  else if (k == "contact") o.lip_contact = b;
  else if (k == "direction") o.adjustment.adjust_direction = b;
  else if (k == "magnitude") o.adjustment.adjust_magnitude = b;
  else if (k == "loops") o.boundary_loop_points = b;
  else if (k == "loop_spacing") o.boundary.spacing = x;
  else if (k == "icp") o.icp_iterations = static_cast<int>(x);
  else if (k == "icp_plane") o.icp_point_to_plane = b;
  else if (k == "icp_samples") o.icp_samples = static_cast<int>(x);
  else if (k == "icp_lambda_start") o.icp_lambda_start = x;
  else if (k == "icp_lambda_end") o.icp_lambda_end = x;
  else if (k == "icp_lambda") o.icp_lambda = x;
  else if (k == "source_frame") o.correspond_in_source_frame = b;
  else if (k == "frame_max_change") o.source_frame_max_change = x;
  else if (k == "dense") o.dense.iterations = static_cast<int>(x);
  else if (k == "dense_start") o.dense.stiffness_start = x;
  else if (k == "dense_end") o.dense.stiffness_end = x;
  else if (k == "dense_distance") o.dense.max_distance = x;
  else if (k == "dense_plane") o.dense.point_to_plane = b;
  else if (k == "dense_angle") o.dense.max_normal_angle_degrees = x;
  else if (k == "gradient_boundary") o.gradient.boundary_vertices = b;
  else if (k == "gradient_min_ratio") o.gradient.min_eigenvalue_ratio = x;
  else if (k == "interpolation") {
    if (v != "linear" && v != "gradient") return false;
    o.interpolation = v == "gradient"
                          ? clone::MotionInterpolation::kGradientCorrected
                          : clone::MotionInterpolation::kLinear;
  }
  else if (k == "estimator") {
    o.estimator = v == "jacobian"        ? clone::AdjustmentEstimator::kMorphJacobian
                  : v == "global-affine" ? clone::AdjustmentEstimator::kGlobalAffine
                  : v == "none"          ? (o.adjustment.adjust_direction = false,
                                            o.adjustment.adjust_magnitude = false,
                                            clone::AdjustmentEstimator::kGlobalAffine)
                                         : clone::AdjustmentEstimator::kFramesAndBoxes;
  } else if (k == "jacobian_smoothing") o.jacobian_smoothing_passes = static_cast<int>(x);
  else return false;
  return true;
}

json RunCase(const Case& c, const clone::CloneOptions& o) {
  clone::CloneSummary s;
  const clone::CloneOperator op = clone::CloneOperator::Build(
      c.source, c.source_landmarks, c.target, c.target_landmarks, o, &s);
  json r;
  r["case"] = c.name;
  r["build_seconds"] = s.seconds_total;
  r["forward_misses"] = s.forward_misses;
  r["forward_far_hits"] = s.forward_far_hits;
  r["reverse_misses"] = s.reverse_misses;
  r["reverse_far_hits"] = s.reverse_far_hits;
  r["lips"] = s.source_lips + "/" + s.target_lips;
  r["boundary"] = {s.num_boundary_loops, s.num_boundary_correspondences};
  r["nonzeros"] = s.nonzeros;
  r["dense"] = {s.dense.iterations, s.dense.rejected, s.dense.mean_distance_before,
                s.dense.mean_distance_after};
  r["gradient_fallback_vertices"] = s.gradient_fallback_vertices;
  r["morph_lambda"] = {s.lambda.x(), s.lambda.y(), s.lambda.z()};
  r["morph_gcv"] = {s.gcv.x(), s.gcv.y(), s.gcv.z()};
  r["morph_gcv_iterations"] = {s.gcv_iterations.x(), s.gcv_iterations.y(),
                               s.gcv_iterations.z()};
  std::vector<clone::ExpressionError> errors;
  const Vertices normals = TriangleNormals(c.target.topology, c.target.positions);
  int inverted_before = 0, inverted_after = 0;
  for (std::size_t e = 0; e < c.expressions.size(); ++e) {
    Vertices result = c.target.positions + op.ApplyMotion(c.source_deltas[e]);
    if (g_flip_repair_rings > 0) {
      const FlipRepairResult fr = RepairInvertedTriangles(
          c.target.topology, c.target.positions, normals, &result, g_flip_repair_rings);
      inverted_before += fr.inverted_before;
      inverted_after += fr.inverted_after;
    }
    errors.push_back(clone::EvaluateExpression(c.target.positions, c.reference[e],
                                               result, {}, c.expressions[e]));
    r["eq20"][c.expressions[e]] = errors.back().percent_of_motion;
  }
  r["mean_eq20"] = clone::Summarise(errors).mean_percent_of_motion;
  if (g_flip_repair_rings > 0) r["flip_repair"] = {inverted_before, inverted_after};
  if (!c.interpolation_floor.empty()) {
    for (const auto& e : c.interpolation_floor) {
      r["interpolation_floor"]["eq20"][e.name] = e.percent_of_motion;
    }
    r["interpolation_floor"]["mean_eq20"] =
        clone::Summarise(c.interpolation_floor).mean_percent_of_motion;
  }
  if (!c.gradient_floor.empty()) {
    for (const auto& e : c.gradient_floor) {
      r["gradient_floor"]["eq20"][e.name] = e.percent_of_motion;
    }
    r["gradient_floor"]["mean_eq20"] =
        clone::Summarise(c.gradient_floor).mean_percent_of_motion;
  }
  if (c.true_source_point.rows() == c.target.num_vertices()) {
    // Where each target vertex is bound on the source (eq. 18) vs the truth.
    const Triangles& t = c.source.topology.triangles();
    std::vector<double> d(c.target.num_vertices());
    Vertices bound(c.target.num_vertices(), 3);
    double sum = 0;
    for (int i = 0; i < c.target.num_vertices(); ++i) {
      const SurfacePoint& sp = op.target_bindings()[i];
      Vec3 p = Vec3::Zero();
      for (int k = 0; k < 3; ++k) {
        p += sp.barycentric[k] *
             c.source.positions.row(t(sp.triangle.value(), k)).transpose();
      }
      d[i] = (p - c.true_source_point.row(i).transpose()).norm();
      bound.row(i) = p.transpose();
      sum += d[i];
    }
    if (const char* dump = std::getenv("CLONE_ACCURACY_DUMP")) {
      // Per target vertex: position, binding error (cm), |reference motion|
      // and |error| of each expression (cm), for offline analysis.
      std::ofstream out(dump);
      std::vector<Vertices> cloned;
      for (const Vertices& m : c.source_deltas) cloned.push_back(op.ApplyMotion(m));
      for (int i = 0; i < c.target.num_vertices(); ++i) {
        out << c.target.positions.row(i) << " " << d[i];
        for (std::size_t e = 0; e < c.expressions.size(); ++e) {
          const Vec3 m = (c.reference[e].row(i) - c.target.positions.row(i)).transpose();
          const Vec3 res = cloned[e].row(i).transpose();
          out << " " << m.norm() << " " << (res - m).norm();
        }
        out << "\n";
      }
      // <dump>.deformed: the deformed source (#V_source rows of xyz).
      std::ofstream dsf(std::string(dump) + ".deformed");
      dsf << op.deformed_source() << "\n";
      // <dump>.bind, per target vertex: the bound source point and the
      // true one (source neutral), then where the deformed source has them.
      std::ofstream b(std::string(dump) + ".bind");
      const AabbTree tree(c.source.topology, c.source.positions);
      const Vertices& ds = op.deformed_source();
      for (int i = 0; i < c.target.num_vertices(); ++i) {
        const SurfacePoint& sp = op.target_bindings()[i];
        const auto hit = tree.ClosestPoint(c.true_source_point.row(i).transpose());
        Vec3 q = Vec3::Zero(), r = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          q += sp.barycentric[k] * ds.row(t(sp.triangle.value(), k)).transpose();
          r += hit->barycentric[k] * ds.row(t(hit->triangle.value(), k)).transpose();
        }
        b << bound.row(i) << " " << c.true_source_point.row(i) << " "
          << q.transpose() << " " << r.transpose() << "\n";
      }
    }
    std::vector<double> sorted = d;
    std::sort(sorted.begin(), sorted.end());
    r["binding_error_cm"] = {{"mean", sum / d.size()},
                             {"median", sorted[sorted.size() / 2]},
                             {"p95", sorted[sorted.size() * 95 / 100]},
                             {"max", sorted.back()}};
  }
  return r;
}

// Every length of the case times s (another unit: 10 = cm → mm). Eq. 20 is
// a ratio of lengths, so a unit-independent pipeline scores the same.
void ScaleCase(double s, Case* c) {
  c->source.positions *= s;
  c->target.positions *= s;
  for (auto* set : {&c->source_landmarks, &c->target_landmarks}) {
    for (clone::Landmark& l : set->landmarks) l.position *= s;
  }
  for (Vertices& d : c->source_deltas) d *= s;
  for (Vertices& r : c->reference) r *= s;
  c->true_source_point *= s;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> cases;
  std::vector<std::string> configs, overrides;
  double scale = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scale" && i + 1 < argc) {
      scale = std::atof(argv[++i]);
    } else if (a == "--case" && i + 1 < argc) {
      cases.push_back(std::atoi(argv[++i]));
    } else if (a == "--config" && i + 1 < argc) {
      configs.push_back(argv[++i]);
    } else {
      overrides.push_back(a);
    }
  }
  if (cases.empty()) cases = {2, 3, 4};
  if (configs.empty()) configs = {"default"};
  for (const std::string& kv : overrides) {
    if (kv == "all=1" || kv == "all=true") g_all_expressions = true;  // before the cases load
  }
  const auto known = Configs();
  try {
    for (int which : cases) {
      std::vector<Case> cs;
      if (which == 1) {
        // ICT self-clone: source = target = neutral.obj.
        Case c = IctCase(3);
        c.name = "case1";
        c.target = c.source;
        c.target_landmarks = c.source_landmarks;
        for (std::size_t e = 0; e < c.expressions.size(); ++e) {
          c.reference[e] = c.source.positions + c.source_deltas[e];
        }
        c.true_source_point = c.source.positions;
        cs.push_back(std::move(c));
      } else if (which == 5) {
        Case c = IctCase(3);
        c.name = "case3_automatic";
        // Scaled before the search, so that the search sees the unit too.
        if (scale != 1.0) ScaleCase(scale, &c);
        const clone::AutomaticCorrespondences a =
            clone::FindCorrespondences(c.source, c.target);
        c.source_landmarks = a.source;
        c.target_landmarks = a.target;
        cs.push_back(std::move(c));
      } else if (which == 2) {
        cs.push_back(SynthCase(true));
        cs.push_back(SynthCase(false));
      } else {
        cs.push_back(IctCase(which));
      }
      for (Case& c : cs) {
        if (scale != 1.0 && which != 5) ScaleCase(scale, &c);
        for (const std::string& name : configs) {
          clone::CloneOptions o;
          const auto it = known.find(name);
          if (it == known.end()) {
            std::cerr << "unknown configuration " << name << "\n";
            return 2;
          }
          it->second(o);
          for (const std::string& kv : overrides) {
            if (!Override(o, kv)) {
              std::cerr << "bad override " << kv << "\n";
              return 2;
            }
          }
          json r = RunCase(c, o);
          r["config"] = name;
          r["overrides"] = overrides;
          std::cout << r.dump() << std::endl;
        }
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "clone_accuracy: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
