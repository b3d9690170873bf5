// Automatic marker binding (see binding.h). The driver reads as the issue
// states it: neutral frame → rigid set → neutral cloud → robust similarity
// ICP onto the surface → closest-point binding → report.
#include "exclone/solve/binding.h"

#include "exclone/core/mesh_parts.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>
#include <thread>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "exclone/core/aabb_tree.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/solve/stabilisation.h"
#include "recording_units.h"

namespace exclone::solve {

bool BindingOptions::Check(std::string* why) const {
  if (!(rigid_tolerance_mm > 0) || icp_iterations < 1 ||
      !(icp_robust_fraction > 0) || !(far_distance_mm > 0)) {
    if (why) {
      *why = "rigid_tolerance_mm, icp_robust_fraction, far_distance_mm must "
             "be > 0 and icp_iterations >= 1";
    }
    return false;
  }
  return true;
}

namespace {

// --- rigid set ---------------------------------------------------------

// Standard deviation of the distance between markers a and b over the
// frames where both are seen (inf with fewer than 2 such frames).
double DistanceSpread(const MarkerSequence& s, MarkerId a, MarkerId b) {
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int f = 0; f < s.num_frames(); ++f) {
    if (!s.IsValid(f, a) || !s.IsValid(f, b)) continue;
    const double d = (s.Position(f, a) - s.Position(f, b)).norm();
    sum += d;
    sum2 += d * d;
    ++n;
  }
  if (n < 2) return std::numeric_limits<double>::infinity();
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

// --- alignment ---------------------------------------------------------

struct Target {
  AabbTree tree;
  MeshTopology sub;               // triangles we may bind to
  std::vector<int> to_full;       // sub triangle → full triangle id
  Vertices normals;               // per sub triangle
  Vertices points;                // vertices of the region (for PCA)
};

Target MakeTarget(const Mesh& source, const std::vector<int>& allowed,
                  std::string* note) {
  Target t;
  const Triangles& tris = source.topology.triangles();
  std::vector<char> ok(source.num_vertices(), allowed.empty() ? 1 : 0);
  if (allowed.empty()) {
    // A source of several parts (a head with eyeballs, teeth): markers sit
    // on the skin, the largest part.
    const std::vector<std::vector<int>> parts = MeshParts(source.topology);
    if (parts.size() > 1) {
      std::fill(ok.begin(), ok.end(), 0);
      for (int v : parts.front()) ok[v] = 1;
      *note = "source mesh has " + std::to_string(parts.size()) +
              " separate parts: markers are bound to the largest (" +
              std::to_string(parts.front().size()) + " vertices)";
    }
  }
  for (int v : allowed) {
    if (v < 0 || v >= source.num_vertices()) {
      throw InvalidInputError("binding: allowed vertex " + std::to_string(v) +
                              " out of range");
    }
    ok[v] = 1;
  }
  std::vector<int> keep;
  for (int i = 0; i < tris.rows(); ++i) {
    if (ok[tris(i, 0)] && ok[tris(i, 1)] && ok[tris(i, 2)]) keep.push_back(i);
  }
  if (keep.empty()) throw InvalidInputError("binding: no triangle to bind to");
  Triangles sub(keep.size(), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) sub.row(k) = tris.row(keep[k]);
  t.sub = MeshTopology::FromTriangles(source.num_vertices(), sub);
  t.to_full = keep;
  t.tree = AabbTree(t.sub, source.positions);
  t.normals = TriangleNormals(t.sub, source.positions);
  std::vector<int> used;
  for (int v = 0; v < source.num_vertices(); ++v) {
    if (ok[v] && !t.sub.VertexFaces(VertexId(v)).empty()) used.push_back(v);
  }
  t.points.resize(used.size(), 3);
  for (std::size_t k = 0; k < used.size(); ++k) {
    t.points.row(k) = source.positions.row(used[k]);
  }
  return t;
}

struct IcpResult {
  Sim3 source_from_capture;
  double score = std::numeric_limits<double>::infinity();
  double rms_mm = 0;
};

// Robust similarity ICP: closest points, Huber weights, weighted Umeyama.
// The residual is measured in capture units (distance / scale) so that
// shrinking the cloud does not look like a better fit.
IcpResult RunIcp(const Vertices& cloud, const Target& target, Sim3 init,
                 int iterations, double huber_mm) {
  const int n = static_cast<int>(cloud.rows());
  Vertices moved(n, 3), closest(n, 3);
  Eigen::VectorXd w(n), dist(n);
  Eigen::VectorXi tri(n);
  Sim3 T = init;
  auto correspond = [&]() {
    for (int i = 0; i < n; ++i) {
      const Vec3 p = T.Apply(Vec3(cloud.row(i).transpose()));
      const auto hit = target.tree.ClosestPoint(p);
      closest.row(i) = hit->point.transpose();
      tri[i] = hit->triangle.value();
      dist[i] = std::sqrt(hit->squared_distance) / T.scale;  // capture units
      w[i] = dist[i] <= huber_mm ? 1.0 : huber_mm / dist[i];
    }
  };
  for (int it = 0; it < iterations; ++it) {
    correspond();
    Sim3 next;
    try {
      next = FitSimilarity(cloud, closest, w, true);
    } catch (const InvalidInputError&) {
      break;
    }
    const double change = (next.Matrix() - T.Matrix()).norm();
    T = next;
    if (change < 1e-9 * std::max(1.0, T.translation.norm())) break;
  }
  correspond();
  IcpResult r;
  r.source_from_capture = T;
  double loss = 0, sum2 = 0;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    const double d = dist[i];
    loss += d <= huber_mm ? 0.5 * d * d : huber_mm * (d - 0.5 * huber_mm);
    sum2 += d * d;
    // Markers sit on the skin: a marker well behind the surface suggests a
    // flipped or upside-down alignment.
    const Vec3 p = T.Apply(Vec3(cloud.row(i).transpose()));
    const double side = (p - closest.row(i).transpose()).dot(
        target.normals.row(tri[i]).transpose());
    if (side < -0.5 * huber_mm * T.scale) ++inside;
  }
  r.rms_mm = std::sqrt(sum2 / n);
  r.score = loss / n + huber_mm * huber_mm * static_cast<double>(inside) / n;
  // A degenerate fit (scale → 0) is no candidate; and the starts are
  // sorted by score, which needs a strict weak order (no NaN).
  if (!std::isfinite(r.score)) r.score = std::numeric_limits<double>::infinity();
  return r;
}

// The binding's multi-start search: every start runs kCoarseIterations ICP
// steps; the kRefinedStarts best then run to convergence.
constexpr int kCoarseIterations = 8;
constexpr std::size_t kRefinedStarts = 24;
constexpr int kPolishFactor = 5;

// The 24 proper rotations that map coordinate axes onto coordinate axes.
std::vector<Mat3> AxisRotations() {
  std::vector<Mat3> out;
  const std::array<std::array<int, 3>, 6> perms = {
      {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Mat3 R = Mat3::Zero();
      for (int r = 0; r < 3; ++r) R(r, p[r]) = (signs >> r & 1) ? -1.0 : 1.0;
      if (R.determinant() > 0) out.push_back(R);
    }
  }
  return out;
}

Mat3 PrincipalAxes(const Vertices& pts) {
  const Eigen::RowVector3d c = pts.colwise().mean();
  const Eigen::MatrixXd X = pts.rowwise() - c;
  Eigen::SelfAdjointEigenSolver<Mat3> eig(X.transpose() * X);
  Mat3 E = eig.eigenvectors();
  if (E.determinant() < 0) E.col(0) *= -1;
  return E;
}

// A detected rigid set whose RMS radius is below this fraction of the face
// markers' is reported (Facial-Sing's head band: 1.55; without it, three
// markers around the nose: 0.39).
constexpr double kMinRigidSpread = 0.5;

double RmsRadius(const Vertices& pts) {
  const Eigen::RowVector3d c = pts.colwise().mean();
  return std::sqrt((pts.rowwise() - c).rowwise().squaredNorm().mean());
}

// RMS radius of the markers about their centroid in the frame where most
// are seen (0 when no frame has 3).
double RecordingRadius(const MarkerSequence& s) {
  int best_frame = -1, best_count = 2;
  for (int f = 0; f < s.num_frames(); ++f) {
    int c = 0;
    for (int i = 0; i < s.num_markers(); ++i) {
      c += s.IsValid(f, MarkerId(i)) && s.Position(f, MarkerId(i)).allFinite();
    }
    if (c > best_count) best_count = c, best_frame = f;
  }
  if (best_frame < 0) return 0.0;
  Vertices pts(best_count, 3);
  int k = 0;
  for (int i = 0; i < s.num_markers(); ++i) {
    const Vec3 p = s.Position(best_frame, MarkerId(i));
    if (s.IsValid(best_frame, MarkerId(i)) && p.allFinite()) pts.row(k++) = p.transpose();
  }
  return RmsRadius(pts);
}

// mm per recorded unit from the markers' RMS radius: 1000 below 2 units
// (metres), 10 below 20 (cm), else 1 (mm, as the readers deliver).
double MmPerUnit(double r) {
  if (!(r > 0)) return 1.0;
  if (r < 2.0) return 1000.0;
  if (r < 20.0) return 10.0;
  return 1.0;
}

std::string NearestUnit(double mesh_units_per_mm, double* relative) {
  // mesh units per mm: mm → 1, cm → 0.1, dm → 0.01 (MakeHuman), m → 0.001.
  const std::array<std::pair<const char*, double>, 4> units = {
      {{"mm", 1.0}, {"cm", 0.1}, {"dm", 0.01}, {"m", 0.001}}};
  double best = std::numeric_limits<double>::infinity();
  std::string name = "mm";
  for (const auto& [u, k] : units) {
    const double e = std::abs(std::log(mesh_units_per_mm / k));
    if (e < best) {
      best = e;
      name = u;
      *relative = mesh_units_per_mm / k;
    }
  }
  return name;
}

}  // namespace

std::vector<MarkerId> FindRigidMarkers(const MarkerSequence& s,
                                       double tolerance_mm) {
  const int m = s.num_markers();
  std::vector<int> usable;
  for (int i = 0; i < m; ++i) {
    if (s.ValidCount(MarkerId(i)) * 2 >= s.num_frames() && s.num_frames() > 1) {
      usable.push_back(i);
    }
  }
  const int n = static_cast<int>(usable.size());
  Eigen::MatrixXd spread = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      spread(a, b) = spread(b, a) =
          DistanceSpread(s, MarkerId(usable[a]), MarkerId(usable[b]));
    }
  }
  // Greedy growth from every seed: add the marker whose worst spread to the
  // group is smallest while it stays within tolerance; keep the largest
  // group (ties: the smallest worst spread).
  std::vector<int> best;
  double best_worst = std::numeric_limits<double>::infinity();
  for (int seed = 0; seed < n; ++seed) {
    std::vector<int> group = {seed};
    double worst_all = 0;
    while (true) {
      int pick = -1;
      double pick_worst = tolerance_mm;
      for (int c = 0; c < n; ++c) {
        if (std::find(group.begin(), group.end(), c) != group.end()) continue;
        double worst = 0;
        for (int g : group) worst = std::max(worst, spread(c, g));
        if (worst <= pick_worst) {
          pick_worst = worst;
          pick = c;
        }
      }
      if (pick < 0) break;
      group.push_back(pick);
      worst_all = std::max(worst_all, pick_worst);
    }
    if (group.size() > best.size() ||
        (group.size() == best.size() && worst_all < best_worst)) {
      best = group;
      best_worst = worst_all;
    }
  }
  std::vector<MarkerId> out;
  if (best.size() < 3) return out;
  for (int g : best) out.push_back(MarkerId(usable[g]));
  std::sort(out.begin(), out.end());
  return out;
}

int FindNeutralFrame(const MarkerSequence& s, const std::vector<MarkerId>& rigid) {
  const int nf = s.num_frames();
  const int m = s.num_markers();
  if (nf == 0) throw InvalidInputError("neutral frame: empty recording");
  std::vector<char> is_rigid(m, 0);
  for (MarkerId r : rigid) is_rigid[r.value()] = 1;
  // Head-frame positions (rigid reference: the frame with most rigid
  // markers visible) — the same for every candidate, so one pass suffices.
  std::vector<Vertices> in_head(nf, Vertices::Constant(
      m, 3, std::numeric_limits<double>::quiet_NaN()));
  if (rigid.size() >= 3) {
    int ref = 0, ref_count = -1;
    for (int f = 0; f < nf; ++f) {
      int c = 0;
      for (MarkerId r : rigid) c += s.IsValid(f, r);
      if (c > ref_count) {
        ref_count = c;
        ref = f;
      }
    }
    const PoseTrack track = EstimateHeadPoses(s, rigid, ref);
    for (int f = 0; f < nf; ++f) {
      if (!track.poses[f].valid) continue;
      const Rigid3 head_from_capture = track.poses[f].capture_from_head.Inverse();
      for (int i = 0; i < m; ++i) {
        if (s.IsValid(f, MarkerId(i))) {
          in_head[f].row(i) =
              head_from_capture.Apply(s.Position(f, MarkerId(i))).transpose();
        }
      }
    }
  } else {
    for (int f = 0; f < nf; ++f) {
      for (int i = 0; i < m; ++i) {
        if (s.IsValid(f, MarkerId(i))) {
          in_head[f].row(i) = s.Position(f, MarkerId(i)).transpose();
        }
      }
    }
  }
  // The neutral is the expression the actor rests in and returns to: the
  // densest frame (most frames nearly identical to it, head motion removed)
  // among frames with the most face markers visible. A median face would be
  // a typical expression instead, since most of a take is not at rest.
  std::vector<int> counts(nf, 0);
  int most = 0;
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < m; ++i) {
      if (!is_rigid[i] && in_head[f].row(i).allFinite()) ++counts[f];
    }
    most = std::max(most, counts[f]);
  }
  std::vector<int> cand;
  for (int f = 0; f < nf; ++f) {
    if (counts[f] == most) cand.push_back(f);
  }
  // At most 400 evenly spread candidates keep this O(400²·M).
  if (cand.size() > 400) {
    std::vector<int> sub;
    for (int k = 0; k < 400; ++k) sub.push_back(cand[k * cand.size() / 400]);
    cand = sub;
  }
  const int nc = static_cast<int>(cand.size());
  Eigen::MatrixXd D(nc, nc);
  std::vector<double> off;
  for (int a = 0; a < nc; ++a) {
    D(a, a) = 0;
    for (int b = a + 1; b < nc; ++b) {
      double sum = 0;
      int k = 0;
      for (int i = 0; i < m; ++i) {
        if (is_rigid[i]) continue;
        const auto pa = in_head[cand[a]].row(i), pb = in_head[cand[b]].row(i);
        if (!pa.allFinite() || !pb.allFinite()) continue;
        sum += (pa - pb).squaredNorm();
        ++k;
      }
      D(a, b) = D(b, a) = k ? std::sqrt(sum / k) : 1e300;
      off.push_back(D(a, b));
    }
  }
  if (off.empty()) return cand.empty() ? 0 : cand[0];
  std::nth_element(off.begin(), off.begin() + off.size() / 20, off.end());
  const double h = std::max(off[off.size() / 20], 1e-6);  // 5th percentile
  int best = cand[0];
  double best_density = -1;
  for (int a = 0; a < nc; ++a) {
    double density = 0;
    for (int b = 0; b < nc; ++b) {
      density += std::exp(-0.5 * D(a, b) * D(a, b) / (h * h));
    }
    if (density > best_density + 1e-12) {
      best_density = density;
      best = cand[a];
    }
  }
  return best;
}

BindingResult BindMarkers(const MarkerSequence& recording, const Mesh& source,
                          const BindingOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("binding options: " + why);
  if (!recording.Check(&why)) throw InvalidInputError("binding: recording: " + why);
  if (recording.num_frames() == 0 || recording.num_markers() == 0) {
    throw InvalidInputError("binding: the recording has no frames or markers");
  }
  if (source.topology.num_triangles() == 0 ||
      source.positions.rows() != source.topology.num_vertices() ||
      !source.positions.allFinite()) {
    throw InvalidInputError("binding: the source mesh needs triangles and "
                            "finite positions");
  }
  BindingResult result;
  const int m = recording.num_markers();

  // 0. Units of the marker data, from their spread (a head is ~50–150 mm
  //    RMS). Everything below (the rigid tolerance, the ICP's robust scale,
  //    the reported distances) is in mm, so a take in m or cm is rescaled
  //    first and the map says by how much (capture_mm_per_unit).
  const double spread = RecordingRadius(recording);
  const double mm_per_unit = MmPerUnit(spread);
  MarkerSequence scaled;
  if (mm_per_unit != 1.0) {
    scaled = recording;
    internal::ScaleToMm(&scaled, mm_per_unit);
    result.marker_unit = mm_per_unit == 1000.0 ? "m" : "cm";
    result.warnings.push_back(
        "the markers spread " + std::to_string(spread) +
        " units RMS: they look like " + result.marker_unit +
        ", not mm (the recording's unit is probably wrong); read as " +
        result.marker_unit);
  }
  const MarkerSequence& sequence = mm_per_unit != 1.0 ? scaled : recording;

  // 1. Rigid set.
  if (!options.rigid_labels.empty()) {
    for (const std::string& l : options.rigid_labels) {
      const auto id = sequence.FindMarker(l);
      if (!id) {
        throw InvalidInputError("binding: rigid marker '" + l +
                                "' is not in the recording");
      }
      result.rigid.push_back(*id);
    }
  } else if (options.detect_rigid) {
    result.rigid = FindRigidMarkers(sequence, options.rigid_tolerance_mm);
  }
  if (result.rigid.size() < 3 && !options.detect_rigid && options.rigid_labels.empty()) {
    result.rigid.clear();  // asked for none: a take already in the head frame
  } else if (result.rigid.size() < 3) {
    result.warnings.push_back(
        "no rigid marker set found (need 3 markers whose distances stay "
        "within " + std::to_string(options.rigid_tolerance_mm) +
        " mm): head motion cannot be removed");
    result.rigid.clear();
  }
  // 2. Neutral frame.
  result.neutral_frame = options.neutral_frame
                             ? *options.neutral_frame
                             : FindNeutralFrame(sequence, result.rigid);
  const int nf0 = result.neutral_frame;
  if (nf0 < 0 || nf0 >= sequence.num_frames()) {
    throw InvalidInputError("binding: neutral frame " + std::to_string(nf0) +
                            " outside 0.." +
                            std::to_string(sequence.num_frames() - 1));
  }
  // 3. Neutral cloud: markers seen in the neutral frame; others from the
  //    nearest frame where they are seen, moved into the neutral's head
  //    pose when there is a rigid set.
  std::optional<PoseTrack> track;
  if (!result.rigid.empty()) {
    int seen = 0;
    for (MarkerId r : result.rigid) seen += sequence.IsValid(nf0, r);
    if (seen >= 3) track = EstimateHeadPoses(sequence, result.rigid, nf0);
  }
  Vertices neutral(m, 3);
  std::vector<bool> have(m, false);
  for (int i = 0; i < m; ++i) {
    const MarkerId id(i);
    if (sequence.IsValid(nf0, id)) {
      neutral.row(i) = sequence.Position(nf0, id).transpose();
      have[i] = true;
      continue;
    }
    for (int d = 1; d < sequence.num_frames() && !have[i]; ++d) {
      for (int f : {nf0 - d, nf0 + d}) {
        if (f < 0 || f >= sequence.num_frames() || !sequence.IsValid(f, id)) {
          continue;
        }
        Vec3 p = sequence.Position(f, id);
        if (track && track->poses[f].valid) {
          p = track->poses[f].capture_from_head.Inverse().Apply(p);
        }
        neutral.row(i) = p.transpose();
        have[i] = true;
        break;
      }
    }
  }
  // The ICP aligns the skin markers only: rigid markers usually sit on a
  // head band or hat, off the skin, and would pull the cloud off the face.
  std::vector<char> rigid_flag(m, 0);
  for (MarkerId r : result.rigid) rigid_flag[r.value()] = 1;
  std::vector<int> rows;
  for (int i = 0; i < m; ++i) {
    const bool often = sequence.ValidCount(MarkerId(i)) >=
                       options.min_visible_fraction * sequence.num_frames();
    if (have[i] && !rigid_flag[i] && often) rows.push_back(i);
  }
  if (rows.size() < 3) {
    rows.clear();  // all rigid (a head-only take): align everything
    for (int i = 0; i < m; ++i) {
      if (have[i]) rows.push_back(i);
    }
  }
  if (rows.size() < 3) {
    throw InvalidInputError("binding: fewer than 3 markers are ever visible");
  }
  Vertices cloud(rows.size(), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) cloud.row(k) = neutral.row(rows[k]);

  const double radius = RmsRadius(cloud);
  // A detected rigid set much smaller than the face (three markers around
  // the nose in a take without head markers) turns its small rotation
  // errors into large motions at the face's edges.
  if (options.rigid_labels.empty() && result.rigid.size() >= 3) {
    Vertices rigid_cloud(result.rigid.size(), 3);
    int k = 0;
    for (MarkerId r : result.rigid) {
      if (have[r.value()]) rigid_cloud.row(k++) = neutral.row(r.value());
    }
    const double rigid_radius = k >= 3 ? RmsRadius(rigid_cloud.topRows(k)) : 0.0;
    if (rigid_radius < kMinRigidSpread * radius) {
      std::string labels;
      for (MarkerId r : result.rigid) {
        labels += (labels.empty() ? "" : ", ") + sequence.labels[r.value()];
      }
      std::ostringstream w;
      w << std::setprecision(3) << "the detected rigid markers (" << labels << ") span "
        << rigid_radius << " mm (RMS radius), " << rigid_radius / radius
        << " of the face markers' " << radius
        << " mm: their pose errors grow toward the face's edges; name the head markers "
           "(exclone bind --rigid), or --rigid none for a take already in the head frame "
           "(a head-mounted camera)";
      result.warnings.push_back(w.str());
    }
  }

  // 4. Robust similarity ICP.
  std::string parts_note;
  const Target target = MakeTarget(source, options.allowed_vertices, &parts_note);
  if (!parts_note.empty()) result.warnings.push_back(parts_note);
  const double huber_capture = std::max(
      options.icp_robust_fraction * radius, 0.5);
  IcpResult best;
  std::vector<Sim3> starts;
  std::vector<int> hint_rows;
  Vertices hint_src, hint_dst;
  for (const auto& [label, v] : options.hints) {
    const auto id = sequence.FindMarker(label);
    if (!id) throw InvalidInputError("binding: hint for unknown marker '" + label + "'");
    if (!v.is_valid() || v.value() >= source.num_vertices()) {
      throw InvalidInputError("binding: hint for marker '" + label +
                              "' names vertex " + std::to_string(v.value()) +
                              " outside the mesh");
    }
    if (have[id->value()]) hint_rows.push_back(id->value());
  }
  if (hint_rows.size() >= 3) {
    hint_src.resize(hint_rows.size(), 3);
    hint_dst.resize(hint_rows.size(), 3);
    int k = 0;
    for (const auto& [label, v] : options.hints) {
      const int id = sequence.FindMarker(label)->value();
      if (!have[id]) continue;
      hint_src.row(k) = neutral.row(id);
      hint_dst.row(k) = source.positions.row(v.value());
      ++k;
    }
    best = RunIcp(cloud, target, FitSimilarity(hint_src, hint_dst),
                  options.icp_iterations, huber_capture);
  } else {
    // No hints: a coarse search over starts, then the best few refined.
    // Rotations: the 24 axis-aligned turns of the capture frame and the 24
    // signed pairings of the two clouds' principal axes (so the search does
    // not depend on how the capture frame is turned); scales around the
    // RMS-radius ratio (the mesh region is usually larger than the marked
    // face: a head, a neck); and the cloud's centroid placed at the mesh's
    // or half its radius along each principal axis (the markers cover the
    // front of the face, whose centroid is not the mesh's). From a single
    // start per turn the ICP often stops in a wrong basin: an upside-down
    // face fits a sparse cloud almost as well as the right one.
    const double r_mesh = RmsRadius(target.points);
    const double s0 = r_mesh / radius;
    const Vec3 c_cloud = cloud.colwise().mean().transpose();
    const Vec3 c_mesh = target.points.colwise().mean().transpose();
    const Mat3 E_cloud = PrincipalAxes(cloud), E_mesh = PrincipalAxes(target.points);
    std::vector<Vec3> offsets = {Vec3::Zero()};
    for (int k = 0; k < 3; ++k) {
      for (double sign : {-1.0, 1.0}) {
        offsets.push_back(sign * 0.5 * r_mesh * E_mesh.col(k));
      }
    }
    for (const Mat3& R : AxisRotations()) {
      for (const Mat3& Rm : {R, Mat3(E_mesh * R * E_cloud.transpose())}) {
        for (double ks : {0.55, 0.75, 1.0}) {
          for (const Vec3& o : offsets) {
            Sim3 s;
            s.scale = ks * s0;
            s.rotation = Eigen::Quaterniond(Rm).normalized();
            s.translation = c_mesh + o - s.scale * (s.rotation * c_cloud);
            starts.push_back(s);
          }
        }
      }
    }
    // Each start has its own slot: the result does not depend on threads.
    std::vector<IcpResult> coarse(starts.size());
    const int threads = static_cast<int>(std::clamp<unsigned>(
        std::thread::hardware_concurrency(), 1u, 8u));
    std::vector<std::exception_ptr> errors(threads);
    auto run = [&](int t) {
      try {
        for (std::size_t i = t; i < starts.size(); i += threads) {
          coarse[i] = RunIcp(cloud, target, starts[i], kCoarseIterations,
                             huber_capture);
        }
      } catch (...) {
        errors[t] = std::current_exception();
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
    run(0);
    for (std::thread& t : pool) t.join();
    for (const std::exception_ptr& e : errors) {
      if (e) std::rethrow_exception(e);
    }
    const std::size_t keep = std::min<std::size_t>(kRefinedStarts, coarse.size());
    std::partial_sort(coarse.begin(), coarse.begin() + keep, coarse.end(),
                      [](const IcpResult& x, const IcpResult& y) {
                        return x.score < y.score;
                      });
    for (std::size_t i = 0; i < keep; ++i) {
      const IcpResult r = RunIcp(cloud, target, coarse[i].source_from_capture,
                                 options.icp_iterations, huber_capture);
      if (r.score < best.score) best = r;
    }
    // Point-to-point ICP creeps along flat valleys (a smooth cheek, a
    // featureless mask): polish the winner.
    const IcpResult polished =
        RunIcp(cloud, target, best.source_from_capture,
               kPolishFactor * options.icp_iterations, huber_capture);
    if (polished.score <= best.score) best = polished;
  }
  result.source_from_capture = best.source_from_capture;
  result.scale = best.source_from_capture.scale;
  result.icp_rms_mm = best.rms_mm;
  result.mesh_unit = NearestUnit(result.scale, &result.relative_size);

  // 5. Bind to closest surface points and report.
  MarkerMap& map = result.map;
  map.mesh = MeshSignature::Of(source.topology, source.positions);
  map.source_from_capture = result.source_from_capture;
  map.neutral_frame = nf0;
  map.capture_mm_per_unit = mm_per_unit;
  std::vector<char> is_rigid(m, 0);
  for (MarkerId r : result.rigid) is_rigid[r.value()] = 1;
  double sum = 0;
  int count = 0;
  for (int i = 0; i < m; ++i) {
    MarkerMapEntry e;
    e.label = sequence.labels[i];
    MarkerBindingReport rep;
    rep.label = e.label;
    const double seen = static_cast<double>(sequence.ValidCount(MarkerId(i))) /
                        sequence.num_frames();
    if (!have[i]) {
      e.role = MarkerRole::kIgnore;
      rep.never_visible = true;
      result.warnings.push_back("marker '" + e.label + "' is never visible");
    } else if (seen < options.min_visible_fraction && !is_rigid[i]) {
      e.role = MarkerRole::kIgnore;
      rep.rarely_visible = true;
      result.warnings.push_back("marker '" + e.label + "' is visible in only " +
                                std::to_string(100 * seen) +
                                " % of the frames: ignored");
    } else {
      e.role = is_rigid[i] ? MarkerRole::kRigid : MarkerRole::kFace;
      const Vec3 p = result.source_from_capture.Apply(Vec3(neutral.row(i).transpose()));
      const auto hit = target.tree.ClosestPoint(p);
      SurfacePoint sp;
      sp.triangle = TriangleId(target.to_full[hit->triangle.value()]);
      sp.barycentric = hit->barycentric;
      e.binding = MarkerBinding::AtSurface(sp);
      rep.distance_mm =
          std::sqrt(hit->squared_distance) / result.scale;
      rep.far = rep.distance_mm > options.far_distance_mm;
      result.num_far += rep.far;
      sum += rep.distance_mm;
      ++count;
      result.max_distance_mm = std::max(result.max_distance_mm, rep.distance_mm);
    }
    rep.role = e.role;
    map.markers.push_back(e);
    result.markers.push_back(rep);
  }
  result.mean_distance_mm = count ? sum / count : 0.0;
  // A recording that is not of a face (a body take), or of another part of
  // the head, still aligns somewhere: say so instead of a quiet map.
  if (count > 0 && 2 * result.num_far > count) {
    std::ostringstream w;
    w << result.num_far << " of " << count << " bound markers are farther than "
      << options.far_distance_mm
      << " mm from the surface: the markers do not fit this face (another "
         "part of the body, another mesh?); check the recording or give hints";
    result.warnings.push_back(w.str());
  }
  if (result.relative_size < 0.5 || result.relative_size > 2.0) {
    std::ostringstream w;
    w << std::setprecision(3) << "the marker cloud is "
      << 1.0 / result.relative_size
      << " times the size of the mesh's face (read in " << result.mesh_unit
      << "): not an actor's face of the mesh's size";
    result.warnings.push_back(w.str());
  }
  // Returned, not logged: callers (exclone bind, the pipeline) report them.
  return result;
}

std::map<std::string, VertexId> ReadBindingHints(const std::string& path) {
  using nlohmann::json;
  json j;
  try {
    j = json::parse(ReadFileToString(path));
  } catch (const json::parse_error& ex) {
    throw IoError(path + ": invalid JSON at byte " + std::to_string(ex.byte));
  }
  const json& h = j.contains("hints") ? j["hints"] : j;
  if (!h.is_object()) throw IoError(path + ": hints must be an object label → vertex");
  std::map<std::string, VertexId> out;
  for (auto it = h.begin(); it != h.end(); ++it) {
    if (!it.value().is_number_integer()) {
      throw IoError(path + ": hint '" + it.key() + "' is not a vertex index");
    }
    out[it.key()] = VertexId(it.value().get<int>());
  }
  return out;
}

}  // namespace exclone::solve
