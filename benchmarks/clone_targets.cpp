// Clone onto other faces (issue 3 case 5, issue 4's automatic pipeline):
// ICT neutral → each target with the §3 automatic landmarks on both meshes
// (what `exclone clone` does without landmark files), then per target the
// projection misses, flipped triangles (normal against the neutral's) of the
// cloned jawOpen, mouthSmile_L and mouthClose+jawOpen, and the lip gap
// (MeasureLipSeparation: upper minus lower lip along up over the inner 60 %
// of the lips) of the neutral and of jawOpen / mouthClose+jawOpen. No
// reference exists for these targets; the lips must open on jawOpen
// (gap grows) and not cross on mouthClose+jawOpen (gap ≥ 0).
//
//   clone_targets [--target NAME]... [key=value]...
//
// NAME: makehuman, mediapipe, suzanne, suzanne_original, lee_perry_smith, demosthenes,
// builtin-human, builtin-big-ears, builtin-wide-mouth, builtin-long-snout
// (default: all). key=value: estimator=global-affine|none|jacobian|paper,
// lips=0|1, icp=N, icp_lambda_start=X, icp_lambda_end=X, icp_lambda=X, icp_plane=0|1,
// source_frame=0|1, frame_max_change=X, dense=N,
// dense_start=X, dense_end=X. Data from $EXCLONE_SHARED_DATA, else the configured
// EXCLONE_SHARED_DATA.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/flip_repair.h"
#include "exclone/core/geometry.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/procedural_head.h"

namespace {

using namespace exclone;
namespace fs = std::filesystem;
using nlohmann::json;

fs::path DataDir() {
  if (const char* env = std::getenv("EXCLONE_SHARED_DATA")) return env;
  return EXCLONE_SHARED_DATA_DEFAULT;
}

struct Target {
  std::string name;
  Mesh mesh;
};

bool LoadTarget(const std::string& name, Target* t) {
  const fs::path faces = DataDir() / "faces";
  t->name = name;
  if (name.rfind("builtin-", 0) == 0) {
    synth::HeadOptions o;
    o.style = synth::ParseStyle(name.substr(8));
    t->mesh = synth::MakeHead(o).mesh;
    return true;
  }
  fs::path p;
  if (name == "makehuman") p = faces / "makehuman_hm08/head_open_mouth.obj";
  if (name == "makehuman_closed") p = faces / "makehuman_hm08/head_closed_mouth.obj";
  if (name == "mediapipe")
    p = faces / "mediapipe_canonical_face/canonical_face_open_mouth_eyes.obj";
  if (name == "suzanne") p = faces / "suzanne/suzanne_head_only.obj";
  if (name == "suzanne_original") p = faces / "suzanne/suzanne_original.obj";
  if (name == "lee_perry_smith")
    p = faces / "lee_perry_smith_head/lee_perry_smith_head.obj";
  if (name == "demosthenes") p = faces / "demosthenes/demosthenes-low-res.obj";
  if (p.empty() || !fs::exists(p)) return false;
  t->mesh = ReadObj(p);
  return true;
}

bool Override(clone::CloneOptions& o, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos) return false;
  const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
  const bool b = v == "1" || v == "true";
  if (k == "lips") {
    o.use_lip_contact_line = b;
  } else if (k == "icp") {
    o.icp_iterations = std::atoi(v.c_str());
  } else if (k == "icp_reject_boundary") {
    o.icp_reject_boundary = b;
  } else if (k == "lambda_source_axes") {
    o.lambda_along_source_axes = b;
  } else if (k == "icp_lambda_start") {
    o.icp_lambda_start = std::atof(v.c_str());
  } else if (k == "icp_lambda_end") {
    o.icp_lambda_end = std::atof(v.c_str());
  } else if (k == "icp_lambda") {
    o.icp_lambda = std::atof(v.c_str());
  } else if (k == "source_frame") {
    o.correspond_in_source_frame = b;
  } else if (k == "frame_max_change") {
    o.source_frame_max_change = std::atof(v.c_str());
  } else if (k == "icp_plane") {
    o.icp_point_to_plane = b;
  } else if (k == "dense") {
    o.dense.iterations = std::atoi(v.c_str());
  } else if (k == "dense_start") {
    o.dense.stiffness_start = std::atof(v.c_str());
  } else if (k == "dense_end") {
    o.dense.stiffness_end = std::atof(v.c_str());
  } else if (k == "dense_distance") {
    o.dense.max_distance = std::atof(v.c_str());
  } else if (k == "dense_plane") {
    o.dense.point_to_plane = b;
  } else if (k == "dense_angle") {
    o.dense.max_normal_angle_degrees = std::atof(v.c_str());
  } else if (k == "estimator") {
    o.estimator = v == "jacobian" ? clone::AdjustmentEstimator::kMorphJacobian
                  : v == "paper"  ? clone::AdjustmentEstimator::kFramesAndBoxes
                                  : clone::AdjustmentEstimator::kGlobalAffine;
    if (v == "none") {
      o.adjustment.adjust_direction = false;
      o.adjustment.adjust_magnitude = false;
    }
  } else {
    return false;
  }
  return true;
}

json Vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

json RunTarget(const Mesh& source, const std::vector<Vertices>& motions,
               const std::vector<std::string>& motion_names, const Target& t,
               const clone::CloneOptions& o) {
  json r;
  r["target"] = t.name;
  r["vertices"] = t.mesh.num_vertices();
  r["triangles"] = t.mesh.topology.triangles().rows();
  clone::AutomaticCorrespondences c;
  try {
    c = clone::FindCorrespondences(source, t.mesh);
  } catch (const std::exception& e) {
    r["error"] = std::string("landmarks: ") + e.what();
    return r;
  }
  r["landmarks"] = c.source.size();
  r["dropped"] = c.dropped;
  json missing = json::array();
  for (const auto& m : c.target_search.missing) {
    missing.push_back(m.name + ": " + m.reason);
  }
  r["target_missing"] = missing;
  json lm = json::object();
  for (const auto& l : c.target.landmarks) lm[l.name] = Vec(l.position);
  r["target_landmarks"] = lm;
  clone::CloneSummary s;
  clone::CloneOperator op;
  try {
    op = clone::CloneOperator::Build(source, c.source, t.mesh, c.target, o, &s);
  } catch (const std::exception& e) {
    r["error"] = std::string("build: ") + e.what();
    return r;
  }
  r["source_lips"] = s.source_lips;
  r["target_lips"] = s.target_lips;
  r["forward_misses"] = s.forward_misses;
  r["reverse_misses"] = s.reverse_misses;
  r["lip_flipped"] = {s.lip_flipped_before, s.lip_flipped_after};
  r["warnings"] = s.warnings;
  if (std::getenv("CLONE_TARGETS_DEBUG")) {
    // Where the middle lip vertices are bound: source vertices and labels.
    const auto& tl = op.target_lips();
    const auto& sl = op.source_lips();
    const auto& lab = op.source_lip_labels();
    const Triangles& st = source.topology.triangles();
    for (const auto* line : {&tl.upper, &tl.lower}) {
      for (std::size_t k = line->size() / 4; k < 3 * line->size() / 4;
           k += std::max<std::size_t>(1, line->size() / 8)) {
        const int v = (*line)[k];
        const SurfacePoint& b = op.target_bindings()[v];
        std::cerr << (line == &tl.upper ? "U" : "L") << " t" << v << " label "
                  << op.target_lip_labels()[v] << " -> tri "
                  << b.triangle.value() << ":";
        for (int q = 0; q < 3; ++q) {
          const int sv = st(b.triangle.value(), q);
          const bool on_line =
              std::count(sl.upper.begin(), sl.upper.end(), sv) +
                  std::count(sl.lower.begin(), sl.lower.end(), sv) >
              0;
          std::cerr << " s" << sv << (on_line ? "*" : "") << "(" << lab[sv] << ", w "
                    << b.barycentric[q] << ")";
        }
        const Vertices m = op.ApplyMotion(motions[2]);
        const Vec3 sm = Evaluate(source.topology, motions[2], b);
        std::cerr << " | mouthClose+jawOpen motion: target " << m.row(v) << " source "
                  << sm.transpose() << "\n";
      }
    }
    std::cerr << "T[0] =\n" << op.transforms()[0] << "\n";
    for (int i = 0; i < c.source.size(); ++i) {
      std::cerr << "  " << c.source.landmarks[i].name << " "
                << c.source.landmarks[i].position.transpose() << " -> "
                << c.target.landmarks[i].position.transpose() << "\n";
    }
    std::cerr << "source lines " << sl.upper.size() << "/" << sl.lower.size()
              << " target " << tl.upper.size() << "/" << tl.lower.size()
              << "\n";
  }
  const clone::LipSeparation n0 =
      clone::MeasureLipSeparation(t.mesh.positions, op.target_lips());
  if (n0.valid) r["gap_neutral"] = n0.min;
  const clone::LipSeparation s0 =
      clone::MeasureLipSeparation(source.positions, op.source_lips());
  if (s0.valid) r["source_gap_neutral"] = {s0.min, s0.mean};
  for (std::size_t i = 0; i < motions.size(); ++i) {
    const Vertices moved = t.mesh.positions + op.ApplyMotion(motions[i]);
    json e;
    e["flipped"] = clone::CountFlippedTriangles(t.mesh.topology,
                                                t.mesh.positions, moved);
    {
      // What the clone job's repair does with this output (exclone clone
      // --flip-repair-rings 6): inverted triangles before / after, and the
      // triangles turned > 90° after it.
      Vertices repaired = moved;
      const FlipRepairResult fr = RepairInvertedTriangles(
          t.mesh.topology, t.mesh.positions,
          TriangleNormals(t.mesh.topology, t.mesh.positions), &repaired, 6);
      e["inverted"] = {fr.inverted_before, fr.inverted_after};
      e["flipped_after_repair"] =
          clone::CountFlippedTriangles(t.mesh.topology, t.mesh.positions, repaired);
    }
    if (std::getenv("CLONE_TARGETS_FLIPS")) {
      // The centroids (neutral) of the flipped triangles, on stderr.
      const Triangles& tt = t.mesh.topology.triangles();
      for (int f = 0; f < tt.rows(); ++f) {
        const Vec3 a = t.mesh.positions.row(tt(f, 0)), b = t.mesh.positions.row(tt(f, 1)),
                   c = t.mesh.positions.row(tt(f, 2));
        const Vec3 a2 = moved.row(tt(f, 0)), b2 = moved.row(tt(f, 1)), c2 = moved.row(tt(f, 2));
        if ((b - a).cross(c - a).dot((b2 - a2).cross(c2 - a2)) < 0) {
          std::cerr << t.name << " " << motion_names[i] << " flipped at "
                    << ((a + b + c) / 3).transpose() << "\n";
        }
      }
    }
    const clone::LipSeparation g =
        clone::MeasureLipSeparation(moved, op.target_lips());
    if (g.valid) {
      e["gap_min"] = g.min;
      e["gap_mean"] = g.mean;
    }
    const clone::LipSeparation sg = clone::MeasureLipSeparation(
        source.positions + motions[i], op.source_lips());
    if (sg.valid) e["source_gap_min"] = sg.min;
    r[motion_names[i]] = e;
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> names;
  clone::CloneOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--target" && i + 1 < argc) {
      names.push_back(argv[++i]);
    } else if (!Override(options, a)) {
      std::cerr << "clone_targets: unknown argument " << a << "\n";
      return 2;
    }
  }
  if (names.empty()) {
    names = {"builtin-human",   "builtin-big-ears", "builtin-wide-mouth",
             "builtin-long-snout", "makehuman",      "mediapipe",
             "suzanne",         "suzanne_original", "lee_perry_smith",
             "demosthenes"};
  }
  const fs::path ict = DataDir() / "faces/ict_facekit";
  if (!fs::exists(ict / "neutral.obj")) {
    std::cerr << "clone_targets: no ICT data under " << ict << "\n";
    return 1;
  }
  const Mesh source = ReadObj(ict / "neutral.obj");
  auto delta = [&](const std::string& e) {
    return Vertices(
        ReadObjPositions(ict / "expressions" / (e + ".obj"),
                         source.num_vertices()) -
        source.positions);
  };
  const Vertices jaw = delta("jawOpen");
  const std::vector<Vertices> motions = {jaw, delta("mouthSmile_L"),
                                         Vertices(jaw + delta("mouthClose"))};
  const std::vector<std::string> motion_names = {"jawOpen", "mouthSmile_L",
                                                 "mouthClose+jawOpen"};
  json out = json::array();
  for (const std::string& n : names) {
    Target t;
    if (!LoadTarget(n, &t)) {
      out.push_back({{"target", n}, {"skipped", "data not found"}});
      continue;
    }
    out.push_back(RunTarget(source, motions, motion_names, t, options));
    std::cerr << out.back().dump() << "\n";
  }
  std::cout << out.dump(1) << "\n";
  return 0;
}
