// Orientation detection for the §3 landmark rules (Noh & Neumann 2001, §3:
// the face model looks toward +z with +y through the top of the head).
// See orientation.h for the four steps.
#include "exclone/clone/orientation.h"

#include "exclone/clone/target_parts.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "exclone/core/aabb_tree.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::clone {
namespace {

constexpr double kPi = 3.14159265358979323846;

double AngleDeg(const Vec3& a, const Vec3& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) *
         180.0 / kPi;
}

// Mean distance from the mirrored vertices (a subsample) to the surface.
double MirrorError(const Mesh& mesh, const AabbTree& tree, const Vec3& center,
                   const Vec3& normal) {
  const int n = mesh.num_vertices();
  const int stride = std::max(1, n / 1500);
  double sum = 0;
  int count = 0;
  for (int v = 0; v < n; v += stride) {
    const Vec3 p = mesh.positions.row(v).transpose();
    const Vec3 q = p - 2 * (p - center).dot(normal) * normal;
    const auto hit = tree.ClosestPoint(q);
    if (!hit) continue;
    sum += (hit->point - q).norm();
    ++count;
  }
  return count ? sum / count : std::numeric_limits<double>::infinity();
}

}  // namespace

OrientationEstimate EstimateOrientation(const Mesh& mesh) {
  if (mesh.topology.empty() || mesh.num_vertices() == 0) {
    throw InvalidInputError("orientation: the mesh has no faces");
  }
  // A head with eyeballs or teeth: the largest part's axes (as the
  // landmark search sees it).
  const std::vector<std::vector<int>> parts = MeshParts(mesh.topology);
  if (parts.size() > 1) {
    const PartMesh skin = ExtractPart(mesh, parts.front());
    OrientationEstimate e = EstimateOrientation(skin.mesh);
    if (e.nose_vertex >= 0) e.nose_vertex = skin.vertex_of[e.nose_vertex];
    return e;
  }
  if (!mesh.positions.allFinite()) {
    throw InvalidInputError("orientation: non-finite vertex positions");
  }
  // Wound inward (normals into the head): the up cue reads normals, so it
  // is read with the winding reversed (directions and vertices are the
  // same either way).
  if (mesh.num_vertices() == mesh.topology.num_vertices() &&
      OutwardFacingFraction(mesh.topology, mesh.positions) < 0.5) {
    OrientationEstimate e =
        EstimateOrientation(Mesh{ReversedWinding(mesh.topology), mesh.positions});
    e.report += "; faces wound inward, read with the winding reversed";
    return e;
  }
  const Vertices& p = mesh.positions;
  const Triangles& tris = mesh.topology.triangles();
  const double diagonal = BoundingBox(p).diagonal().norm();

  // 1. Area-weighted centre and covariance of the triangle centroids.
  std::vector<Vec3> centroids(tris.rows());
  std::vector<double> areas(tris.rows());
  double total_area = 0;
  Vec3 center = Vec3::Zero();
  for (int t = 0; t < tris.rows(); ++t) {
    const Vec3 a = p.row(tris(t, 0)), b = p.row(tris(t, 1)),
               c = p.row(tris(t, 2));
    centroids[t] = (a + b + c) / 3;
    areas[t] = 0.5 * (b - a).cross(c - a).norm();
    total_area += areas[t];
    center += areas[t] * centroids[t];
  }
  if (!(total_area > 0)) {
    throw InvalidInputError("orientation: the mesh has zero area");
  }
  center /= total_area;
  Mat3 covariance = Mat3::Zero();
  for (int t = 0; t < tris.rows(); ++t) {
    const Vec3 d = centroids[t] - center;
    covariance += areas[t] * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(covariance);
  const Mat3 axes = eig.eigenvectors();

  // 2. Symmetry plane among the principal axes.
  const AabbTree tree(mesh.topology, p);
  int sym = 0;
  double errors[3];
  for (int k = 0; k < 3; ++k) {
    errors[k] = MirrorError(mesh, tree, center, axes.col(k));
    if (errors[k] < errors[sym]) sym = k;
  }
  const Vec3 normal = axes.col(sym);

  // 3. Facing: the sharpest furthest point among ± the two other axes.
  const std::vector<char> boundary = mesh.topology.BoundaryVertexMask();
  struct Candidate {
    Vec3 direction;
    int vertex = -1;
    double score = std::numeric_limits<double>::infinity();
  };
  std::vector<Candidate> candidates;
  for (int k = 0; k < 3; ++k) {
    if (k == sym) continue;
    for (double s : {1.0, -1.0}) {
      Candidate c;
      c.direction = s * axes.col(k);
      double best = -std::numeric_limits<double>::infinity();
      for (int v = 0; v < p.rows(); ++v) {
        if (mesh.topology.VertexFaces(VertexId(v)).empty()) continue;
        const double value = (p.row(v).transpose() - center).dot(c.direction);
        if (value > best) {
          best = value;
          c.vertex = v;
        }
      }
      double near_area = 0;
      for (int t = 0; t < tris.rows(); ++t) {
        if ((centroids[t] - center).dot(c.direction) > best - 0.03 * diagonal) {
          near_area += areas[t];
        }
      }
      c.score = near_area / total_area;
      // A nose tip is on the symmetry plane and not on a cut.
      // (added, not multiplied: a rim extreme can have no area near it).
      if (boundary[c.vertex]) c.score += 1;
      const double off_plane =
          std::abs((p.row(c.vertex).transpose() - center).dot(normal));
      if (off_plane > 0.03 * diagonal) c.score += 1;
      candidates.push_back(c);
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) {
              return a.score < b.score;
            });
  const Vec3 forward = candidates[0].direction;
  const int tip = candidates[0].vertex;

  // 4. Up: the overhang of the nose. Within a sphere around the tip,
  // Σ area·(n·u)³ is negative when u is up (the underside of the nose faces
  // down steeply; the ridge faces up only gently).
  const Vec3 u0 = normal.cross(forward).normalized();
  const Vertices normals = TriangleNormals(mesh.topology, p);
  const Vec3 tip_position = p.row(tip).transpose();
  double overhang = 0;
  for (int t = 0; t < tris.rows(); ++t) {
    if ((centroids[t] - tip_position).norm() > 0.05 * diagonal) continue;
    const double c = normals.row(t).dot(u0);
    overhang += areas[t] * c * c * c;
  }
  const Vec3 up = overhang <= 0 ? u0 : Vec3(-u0);

  OrientationEstimate e;
  e.forward_in_mesh = forward;
  e.up_in_mesh = up;
  e.left_in_mesh = up.cross(forward).normalized();
  e.convention_from_mesh.row(0) = e.left_in_mesh.transpose();
  e.convention_from_mesh.row(1) = up.transpose();
  e.convention_from_mesh.row(2) = forward.transpose();
  e.center = center;
  e.nose_vertex = tip;
  e.symmetry_error_percent = 100 * errors[sym] / diagonal;
  e.facing_ratio = candidates[0].score / std::max(candidates[1].score, 1e-300);
  e.up_overhang = overhang;
  e.angle_from_convention_deg =
      std::max(AngleDeg(up, Vec3::UnitY()), AngleDeg(forward, Vec3::UnitZ()));
  std::ostringstream os;
  os.precision(3);
  os << "up (" << up.transpose() << "), forward (" << forward.transpose()
     << "), nose tip vertex " << tip << "; symmetry error "
     << e.symmetry_error_percent << " % of the diagonal, facing ratio "
     << e.facing_ratio << "; " << e.angle_from_convention_deg
     << " deg from +Y up / +Z forward";
  e.report = os.str();
  return e;
}

Mesh RotateMesh(const Mesh& mesh, const Mat3& rotation, const Vec3& center) {
  Mesh out = mesh;
  for (int v = 0; v < out.positions.rows(); ++v) {
    const Vec3 q = rotation * (mesh.positions.row(v).transpose() - center) +
                   center;
    out.positions.row(v) = q.transpose();
  }
  return out;
}

bool ClearlyNotInConvention(const OrientationEstimate& e, std::string* why,
                            double max_angle_deg) {
  // Only a confident detection may refuse a mesh: a clear mirror plane
  // (mean mirror error under 1 % of the diagonal) and a facing direction
  // clearly sharper than the runner-up.
  const bool confident = e.symmetry_error_percent < 1.0 && e.facing_ratio < 0.5;
  if (!confident || e.angle_from_convention_deg <= max_angle_deg) return false;
  if (why) {
    std::ostringstream os;
    os.precision(3);
    os << "the mesh does not look like it is in the +Y up, +Z forward "
          "convention: detected "
       << e.report
       << ". Rotate it with `exclone orient MESH --out ORIENTED.obj`, or say "
          "which axes are up and forward (e.g. a Z-up export: `exclone "
          "landmarks --up z --forward -y`, `exclone clone --target-up z "
          "--target-forward -y` or --source-up/--source-forward)";
    *why = os.str();
  }
  return true;
}

Vec3 NearestSignedAxis(const Vec3& d) {
  Eigen::Index k = 0;
  d.cwiseAbs().maxCoeff(&k);
  return (d[k] < 0 ? -1.0 : 1.0) * Vec3::Unit(k);
}

bool SnapToAxes(const OrientationEstimate& e, double max_angle_deg,
                std::string* up_name, std::string* forward_name) {
  const auto nearest = [&](const Vec3& d, int* axis) -> std::string {
    Eigen::Index k = 0;
    d.cwiseAbs().maxCoeff(&k);
    *axis = static_cast<int>(k);
    const Vec3 a = NearestSignedAxis(d);
    if (AngleDeg(d, a) > max_angle_deg) return "";
    return std::string(d[k] < 0 ? "-" : "") + "xyz"[k];
  };
  int ku = 0, kf = 0;
  const std::string u = nearest(e.up_in_mesh, &ku);
  const std::string f = nearest(e.forward_in_mesh, &kf);
  if (u.empty() || f.empty() || ku == kf) return false;
  *up_name = u;
  *forward_name = f;
  return true;
}

Mat3 RotationFromAxisNames(const std::string& up, const std::string& forward) {
  const auto axis = [](std::string name) -> Vec3 {
    double sign = 1;
    if (!name.empty() && (name[0] == '-' || name[0] == '+')) {
      sign = name[0] == '-' ? -1 : 1;
      name = name.substr(1);
    }
    if (name == "x" || name == "X") return sign * Vec3::UnitX();
    if (name == "y" || name == "Y") return sign * Vec3::UnitY();
    if (name == "z" || name == "Z") return sign * Vec3::UnitZ();
    throw InvalidInputError("axis \"" + name +
                            "\": expected x, y, z, -x, -y or -z");
  };
  const Vec3 u = axis(up), f = axis(forward);
  if (std::abs(u.dot(f)) > 0.5) {
    throw InvalidInputError("--up " + up + " and --forward " + forward +
                            " are parallel");
  }
  Mat3 r;
  r.row(0) = u.cross(f).transpose();
  r.row(1) = u.transpose();
  r.row(2) = f.transpose();
  return r;
}

}  // namespace exclone::clone
