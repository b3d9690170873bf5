// The cloning operator: §2 of Noh & Neumann 2001 assembled once into a
// sparse matrix. The driver (CloneBuilder::Run) reads like the paper:
// correspondences, morph, projection, lip alignment, reverse projection,
// adjustment, assembly. Each phase lives in the file named after its section.
#include "exclone/clone/clone_operator.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>

#include <Eigen/QR>

#include "exclone/clone/boundary_correspondence.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/log.h"
#include "exclone/core/validation.h"

namespace exclone::clone {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

const char* KindName(LipLines::Kind k) {
  switch (k) {
    case LipLines::Kind::kDuplicated:
      return "duplicated";
    case LipLines::Kind::kOpenSlit:
      return "open_slit";
    default:
      return "none";
  }
}

void CheckMesh(const Mesh& mesh, const std::string& what) {
  if (mesh.topology.empty()) {
    throw InvalidInputError(what + " mesh has no faces");
  }
  if (mesh.positions.rows() != mesh.topology.num_vertices()) {
    throw InvalidInputError(what + " mesh: " +
                            std::to_string(mesh.positions.rows()) +
                            " positions for " +
                            std::to_string(mesh.topology.num_vertices()) +
                            " topology vertices");
  }
  for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
    if (!mesh.positions.row(i).allFinite()) {
      throw InvalidInputError(what + " mesh: vertex " + std::to_string(i) +
                              " is not finite (NaN or Inf)");
    }
  }
}

// Allowed triangles for points of lip label `side`: every triangle without
// a vertex of the other lip. (Restricting them to the labelled mouth region
// as well pinned points near the region's edge, e.g. under the nose, to
// that edge whenever the two meshes' regions differ in extent.)
std::vector<char> AllowedTriangles(const MeshTopology& topo,
                                   const std::vector<int>& labels, int side) {
  const Triangles& t = topo.triangles();
  std::vector<char> ok(t.rows(), 0);
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    bool other = false;
    for (int k = 0; k < 3; ++k) other |= labels[t(i, k)] == -side;
    ok[i] = !other;
  }
  return ok;
}

}  // namespace

bool CloneOptions::Check(std::string* why) const {
  std::string w;
  if (!morph.Check(&w)) {
    if (why) *why = "morph: " + w;
    return false;
  }
  if (!projection.Check(&w)) {
    if (why) *why = "projection: " + w;
    return false;
  }
  if (!boundary.Check(&w)) {
    if (why) *why = "boundary: " + w;
    return false;
  }
  if (!adjustment.Check(&w)) {
    if (why) *why = "adjustment: " + w;
    return false;
  }
  if (jacobian_smoothing_passes < 0) {
    if (why) *why = "jacobian_smoothing_passes must be >= 0";
    return false;
  }
  if (icp_iterations < 0 || icp_samples < 1) {
    if (why) *why = "icp_iterations must be >= 0 and icp_samples >= 1";
    return false;
  }
  if (lip_point_stride < 1) {
    if (why) *why = "lip_point_stride must be >= 1";
    return false;
  }
  if (!lips.Check(&w)) {
    if (why) *why = "lips: " + w;
    return false;
  }
  return true;
}

CloneOptions NaiveBaselineOptions() {
  CloneOptions o;
  o.morph.affine = true;
  o.morph.estimate_lambda = false;
  o.morph.lambda = 0.0;
  o.project_source = false;
  o.reverse = ReverseProjection::kClosestPoint;
  o.adjustment.adjust_direction = false;
  o.adjustment.adjust_magnitude = false;
  o.use_lip_contact_line = false;
  o.boundary_loop_points = false;
  o.icp_iterations = 0;
  return o;
}

CloneOptions PaperOptions() {
  CloneOptions o;
  o.morph = RbfMorphOptions{};  // pure multiquadrics, Hardy s_j, GCV λ
  o.project_source = true;
  o.reverse = ReverseProjection::kCylindrical;
  o.estimator = AdjustmentEstimator::kFramesAndBoxes;
  o.adjustment = MotionAdjustmentOptions{};
  o.use_lip_contact_line = true;
  o.lip_points_in_morph = true;
  o.boundary_loop_points = false;
  o.icp_iterations = 0;
  return o;
}

std::string CloneSummary::BriefReport() const {
  std::ostringstream os;
  os << "source " << num_source_vertices << " v, target " << num_target_vertices
     << " v, " << num_landmarks << " landmarks + " << num_lip_correspondences
     << " lip points\n"
     << "RBF lambda (x,y,z) = " << lambda.transpose()
     << ", GCV = " << gcv.transpose() << ", max landmark residual "
     << max_landmark_residual << "\n"
     << "projection: forward " << forward_ray_hits << " hits, "
     << forward_misses << " misses, " << forward_far_hits
     << " far; reverse " << reverse_ray_hits << " hits, " << reverse_misses
     << " misses, " << reverse_far_hits << " far\n"
     << "lips: source " << source_lips << ", target " << target_lips
     << ", flipped " << lip_flipped_before << " -> " << lip_flipped_after
     << " (" << lip_propagation_rings << " rings)\n"
     << "scale outliers replaced " << adjustment.num_outlier_factors
     << ", mean scale " << adjustment.mean_scale.transpose() << "\n"
     << "time " << seconds_total << " s (morph " << seconds_morph
     << ", projection " << seconds_projection << ", lips " << seconds_lips
     << ", validation " << seconds_validation << ", reverse " << seconds_reverse << ", adjustment "
     << seconds_adjustment << ", assembly " << seconds_assembly << ")\n";
  return os.str();
}

CloneOperator::Matrix AssembleCloneMatrix(
    const MeshTopology& source_topology,
    const std::vector<SurfacePoint>& target_bindings,
    const std::vector<Mat3>& transforms) {
  const int nt = static_cast<int>(target_bindings.size());
  const int ns = source_topology.num_vertices();
  const Triangles& tris = source_topology.triangles();
  // The CSR arrays are filled directly: row 3i+a holds, for each vertex v_k
  // of the bound triangle (sorted, weights of repeated vertices merged),
  // the three entries b_k·T_k(a, 0..2) (eqs 17–18).
  std::vector<int> outer(3 * static_cast<std::size_t>(nt) + 1, 0);
  std::vector<int> inner;
  std::vector<float> values;
  inner.reserve(27 * static_cast<std::size_t>(nt));
  values.reserve(27 * static_cast<std::size_t>(nt));
  for (int i = 0; i < nt; ++i) {
    const SurfacePoint& sp = target_bindings[i];
    std::array<std::pair<int, double>, 3> vb{};
    int count = 0;
    if (sp.triangle.is_valid()) {  // unbound vertices get no motion
      for (int k = 0; k < 3; ++k) {
        const int v = tris(sp.triangle.value(), k);
        const double b = sp.barycentric[k];
        if (b == 0.0) continue;
        bool merged = false;
        for (int q = 0; q < count; ++q) {
          if (vb[q].first == v) {
            vb[q].second += b;
            merged = true;
          }
        }
        if (!merged) vb[count++] = {v, b};
      }
      for (int x = 0; x < count; ++x) {  // at most 3: a bubble sort
        for (int y = x + 1; y < count; ++y) {
          if (vb[y].first < vb[x].first) std::swap(vb[x], vb[y]);
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      for (int q = 0; q < count; ++q) {
        const auto [v, b] = vb[q];
        for (int c = 0; c < 3; ++c) {
          inner.push_back(3 * v + c);
          values.push_back(static_cast<float>(b * transforms[v](a, c)));
        }
      }
      outer[3 * i + a + 1] = static_cast<int>(inner.size());
    }
  }
  return Eigen::Map<const CloneOperator::Matrix>(
      3 * nt, 3 * ns, static_cast<Eigen::Index>(inner.size()), outer.data(),
      inner.data(), values.data());
}

class CloneBuilder {
 public:
  CloneBuilder(const Mesh& source, const LandmarkSet& sl, const Mesh& target,
               const LandmarkSet& tl, const CloneOptions& o, CloneSummary* s)
      : source_(source), target_(target), sl_(sl), tl_(tl), o_(o), s_(*s) {}

  CloneOperator Run() {
    const auto start = Clock::now();
    Validate();
    FindLips();
    Morph();
    Project();
    AlignAndBind();
    Adjust();
    Assemble();
    s_.seconds_total = Seconds(start);
    return std::move(op_);
  }

 private:
  void Warn(const std::string& w) {
    s_.warnings.push_back(w);
    LogWarning(w);
  }

  void Validate() {
    std::string why;
    if (!o_.Check(&why)) throw InvalidInputError("clone options: " + why);
    CheckMesh(source_, "source");
    CheckMesh(target_, "target");
    pairs_ = MatchLandmarks(sl_, tl_);
    s_.num_landmarks = static_cast<int>(pairs_.names.size());
    s_.num_source_vertices = source_.num_vertices();
    s_.num_target_vertices = target_.num_vertices();
    const auto start = Clock::now();
    const ValidationReport report = ValidateMesh(target_.topology, target_.positions);
    s_.seconds_validation = Seconds(start);
    if (!report.non_manifold_edges.empty()) {
      Warn("target mesh has " + std::to_string(report.non_manifold_edges.size()) +
           " non-manifold edges");
    }
    if (!report.inconsistent_orientation_edges.empty()) {
      Warn("target mesh is not consistently oriented (" +
           std::to_string(report.inconsistent_orientation_edges.size()) +
           " edges)");
    }
    if (report.SeemsInward()) {
      Warn("target mesh seems oriented inward");
    }
  }

  std::optional<Vec3> Corner(const LandmarkSet& set, const std::string& name) {
    const int i = set.Find(name);
    if (i < 0) return std::nullopt;
    return set.landmarks[i].position;
  }

  void FindLips() {
    const auto start = Clock::now();
    if (o_.use_lip_contact_line) {
      op_.source_lips_ = FindLipLines(source_, Corner(sl_, o_.lip_corner_right),
                                      Corner(sl_, o_.lip_corner_left), o_.lips);
      op_.target_lips_ = FindLipLines(target_, Corner(tl_, o_.lip_corner_right),
                                      Corner(tl_, o_.lip_corner_left), o_.lips);
      if (op_.source_lips_.found() != op_.target_lips_.found()) {
        Warn(std::string("lip contact line found on the ") +
             (op_.source_lips_.found() ? "source" : "target") +
             " only: lip handling is off");
        op_.source_lips_ = LipLines{};
        op_.target_lips_ = LipLines{};
      }
    }
    s_.source_lips = KindName(op_.source_lips_.kind);
    s_.target_lips = KindName(op_.target_lips_.kind);
    op_.source_labels_ = LabelLipRegions(source_, op_.source_lips_, o_.lips);
    op_.target_labels_ = LabelLipRegions(target_, op_.target_lips_, o_.lips);
    s_.seconds_lips += Seconds(start);
  }

  // Landmarks plus the lip lines matched by arc length (eq. 19).
  void Morph() {
    const auto start = Clock::now();
    std::vector<Vec3> src, dst;
    std::vector<std::string> names = pairs_.names;
    for (int i = 0; i < pairs_.source.rows(); ++i) {
      src.push_back(pairs_.source.row(i).transpose());
      dst.push_back(pairs_.target.row(i).transpose());
    }
    const LipLines& sl = op_.source_lips_;
    const LipLines& tl = op_.target_lips_;
    if (sl.found() && tl.found() && o_.lip_points_in_morph) {
      const Box3 box = BoundingBox(source_.positions);
      const double eps = 1e-6 * box.diagonal().norm();
      auto add = [&](int v, const Vec3& c, const std::string& name) {
        const Vec3 p = source_.positions.row(v).transpose();
        for (const Vec3& q : src) {
          if ((q - p).norm() <= eps) return;  // already a centre
        }
        src.push_back(p);
        dst.push_back(c);
        names.push_back(name);
        ++s_.num_lip_correspondences;
      };
      const Vertices& tp = target_.positions;
      const bool merged = sl.kind == LipLines::Kind::kDuplicated;
      const std::size_t stride = static_cast<std::size_t>(o_.lip_point_stride);
      for (std::size_t i = 0; i < sl.upper.size(); i += stride) {
        Vec3 c = PointAtParameter(tp, tl.upper, tl.upper_param, sl.upper_param[i]);
        if (merged) {
          // One contact line on the source: the middle of the target's lips.
          c = 0.5 * (c + PointAtParameter(tp, tl.lower, tl.lower_param,
                                          sl.upper_param[i]));
        }
        add(sl.upper[i], c, "lip_upper_" + std::to_string(i));
      }
      if (!merged) {
        for (std::size_t i = 0; i < sl.lower.size(); i += stride) {
          add(sl.lower[i],
              PointAtParameter(tp, tl.lower, tl.lower_param, sl.lower_param[i]),
              "lip_lower_" + std::to_string(i));
        }
      }
    }
    Vertices S(src.size(), 3), D(dst.size(), 3);
    for (std::size_t i = 0; i < src.size(); ++i) {
      S.row(i) = src[i].transpose();
      D.row(i) = dst[i].transpose();
    }
    RbfMorphSummary ms;
    morph_ = RbfMorph::Fit(S, D, o_.morph, &ms, names);
    if (o_.boundary_loop_points) AddBoundaryLoops(&S, &D, &names, &ms);
    const RbfMorph& morph = morph_;
    s_.lambda = ms.lambda;
    s_.gcv = ms.gcv;
    s_.gcv_iterations = ms.iterations;
    s_.max_landmark_residual = ms.max_landmark_residual;
    if (o_.icp_iterations > 0) RefineByClosestPoints(S, D, names);
    morphed_ = morph.Apply(source_.positions);
    if (!morphed_.allFinite()) {
      throw SolverError("RBF morph produced non-finite positions");
    }
    s_.seconds_morph = Seconds(start);
  }

  // Points along matched boundary loops (neck cut, eye openings, an open
  // slit not already paired as lip lines) become extra centres; refit.
  void AddBoundaryLoops(Vertices* S, Vertices* D, std::vector<std::string>* names,
                        RbfMorphSummary* ms) {
    std::vector<char> skip(source_.num_vertices(), 0);
    if (o_.lip_points_in_morph && op_.source_lips_.found()) {
      for (int v : op_.source_lips_.upper) skip[v] = 1;
      for (int v : op_.source_lips_.lower) skip[v] = 1;
    }
    const BoundaryPairs bp =
        MatchBoundaryLoops(source_, morph_.Apply(source_.positions), target_,
                           skip, *S, o_.boundary);
    s_.num_boundary_loops = bp.loops_matched;
    s_.num_boundary_correspondences = static_cast<int>(bp.source.rows());
    if (bp.source.rows() == 0) return;
    const Eigen::Index n = S->rows(), k = bp.source.rows();
    Vertices S2(n + k, 3), D2(n + k, 3);
    S2 << *S, bp.source;
    D2 << *D, bp.target;
    *S = std::move(S2);
    *D = std::move(D2);
    names->insert(names->end(), bp.names.begin(), bp.names.end());
    morph_ = RbfMorph::Fit(*S, *D, o_.morph, ms, *names);
  }

  // Non-rigid ICP: farthest-point samples of the source (seeded by the
  // landmark centres, so samples fill the gaps between them) pulled onto
  // their closest target points, refitted with the landmarks.
  void RefineByClosestPoints(const Vertices& S, const Vertices& D,
                             const std::vector<std::string>& names) {
    const Vertices& P = source_.positions;
    const int n = static_cast<int>(P.rows());
    const int k = std::min(o_.icp_samples, n);
    Eigen::VectorXd d2(n);
    for (int v = 0; v < n; ++v) {
      d2(v) = (S.rowwise() - P.row(v)).rowwise().squaredNorm().minCoeff();
    }
    // Samples stop short of the existing centres (and of duplicated
    // vertices): two centres closer than this make the system singular.
    const double min_gap = 1e-3 * BoundingBox(P).diagonal().norm();
    std::vector<int> samples;
    for (int i = 0; i < k; ++i) {
      int best = 0;
      if (d2.maxCoeff(&best) <= min_gap * min_gap) break;
      samples.push_back(best);
      d2 = d2.cwiseMin((P.rowwise() - P.row(best)).rowwise().squaredNorm());
    }
    const int m = static_cast<int>(samples.size());
    const AabbTree tree(target_.topology, target_.positions);
    Vertices S2(S.rows() + m, 3), D2(S.rows() + m, 3);
    S2.topRows(S.rows()) = S;
    D2.topRows(S.rows()) = D;
    std::vector<std::string> names2 = names;
    for (int i = 0; i < m; ++i) {
      S2.row(S.rows() + i) = P.row(samples[i]);
      if (!names2.empty()) names2.push_back("icp_" + std::to_string(i));
    }
    const Vertices normals = o_.icp_point_to_plane
                                 ? VertexNormals(target_.topology, target_.positions)
                                 : Vertices();
    const Triangles& tt = target_.topology.triangles();
    for (int it = 0; it < o_.icp_iterations; ++it) {
      for (int i = 0; i < m; ++i) {
        const Vec3 q = morph_.Apply(Vec3(P.row(samples[i]).transpose()));
        const auto hit = tree.ClosestPoint(q);
        Vec3 goal = hit ? hit->point : q;
        if (hit && o_.icp_point_to_plane) {
          // Move only along the target's (interpolated) normal: the
          // tangential position stays the smooth morph's, instead of the
          // closest point's, which jumps across facets.
          Vec3 nrm = Vec3::Zero();
          for (int k = 0; k < 3; ++k) {
            nrm += hit->barycentric[k] *
                   normals.row(tt(hit->triangle.value(), k)).transpose();
          }
          if (nrm.norm() > 0) {
            nrm.normalize();
            goal = q + (hit->point - q).dot(nrm) * nrm;
          }
        }
        D2.row(S.rows() + i) = goal.transpose();
      }
      // Samples whose goal coincides with another centre's target (several
      // samples snap to one mouth-corner vertex) would make the system
      // singular: keep the first of each.
      const double target_gap = 1e-3 * BoundingBox(target_.positions).diagonal().norm();
      std::vector<Eigen::Index> keep;
      for (Eigen::Index r = 0; r < S2.rows(); ++r) {
        bool clash = false;
        if (r >= S.rows()) {
          for (Eigen::Index q : keep) {
            if ((D2.row(q) - D2.row(r)).norm() < target_gap) {
              clash = true;
              break;
            }
          }
        }
        if (!clash) keep.push_back(r);
      }
      Vertices S3(keep.size(), 3), D3(keep.size(), 3);
      std::vector<std::string> names3;
      for (std::size_t r = 0; r < keep.size(); ++r) {
        S3.row(r) = S2.row(keep[r]);
        D3.row(r) = D2.row(keep[r]);
        if (!names2.empty()) names3.push_back(names2[keep[r]]);
      }
      RbfMorphSummary ms;
      morph_ = RbfMorph::Fit(S3, D3, o_.morph, &ms, names3);
      s_.lambda = ms.lambda;
      s_.gcv = ms.gcv;
      s_.gcv_iterations = ms.iterations;
    }
  }

  // Projects the points with lip labels onto the surface, each lip side on
  // its own restricted surface.
  ProjectionResult ProjectBySide(const Vertices& points,
                                 const std::vector<int>& point_labels,
                                 const MeshTopology& onto_topo,
                                 const Vertices& onto_pos,
                                 const std::vector<int>& onto_labels,
                                 bool closest_only) {
    CylindricalProjectionOptions po = o_.projection;
    ProjectionAxis axis = MakeAxis(po, target_.positions);
    if (closest_only) {
      // A zero-length radial ray never hits: every point takes its closest
      // point. Done by putting the axis through each point is not possible,
      // so ask for the closest point directly.
      po.max_hit_distance_ratio = 1.0;
      po.max_hit_distance_floor = 0.0;
    }
    std::vector<int> groups[3];
    for (int i = 0; i < points.rows(); ++i) groups[point_labels[i] + 1].push_back(i);
    ProjectionResult all;
    all.points.resize(points.rows());
    all.positions = points;
    for (int side = -1; side <= 1; ++side) {
      const std::vector<int>& which = groups[side + 1];
      if (which.empty()) continue;
      const bool restrict = side != 0;
      const ProjectionSurface surface(
          onto_topo, onto_pos,
          restrict ? AllowedTriangles(onto_topo, onto_labels, side)
                   : std::vector<char>{});
      ProjectionResult r = ProjectCylindrical(points, which, surface, axis, po);
      for (int i : which) {
        all.points[i] = r.points[i];
        all.positions.row(i) = r.positions.row(i);
      }
      all.num_ray_hits += r.num_ray_hits;
      all.num_misses += r.num_misses;
      all.num_far_hits += r.num_far_hits;
    }
    if (closest_only) {
      // The closest point is the method here, not a fallback: no misses.
      all.num_far_hits = 0;
      all.num_ray_hits = 0;
      all.num_misses = 0;
    }
    return all;
  }

  void Project() {
    const auto start = Clock::now();
    if (o_.project_source) {
      const ProjectionResult r =
          ProjectBySide(morphed_, op_.source_labels_, target_.topology,
                        target_.positions, op_.target_labels_, false);
      op_.deformed_source_ = r.positions;
      s_.forward_ray_hits = r.num_ray_hits;
      s_.forward_misses = r.num_misses;
      s_.forward_far_hits = r.num_far_hits;
      if (r.num_misses > 0) {
        Warn(std::to_string(r.num_misses) +
             " morphed source vertices: projection ray missed the target, "
             "closest point used");
      }
    } else {
      op_.deformed_source_ = morphed_;
    }
    s_.seconds_projection = Seconds(start);
  }

  void AlignAndBind() {
    auto start = Clock::now();
    LipAlignmentSummary las;
    Mesh deformed{source_.topology, op_.deformed_source_};
    const Vertices aligned =
        AlignLipLines(target_, op_.target_lips_, op_.deformed_source_,
                      op_.source_lips_, o_.lips, &las);
    s_.lip_flipped_before = las.flipped_before;
    s_.lip_flipped_after = las.flipped_after;
    s_.lip_propagation_rings = las.rings;
    if (las.flipped_after > 0) {
      Warn(std::to_string(las.flipped_after) +
           " target triangles stay flipped by the temporary lip alignment");
    }
    s_.seconds_lips += Seconds(start);
    start = Clock::now();
    const ProjectionResult r = ProjectBySide(
        aligned, op_.target_labels_, source_.topology, op_.deformed_source_,
        op_.source_labels_, o_.reverse == ReverseProjection::kClosestPoint);
    op_.bindings_ = r.points;
    s_.reverse_ray_hits = r.num_ray_hits;
    s_.reverse_misses = r.num_misses;
    s_.reverse_far_hits = r.num_far_hits;
    s_.seconds_reverse = Seconds(start);
  }

  void Adjust() {
    const auto start = Clock::now();
    std::vector<std::vector<int>> shared;
    for (const auto& g : DuplicateVertexGroups(source_.positions,
                                               o_.lips.duplicate_tolerance)) {
      std::vector<int> ids;
      for (VertexId v : g) ids.push_back(v.value());
      shared.push_back(ids);
    }
    if (o_.estimator != AdjustmentEstimator::kFramesAndBoxes) {
      const int n = source_.num_vertices();
      op_.transforms_.assign(n, Mat3::Identity());
      std::vector<Mat3> J(n);
      if (o_.estimator == AdjustmentEstimator::kGlobalAffine) {
        // Least squares [A | t] over the landmark pairs.
        const int m = static_cast<int>(pairs_.source.rows());
        Eigen::MatrixXd P(m, 4);
        P.col(0).setOnes();
        P.rightCols(3) = pairs_.source;
        const Eigen::MatrixXd X = P.colPivHouseholderQr().solve(
            Eigen::MatrixXd(pairs_.target));
        const Mat3 A = X.bottomRows(3).transpose();
        std::fill(J.begin(), J.end(), A);
      } else {
        for (int v = 0; v < n; ++v) {
          J[v] = morph_.Jacobian(source_.positions.row(v).transpose());
        }
      }
      for (int pass = 0; pass < o_.jacobian_smoothing_passes; ++pass) {
        std::vector<Mat3> next = J;
        for (int v = 0; v < n; ++v) {
          const IndexRange ring = source_.topology.VertexNeighbors(VertexId(v));
          for (int u : ring) next[v] += J[u];
          next[v] /= static_cast<double>(ring.size() + 1);
        }
        J.swap(next);
      }
      for (int v = 0; v < n; ++v) {
        Mat3 stretch;
        const Mat3 R = PolarRotation(J[v], &stretch);
        Mat3 T = Mat3::Identity();
        if (o_.adjustment.adjust_magnitude) T = stretch;
        if (o_.adjustment.adjust_direction) T = T * R;
        op_.transforms_[v] = T;
      }
      // Duplicates share the first member's transform (they coincide, so
      // the Jacobian is the same anyway).
      for (const auto& g : shared) {
        for (int v : g) op_.transforms_[v] = op_.transforms_[g.front()];
      }
    } else {
      op_.transforms_ =
          ComputeMotionTransforms(source_.topology, source_.positions,
                                  op_.deformed_source_, shared, o_.adjustment,
                                  &s_.adjustment);
    }
    s_.seconds_adjustment = Seconds(start);
  }

  void Assemble() {
    const auto start = Clock::now();
    op_.matrix_ = AssembleCloneMatrix(source_.topology, op_.bindings_,
                                      op_.transforms_);
    op_.source_neutral_ = source_.positions;
    op_.target_neutral_ = target_.positions;
    s_.nonzeros = static_cast<std::size_t>(op_.matrix_.nonZeros());
    s_.seconds_assembly = Seconds(start);
  }

  const Mesh& source_;
  const Mesh& target_;
  const LandmarkSet& sl_;
  const LandmarkSet& tl_;
  const CloneOptions& o_;
  CloneSummary& s_;
  LandmarkPairs pairs_;
  RbfMorph morph_;
  Vertices morphed_;
  CloneOperator op_;
};

CloneOperator CloneOperator::Build(const Mesh& source,
                                   const LandmarkSet& source_landmarks,
                                   const Mesh& target,
                                   const LandmarkSet& target_landmarks,
                                   const CloneOptions& options,
                                   CloneSummary* summary) {
  CloneSummary local;
  CloneSummary* s = summary ? summary : &local;
  *s = CloneSummary{};
  return CloneBuilder(source, source_landmarks, target, target_landmarks,
                      options, s)
      .Run();
}

Vertices CloneOperator::ApplyMotion(const Vertices& source_motion) const {
  if (source_motion.rows() != num_source_vertices()) {
    throw InvalidInputError("clone operator: motion has " +
                            std::to_string(source_motion.rows()) +
                            " vertices, the source has " +
                            std::to_string(num_source_vertices()));
  }
  const Eigen::VectorXf x =
      Eigen::Map<const Eigen::VectorXd>(source_motion.data(),
                                        source_motion.size())
          .cast<float>();
  Eigen::VectorXf y(3 * num_target_vertices());
  Apply(x.data(), y.data());
  Vertices out(num_target_vertices(), 3);
  Eigen::Map<Eigen::VectorXd>(out.data(), out.size()) = y.cast<double>();
  return out;
}

void CloneOperator::Apply(const float* source_motion,
                          float* target_motion) const {
  const Eigen::Map<const Eigen::VectorXf> x(source_motion, matrix_.cols());
  Eigen::Map<Eigen::VectorXf> y(target_motion, matrix_.rows());
  y.noalias() = matrix_ * x;
}

Animation CloneOperator::ApplyAnimation(const Animation& source) const {
  if (source.num_vertices() != num_source_vertices()) {
    throw InvalidInputError("clone operator: the animation has " +
                            std::to_string(source.num_vertices()) +
                            " vertices per frame, the source mesh " +
                            std::to_string(num_source_vertices()));
  }
  Animation out;
  out.frame_rate = source.frame_rate;
  out.start_frame = source.start_frame;
  out.frames.setZero(source.num_frames(), 3 * num_target_vertices());
  const Eigen::VectorXf s0 =
      Eigen::Map<const Eigen::VectorXd>(source_neutral_.data(),
                                        source_neutral_.size())
          .cast<float>();
  const Eigen::VectorXf t0 =
      Eigen::Map<const Eigen::VectorXd>(target_neutral_.data(),
                                        target_neutral_.size())
          .cast<float>();
  Eigen::VectorXf motion(s0.size()), result(t0.size());
  for (int f = 0; f < source.num_frames(); ++f) {
    motion = source.frames.row(f).transpose() - s0;
    Apply(motion.data(), result.data());
    out.frames.row(f) = (t0 + result).transpose();
  }
  return out;
}

namespace {
constexpr char kMagic[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P', '1'};

template <typename T>
void Put(std::ostream& os, const T& v) {
  os.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
void PutArray(std::ostream& os, const T* p, std::size_t n) {
  os.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
}

class Reader {
 public:
  Reader(std::string data, std::string name)
      : data_(std::move(data)), name_(std::move(name)) {}
  template <typename T>
  void Get(T* out, std::size_t n = 1) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes / sizeof(T) != n || pos_ + bytes > data_.size()) {
      throw IoError(name_ + ": truncated at byte " + std::to_string(pos_) +
                    " (file has " + std::to_string(data_.size()) + " bytes)");
    }
    std::memcpy(out, data_.data() + pos_, bytes);
    pos_ += bytes;
  }
  std::size_t pos() const { return pos_; }
  std::size_t size() const { return data_.size(); }

 private:
  std::string data_;
  std::string name_;
  std::size_t pos_ = 0;
};
}  // namespace

void CloneOperator::Save(const std::filesystem::path& path) const {
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(kMagic, sizeof(kMagic));
    const std::int32_t ns = num_source_vertices(), nt = num_target_vertices();
    const std::int64_t nnz = matrix_.nonZeros();
    Put(os, ns);
    Put(os, nt);
    Put(os, nnz);
    PutArray(os, matrix_.outerIndexPtr(), static_cast<std::size_t>(matrix_.rows()) + 1);
    PutArray(os, matrix_.innerIndexPtr(), static_cast<std::size_t>(nnz));
    PutArray(os, matrix_.valuePtr(), static_cast<std::size_t>(nnz));
    PutArray(os, source_neutral_.data(), static_cast<std::size_t>(source_neutral_.size()));
    PutArray(os, target_neutral_.data(), static_cast<std::size_t>(target_neutral_.size()));
  });
}

CloneOperator CloneOperator::Load(const std::filesystem::path& path) {
  const std::string name = path.string();
  Reader r(ReadFileToString(path), name);
  char magic[sizeof(kMagic)];
  r.Get(magic, sizeof(kMagic));
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    throw IoError(name + ": not an exclone clone operator (bad magic at byte 0)");
  }
  std::int32_t ns = 0, nt = 0;
  std::int64_t nnz = 0;
  r.Get(&ns);
  r.Get(&nt);
  r.Get(&nnz);
  if (ns <= 0 || nt <= 0 || nnz < 0 || nnz > 27LL * nt ||
      (3LL * nt + 1) * 4 + nnz * 8 + (ns + nt) * 24LL > static_cast<long long>(r.size())) {
    throw IoError(name + ": inconsistent sizes in the header (source " +
                  std::to_string(ns) + ", target " + std::to_string(nt) +
                  " vertices, " + std::to_string(nnz) + " non-zeros)");
  }
  std::vector<int> outer(3 * static_cast<std::size_t>(nt) + 1);
  std::vector<int> inner(static_cast<std::size_t>(nnz));
  std::vector<float> values(static_cast<std::size_t>(nnz));
  r.Get(outer.data(), outer.size());
  r.Get(inner.data(), inner.size());
  r.Get(values.data(), values.size());
  if (outer.front() != 0 || outer.back() != nnz) {
    throw IoError(name + ": corrupt row index");
  }
  for (std::size_t i = 1; i < outer.size(); ++i) {
    if (outer[i] < outer[i - 1]) throw IoError(name + ": corrupt row index");
  }
  for (std::size_t k = 0; k < inner.size(); ++k) {
    if (inner[k] < 0 || inner[k] >= 3 * ns) {
      throw IoError(name + ": column index out of range at entry " +
                    std::to_string(k));
    }
    if (!std::isfinite(values[k])) {
      throw IoError(name + ": non-finite value at entry " + std::to_string(k));
    }
  }
  CloneOperator op;
  op.source_neutral_.resize(ns, 3);
  op.target_neutral_.resize(nt, 3);
  r.Get(op.source_neutral_.data(), static_cast<std::size_t>(op.source_neutral_.size()));
  r.Get(op.target_neutral_.data(), static_cast<std::size_t>(op.target_neutral_.size()));
  if (r.pos() != r.size()) {
    throw IoError(name + ": " + std::to_string(r.size() - r.pos()) +
                  " unexpected trailing bytes");
  }
  op.matrix_ = Eigen::Map<const Matrix>(3 * nt, 3 * ns, nnz, outer.data(),
                                        inner.data(), values.data());
  return op;
}

}  // namespace exclone::clone
