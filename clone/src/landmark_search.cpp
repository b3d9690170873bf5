// Noh & Neumann 2001, §3 "Automated Correspondence Selection": the fifteen
// heuristic rules that find the initial correspondences of the RBF morph
// (§2.1.1) on a face in the +Y up / +Z facing frame. One function per rule
// (Rule01NoseTip .. Rule15Throat); the walks they share are WalkAlong,
// LocalExtremum and BendDegrees.
//
// NOTE on interpretations the paper leaves open (it says the labels "may not
// be precise and they are not important", what matters is that the same
// geometric points are found on both faces):
//  - "search upward/downward along the ridge/centreline" is a greedy walk
//    over mesh edges that keeps to the vertical plane through its start and
//    the walk direction (for centreline walks: the plane x = x of the nose
//    tip), moving to the neighbour with the best progress along the
//    direction;
//  - a "local minimum/maximum z-value" counts once the profile has turned
//    back by a hysteresis (options.extremum_hysteresis), so tessellation
//    noise does not stop a walk at the first tiny dent;
//  - "the vertex with the biggest angle formed by two neighbours" is the
//    sharpest bend of the walked profile (180° minus the angle at the vertex
//    between the walk points a short arc length before and after it);
//  - rule 11 also accepts the mouth boundary loop of an open-slit mesh (ICT,
//    MediaPipe's opened copy), the exclone equivalent of duplicated
//    vertices, and adds the mouth corners and evenly spaced lip-line points.
#include "exclone/clone/landmark_search.h"

#include "exclone/clone/orientation.h"
#include "exclone/clone/target_parts.h"
#include "exclone/core/aabb_tree.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace exclone::clone {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Bends of the nose-side sections (rules 9, 10) are measured over this many
// bend spans: a facet of a coarse mesh kinks the section about as much as
// a soft nose-cheek junction bends it over one span.
constexpr double kSectionSpans = 2;

// A walk over mesh vertices.
struct Path {
  std::vector<int> vertices;
  std::vector<double> arc;  // cumulative length along the walk
  bool hit_boundary = false;
  bool hit_limit = false;
  bool hit_bound = false;  // stopped at a height limit (max_y)
};

// A local extremum of z along a walk.
struct Extremum {
  int index = -1;          // into the path, -1: none
  bool confirmed = false;  // the profile turned back by the hysteresis
  double turn = 0;         // how far it turned back (mesh units)
};

// The lip contact line (rule 11): both lips from the subject's right corner
// to the left corner, corners included.
struct LipLine {
  std::string kind = "none";
  std::vector<int> upper, lower;
};

std::string Fmt(const char* format, double a) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), format, a);
  return buf;
}

class LandmarkSearcher {
 public:
  LandmarkSearcher(const Mesh& mesh, const LandmarkSearchOptions& options)
      : mesh_(mesh), p_(mesh.positions), o_(options) {}

  LandmarkSearchResult Run() {
    Prepare();
    Rule01NoseTip();
    Rule02HeadTop();
    Rule03SideLeft();
    Rule04SideRight();
    Rule05NoseTop();
    Rule06EyeSocketLeft();
    Rule07EyeSocketRight();
    Rule08NoseBottom();
    Rule09NoseBottomLeft();
    Rule10NoseBottomRight();
    Rule11LipContactLine();
    Rule12LipTop();
    Rule13LipBottom();
    Rule14Chin();
    Rule15Throat();
    return std::move(result_);
  }

 private:
  // ---- set-up -------------------------------------------------------------

  void Prepare() {
    const MeshTopology& topo = mesh_.topology;
    const int n = mesh_.num_vertices();
    const Box3 box = BoundingBox(p_);
    diagonal_ = box.isEmpty() ? 0.0 : box.diagonal().norm();
    result_.diagonal = diagonal_;
    // The rules work on the largest connected component: a separate
    // eyeball or hair shell must not become the nose tip.
    std::vector<int> component;
    const int num_components = topo.ConnectedComponents(&component);
    std::vector<int> count(num_components, 0);
    for (int v = 0; v < n; ++v) {
      if (!topo.VertexFaces(VertexId(v)).empty()) ++count[component[v]];
    }
    const int main_component = static_cast<int>(
        std::max_element(count.begin(), count.end()) - count.begin());
    int used_components = 0;
    for (int c : count) used_components += c > 0;
    active_.assign(n, false);
    for (int v = 0; v < n; ++v) {
      active_[v] = component[v] == main_component &&
                   !topo.VertexFaces(VertexId(v)).empty();
    }
    if (used_components > 1) {
      Warn(std::to_string(used_components) +
           " connected components: the rules use the largest (" +
           std::to_string(count[main_component]) + " vertices)");
    }
    // Edges that are the very short edge of a degenerate triangle.
    std::set<std::pair<int, int>> skipped;
    const Triangles& tris = topo.triangles();
    for (int t = 0; t < tris.rows(); ++t) {
      double len[3];
      for (int k = 0; k < 3; ++k) {
        len[k] = (p_.row(tris(t, k)) - p_.row(tris(t, (k + 1) % 3))).norm();
      }
      const int shortest =
          static_cast<int>(std::min_element(len, len + 3) - len);
      const double others =
          std::min(len[(shortest + 1) % 3], len[(shortest + 2) % 3]);
      if (len[shortest] < o_.degenerate_edge_ratio * others) {
        ++result_.degenerate_triangles;
        const int a = tris(t, shortest), b = tris(t, (shortest + 1) % 3);
        skipped.insert({std::min(a, b), std::max(a, b)});
      }
    }
    // A walk does not step along a skipped edge (its direction is noise);
    // it steps across it instead: the far ends' neighbours count as the
    // near end's, as if the edge were collapsed.
    neighbors_.assign(n, {});
    double edge_sum = 0;
    int edge_count = 0;
    for (int v = 0; v < n; ++v) {
      for (int w : topo.VertexNeighbors(VertexId(v))) {
        if (skipped.count({std::min(v, w), std::max(v, w)})) {
          for (int u : topo.VertexNeighbors(VertexId(w))) {
            if (u != v && !skipped.count({std::min(w, u), std::max(w, u)})) {
              neighbors_[v].push_back(u);
            }
          }
          continue;
        }
        neighbors_[v].push_back(w);
        if (v < w) {
          edge_sum += (p_.row(v) - p_.row(w)).norm();
          ++edge_count;
        }
      }
    }
    mean_edge_ = edge_count ? edge_sum / edge_count : diagonal_;
    boundary_.assign(n, false);
    for (const Edge& e : topo.edges()) {
      if (e.num_faces == 1) boundary_[e.v0] = boundary_[e.v1] = true;
    }
  }

  // ---- shared tools -------------------------------------------------------

  void Warn(const std::string& message) { result_.warnings.push_back(message); }

  Vec3 P(int v) const { return p_.row(v).transpose(); }

  bool Has(const std::string& name) const { return result_.Find(name) >= 0; }
  // The landmark's vertex (for surface points: the vertex near it).
  int VertexOf(const std::string& name) const {
    const FoundLandmark& f = result_.found[result_.Find(name)];
    return f.vertex >= 0 ? f.vertex : f.nearest_vertex;
  }

  void Found(const std::string& name,
             int vertex,
             const std::string& method,
             double confidence) {
    const LandmarkSet one = LandmarksFromVertices(mesh_, {vertex}, {name});
    FoundLandmark lm;
    lm.name = name;
    lm.vertex = vertex;
    lm.position = P(vertex);
    lm.method = method;
    lm.confidence = std::clamp(confidence, 0.0, 1.0);
    lm.point = one.landmarks.front().point;
    result_.found.push_back(std::move(lm));
  }

  void Missing(const std::string& name, const std::string& reason) {
    result_.missing.push_back({name, reason});
  }

  // True if every prerequisite is found; otherwise reports `name` missing.
  bool Needs(const std::string& name, const std::vector<std::string>& needs) {
    for (const std::string& need : needs) {
      if (!Has(need)) {
        Missing(name, "needs " + need + ", which was not found");
        return false;
      }
    }
    return true;
  }

  // The active vertex with the largest value of direction·p, and how
  // isolated it is: the gap to the best vertex more than 5 % of the
  // diagonal away, relative to 2 % of the diagonal (1 = clearly unique).
  std::pair<int, double> Extreme(
      const Vec3& direction,
      double min_y = -std::numeric_limits<double>::infinity(),
      double max_y = std::numeric_limits<double>::infinity()) const {
    int best = -1;
    double best_value = -std::numeric_limits<double>::infinity();
    const auto in_band = [&](int v) {
      return P(v).y() >= min_y && P(v).y() <= max_y;
    };
    for (int v = 0; v < mesh_.num_vertices(); ++v) {
      if (!active_[v] || !in_band(v)) continue;
      const double value = direction.dot(P(v));
      if (value > best_value) {
        best_value = value;
        best = v;
      }
    }
    if (best < 0) return {-1, 0.0};
    double runner_up = -std::numeric_limits<double>::infinity();
    for (int v = 0; v < mesh_.num_vertices(); ++v) {
      if (!active_[v] || !in_band(v) ||
          (P(v) - P(best)).norm() < 0.05 * diagonal_) {
        continue;
      }
      runner_up = std::max(runner_up, direction.dot(P(v)));
    }
    const double gap =
        std::isfinite(runner_up) ? best_value - runner_up : 0.02 * diagonal_;
    return {best, gap / (0.02 * diagonal_)};
  }

  // Greedy walk from `start` along `direction`, keeping to the vertical
  // plane through `start` that contains the direction's xy part: at
  // each step the unvisited neighbour with the best progress (cosine to the
  // direction) minus its distance from that plane in mean edge lengths.
  // Ends when no neighbour progresses, at a boundary vertex (after the
  // start), or after max_walk_steps.
  Path WalkAlong(const std::string& rule,
                 int start,
                 const std::vector<Vec3>& directions,
                 double max_y = std::numeric_limits<double>::infinity(),
                 double max_arc = std::numeric_limits<double>::infinity()) {
    Path path = Walk(start, directions, max_y, max_arc);
    if (o_.record_walks) result_.walks.push_back({rule, path.vertices});
    return path;
  }
  Path WalkAlong(const std::string& rule, int start, const Vec3& direction) {
    return WalkAlong(rule, start, std::vector<Vec3>{direction});
  }

  // One phase per direction, each continuing where the previous one made
  // no more progress (e.g. first forward off the inner lip edge, then up).
  Path Walk(int start,
            const std::vector<Vec3>& directions,
            double max_y,
            double max_arc) const {
    const Vec3 origin = P(start);
    Path path;
    path.vertices.push_back(start);
    path.arc.push_back(0);
    std::set<int> visited{start};
    int current = start;
    int steps = 0;
    for (Vec3 direction : directions) {
      direction.normalize();
      const Vec3 horizontal(direction.x(), direction.y(), 0);
      const Vec3 plane_normal =
          horizontal.norm() > 1e-6
              ? Vec3(horizontal.cross(Vec3::UnitZ()).normalized())
              : Vec3(Vec3::UnitX());
      for (;; ++steps) {
        if (steps >= o_.max_walk_steps) {
          path.hit_limit = true;
          return path;
        }
        int next = -1;
        double best_score = -std::numeric_limits<double>::infinity();
        for (int w : neighbors_[current]) {
          if (!active_[w] || visited.count(w)) continue;
          const Vec3 e = P(w) - P(current);
          const double length = e.norm();
          if (!(length > 0)) continue;
          const double cosine = e.dot(direction) / length;
          if (cosine < 0.05) continue;  // no progress
          const double off_plane =
              std::abs((P(w) - origin).dot(plane_normal)) / mean_edge_;
          const double score = cosine - off_plane;
          if (score > best_score) {
            best_score = score;
            next = w;
          }
        }
        if (next < 0) break;  // next phase
        if (P(next).y() > max_y ||
            path.arc.back() + (P(next) - P(current)).norm() > max_arc) {
          path.hit_bound = true;
          return path;
        }
        path.arc.push_back(path.arc.back() + (P(next) - P(current)).norm());
        path.vertices.push_back(next);
        visited.insert(next);
        current = next;
        if (boundary_[current]) {
          path.hit_boundary = true;
          return path;
        }
      }
    }
    return path;
  }

  // The first local extremum of z (sign −1: minimum, +1: maximum) on the
  // path from index `from`: confirmed once z has turned back by the
  // hysteresis. Unconfirmed: the best point so far when the path ended.
  Extremum LocalExtremum(const Path& path, int from, int sign) const {
    const double h = o_.extremum_hysteresis * diagonal_;
    Extremum x;
    x.index = from;
    const auto z = [&](int i) { return sign * P(path.vertices[i]).z(); };
    for (int i = from; i < static_cast<int>(path.vertices.size()); ++i) {
      if (z(i) > z(x.index)) {
        x.index = i;
        x.turn = 0;
      } else {
        x.turn = std::max(x.turn, z(x.index) - z(i));
        if (x.turn > h) {
          // Keep reading until the profile stops turning back, so `turn`
          // measures the extremum's prominence, capped at 4 h.
          for (int j = i + 1; j < static_cast<int>(path.vertices.size()) &&
                              x.turn < 4 * h && z(j) <= z(x.index);
               ++j) {
            x.turn = std::max(x.turn, z(x.index) - z(j));
          }
          x.confirmed = true;
          return x;
        }
      }
    }
    return x;
  }

  // The first local maximum of score(p) on the path from index `from`,
  // confirmed once the score has fallen back by the hysteresis (the same
  // reading as LocalExtremum, for a score other than z).
  template <typename Score>
  Extremum LocalMax(const Path& path, int from, const Score& score) const {
    const double h = o_.extremum_hysteresis * diagonal_;
    Extremum x;
    x.index = from;
    const auto f = [&](int i) { return score(P(path.vertices[i])); };
    for (int i = from; i < static_cast<int>(path.vertices.size()); ++i) {
      if (f(i) > f(x.index)) {
        x.index = i;
        x.turn = 0;
      } else {
        x.turn = std::max(x.turn, f(x.index) - f(i));
        if (x.turn > h) {
          for (int j = i + 1; j < static_cast<int>(path.vertices.size()) &&
                              x.turn < 4 * h && f(j) <= f(x.index);
               ++j) {
            x.turn = std::max(x.turn, f(x.index) - f(j));
          }
          x.confirmed = true;
          return x;
        }
      }
    }
    return x;
  }

  // Confidence of a walked extremum: its prominence relative to 4× the
  // hysteresis; halved when the walk ended at a boundary before it was
  // confirmed.
  double ExtremumConfidence(const Extremum& x) const {
    const double h = o_.extremum_hysteresis * diagonal_;
    const double c = std::min(1.0, x.turn / (4 * h));
    return x.confirmed ? std::max(c, 0.25) : 0.5 * std::max(c, 0.25);
  }

  // Walks and returns the extremum, or reports `name` missing and returns
  // an extremum with index −1. Accepts an unconfirmed extremum only when the
  // walk ran into a boundary (a hole: the paper's meshes have none) after
  // the extremum moved off `from`.
  Extremum WalkedExtremum(const std::string& name,
                          const Path& path,
                          int from,
                          int sign,
                          std::string* note) {
    Extremum x = LocalExtremum(path, from, sign);
    const char* what = sign < 0 ? "local min z" : "local max z";
    // An extremum at the start is no find: the profile ran the wrong way
    // from the first step.
    if (x.confirmed && x.index > from) return x;
    x.confirmed = false;
    // No turn-back within the walk: a profile that keeps its slope (a
    // receding chin, a flat lip) still has the same concavity; take the
    // point furthest beyond the chord from `from` to the end of the walk.
    const int last = static_cast<int>(path.vertices.size()) - 1;
    if (last - from >= 2) {
      double height = 0;
      const int i = FurthestFromChord(path, from, last, sign, &height);
      if (i > from && height > o_.extremum_hysteresis * diagonal_) {
        *note = std::string(
                    "; no turn-back along the walk: the point "
                    "furthest ") +
                (sign < 0 ? "below" : "above") + " the chord to its end" +
                Fmt(" (%.2f)", height);
        x.index = i;
        x.turn = 0;
        return x;
      }
    }
    if (path.hit_bound && x.index > from &&
        x.index + 1 < static_cast<int>(path.vertices.size())) {
      *note =
          "; the walk reached its height limit before the profile "
          "turned back fully";
      return x;
    }
    if (path.hit_boundary && x.index > from &&
        x.index + 1 < static_cast<int>(path.vertices.size())) {
      *note =
          "; the walk ended at a boundary before the profile turned "
          "back fully";
      return x;
    }
    if (path.hit_boundary && x.index > from) {
      *note = "; the walk ended at a boundary vertex, taken as the " +
              std::string(what);
      return x;
    }
    std::string why = "no " + std::string(what) + " along the walk (" +
                      std::to_string(path.vertices.size() - 1) + " steps, ";
    why += path.hit_limit      ? "step limit reached)"
           : path.hit_boundary ? "ran into a boundary)"
           : path.hit_bound    ? "reached its height limit)"
                               : "no further progress)";
    Missing(name, why);
    x.index = -1;
    return x;
  }

  // The walk point deepest (in z) under a chord from the start to a later
  // point, within the first 35 % of the diagonal of the walk; in the plane
  // of the walk (progress along the xy direction from start, z).
  int DeepestUnderChord(const Path& path, double* depth) const {
    const Vec3 p0 = P(path.vertices.front());
    Vec3 d = Vec3::Zero();
    int n = 0;
    while (n < static_cast<int>(path.vertices.size()) &&
           path.arc[n] <= 0.35 * diagonal_) {
      ++n;
    }
    if (n < 3) return -1;
    d = P(path.vertices[n - 1]) - p0;
    d.z() = 0;
    if (!(d.norm() > 0)) return -1;
    d.normalize();
    const auto s = [&](int i) { return (P(path.vertices[i]) - p0).dot(d); };
    const auto z = [&](int i) { return P(path.vertices[i]).z(); };
    int best = -1;
    *depth = 0;
    for (int i = 1; i + 1 < n; ++i) {
      for (int b = i + 1; b < n; ++b) {
        if (!(s(b) > s(i) && s(i) > 0)) continue;
        const double chord = z(0) + (z(b) - z(0)) * s(i) / s(b);
        if (chord - z(i) > *depth) {
          *depth = chord - z(i);
          best = i;
        }
      }
    }
    return best;
  }

  // The walk point between path indices a and b furthest in z above
  // (sign +1) or below (−1) the straight chord from a to b.
  int FurthestFromChord(
      const Path& path, int a, int b, int sign, double* height) const {
    const Vec3 pa = P(path.vertices[a]), pb = P(path.vertices[b]);
    Vec3 d = pb - pa;
    d.z() = 0;
    const double length = d.norm();
    if (!(length > 0)) return -1;
    d /= length;
    int best = -1;
    *height = 0;
    for (int i = a + 1; i < b; ++i) {
      const Vec3 pi = P(path.vertices[i]);
      const double t = std::clamp((pi - pa).dot(d) / length, 0.0, 1.0);
      const double chord = pa.z() + t * (pb.z() - pa.z());
      const double h = sign * (pi.z() - chord);
      if (h > *height) {
        *height = h;
        best = i;
      }
    }
    return best;
  }

  // The bend of the walked profile at path index i, in degrees: 180 minus
  // the angle between the walk points bend_span before and after it.
  double BendDegrees(const Path& path, int i) const {
    const double span = o_.bend_span * diagonal_;
    const int n = static_cast<int>(path.vertices.size());
    int before = i, after = i;
    while (before > 0 && path.arc[i] - path.arc[before] < span) --before;
    while (after + 1 < n && path.arc[after] - path.arc[i] < span) ++after;
    if (before == i || after == i) return 0;
    const Vec3 a = P(path.vertices[before]) - P(path.vertices[i]);
    const Vec3 b = P(path.vertices[after]) - P(path.vertices[i]);
    const double c = a.dot(b) / (a.norm() * b.norm());
    return 180.0 - std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
  }

  // The path index in [first, last] with the sharpest bend, ignoring the
  // first bend span of the walk (the start's own shape is not a bend of
  // the profile). With `concave`, only bends where the vertex lies behind
  // (lower z than) the chord between the points a bend span before and
  // after it: the bottom of the nose is a valley of the profile (nose
  // meeting lip or cheek), not the rounded tip or wing. *degrees < 0: none.
  int SharpestBend(const Path& path,
                   int first,
                   int last,
                   double* degrees,
                   bool concave = false) const {
    int best = first;
    *degrees = -1;
    const double span = o_.bend_span * diagonal_;
    const int n = static_cast<int>(path.vertices.size());
    for (int i = first; i <= last; ++i) {
      if (path.arc[i] < span && i < last) continue;
      if (concave) {
        int before = i, after = i;
        while (before > 0 && path.arc[i] - path.arc[before] < span) --before;
        while (after + 1 < n && path.arc[after] - path.arc[i] < span) ++after;
        const double chord_z =
            0.5 * (P(path.vertices[before]).z() + P(path.vertices[after]).z());
        if (!(P(path.vertices[i]).z() < chord_z)) continue;
      }
      const double bend = BendDegrees(path, i);
      if (bend > *degrees) {
        *degrees = bend;
        best = i;
      }
    }
    return best;
  }

  static Vec3 Downward(double side, double angle_deg) {
    const double a = angle_deg * kPi / 180.0;
    return Vec3(side * std::cos(a), -std::sin(a), 0);
  }

  std::string Steps(const Path& path, int index) const {
    return std::to_string(index) + " of " +
           std::to_string(path.vertices.size() - 1) + " steps";
  }

  // ---- the rules ----------------------------------------------------------

  // Rule 1. Tip of the nose: the vertex with the highest z-value.
  void Rule01NoseTip() {
    const auto [v, isolation] = Extreme(Vec3::UnitZ());
    if (v < 0) {
      Missing("nose_tip", "no vertex on a face");
      return;
    }
    Found("nose_tip", v, "rule 1: highest z", isolation);
    midline_x_ = P(v).x();
    Box3 box;
    for (int w = 0; w < mesh_.num_vertices(); ++w) {
      if (active_[w]) box.extend(P(w));
    }
    if (std::abs(midline_x_ - box.center().x()) > 0.1 * box.sizes().x()) {
      Warn(
          "the highest-z vertex is " +
          Fmt("%.0f %% of the width",
              100 * std::abs(midline_x_ - box.center().x()) / box.sizes().x()) +
          " off the centre of the bounding box: not a human-like nose?");
    }
  }

  // Rule 2. Top of the head: the vertex with the highest y-value.
  void Rule02HeadTop() {
    const auto [v, isolation] = Extreme(Vec3::UnitY());
    if (v < 0) return Missing("head_top", "no vertex on a face");
    std::string method = "rule 2: highest y";
    if (boundary_[v]) method += " (a boundary vertex: the mesh is cut there)";
    FoundCap("head_top", v, Vec3::UnitY(), method,
             boundary_[v] ? 0.5 * isolation : isolation);
  }

  // A flat extreme (the crown, the side of the head) has no well-defined
  // highest vertex: two tessellations of one head pick vertices centimetres
  // apart. The landmark is the centroid of the cap within extreme_cap of
  // the extreme, put on the surface (the extreme vertex is kept as
  // nearest_vertex).
  void FoundCap(const std::string& name,
                int v,
                const Vec3& direction,
                std::string method,
                double confidence,
                double min_y = -std::numeric_limits<double>::infinity(),
                double max_y = std::numeric_limits<double>::infinity()) {
    const double top = direction.dot(P(v));
    Vec3 centroid = Vec3::Zero();
    int count = 0;
    for (int w = 0; w < mesh_.num_vertices(); ++w) {
      if (active_[w] && P(w).y() >= min_y && P(w).y() <= max_y &&
          direction.dot(P(w)) >= top - o_.extreme_cap * diagonal_) {
        centroid += P(w);
        ++count;
      }
    }
    centroid /= count;
    if (!tree_) tree_ = std::make_unique<AabbTree>(mesh_.topology, p_);
    const auto hit = tree_->ClosestPoint(centroid);
    if (count < 2 || !hit) return Found(name, v, method, confidence);
    FoundLandmark lm;
    lm.name = name;
    lm.vertex = -1;
    lm.nearest_vertex = v;
    lm.position = hit->point;
    lm.point.triangle = hit->triangle;
    lm.point.barycentric = hit->barycentric;
    lm.method = method + ", centroid of the " + std::to_string(count) +
                " vertices within " +
                Fmt("%.1f %% of the diagonal of it", 100 * o_.extreme_cap);
    lm.confidence = std::clamp(confidence, 0.0, 1.0);
    result_.found.push_back(std::move(lm));
  }

  // A landmark at a surface point near `position` (snapped onto the mesh),
  // with `near` as its nearest vertex.
  void FoundPoint(const std::string& name,
                  const Vec3& position,
                  int near,
                  const std::string& method,
                  double confidence) {
    if (!tree_) tree_ = std::make_unique<AabbTree>(mesh_.topology, p_);
    const auto hit = tree_->ClosestPoint(position);
    if (!hit) return Found(name, near, method, confidence);
    FoundLandmark lm;
    lm.name = name;
    lm.vertex = -1;
    lm.nearest_vertex = near;
    lm.position = hit->point;
    lm.point.triangle = hit->triangle;
    lm.point.barycentric = hit->barycentric;
    lm.method = method;
    lm.confidence = std::clamp(confidence, 0.0, 1.0);
    result_.found.push_back(std::move(lm));
  }

  // Rule 3 (the paper's right ear with its +X to the right; ours is the
  // subject's left at +X). Side of the face: the vertex with the highest x.
  void Rule03SideLeft() { Side("side_left", 1.0, "rule 3: highest x"); }

  // Rule 4. The other side: the vertex with the lowest x-value.
  void Rule04SideRight() { Side("side_right", -1.0, "rule 4: lowest x"); }

  // The paper's meshes are heads; ours may carry a neck and shoulders (ICT,
  // busts), whose extreme x is the shoulder, centimetres below the ear.
  // The ears lie at about the height of the nose: the search is kept to
  // the band from a quarter of the nose-tip-to-head-top height H below the
  // nose tip to H/2 above it (a head alone has its extreme x there anyway).
  void Side(const std::string& name, double sign, const std::string& method) {
    double min_y = -std::numeric_limits<double>::infinity();
    double max_y = std::numeric_limits<double>::infinity();
    std::string how = method;
    if (Has("nose_tip") && Has("head_top")) {
      const double nose = P(VertexOf("nose_tip")).y();
      const double h = result_.found[result_.Find("head_top")].position.y() - nose;
      if (h > 0) {
        min_y = nose - 0.25 * h;
        max_y = nose + 0.5 * h;
        how += " at ear height (nose tip − H/4 .. + H/2, H = nose tip to head top)";
      }
    }
    const auto [v, isolation] = Extreme(Vec3(sign, 0, 0), min_y, max_y);
    if (v < 0) return Missing(name, "no vertex on a face at ear height");
    FoundCap(name, v, Vec3(sign, 0, 0), how, isolation, min_y, max_y);
  }

  // Rule 5. Top of the nose (between the eyes): from the nose tip up the
  // ridge, the vertex with the local minimum z-value.
  void Rule05NoseTop() {
    if (!Needs("nose_top", {"nose_tip"})) return;
    const Path path =
        WalkAlong("nose_top", VertexOf("nose_tip"), Vec3::UnitY());
    const Extremum plain = LocalExtremum(path, 0, -1);
    if (!plain.confirmed) {
      // A forehead that recedes faster than the bridge has no local min z
      // above the nose; the top of the nose is then the deepest point of
      // the profile under its chords from the tip (the same concavity,
      // with the forehead's slope taken out).
      double depth = 0;
      const int i = DeepestUnderChord(path, &depth);
      if (i > 0 && depth > o_.extremum_hysteresis * diagonal_) {
        Found("nose_top", path.vertices[i],
              "rule 5: walk up the ridge from nose_tip; no local min z (the "
              "forehead recedes): the deepest point under the chords from "
              "the tip (" +
                  Steps(path, i) + Fmt(", %.2f deep)", depth),
              std::min(1.0, depth / (4 * o_.extremum_hysteresis * diagonal_)) *
                  0.8);
        return;
      }
    }
    std::string note;
    const Extremum x = WalkedExtremum("nose_top", path, 0, -1, &note);
    if (x.index < 0) return;
    Found("nose_top", path.vertices[x.index],
          "rule 5: walk up the ridge from nose_tip, local min z (" +
              Steps(path, x.index) + ")" + note,
          ExtremumConfidence(x));
  }

  // Rules 6 and 7. Eye sockets near the nose: from the top of the nose down
  // to the side, the vertex with the local minimum z-value.
  void Rule06EyeSocketLeft() { EyeSocket("eye_socket_left", 1.0, 6); }
  void Rule07EyeSocketRight() { EyeSocket("eye_socket_right", -1.0, 7); }

  void EyeSocket(const std::string& name, double side, int rule) {
    if (!Needs(name, {"nose_top"})) return;
    const Path path = WalkAlong(name, VertexOf("nose_top"),
                                Downward(side, o_.eye_walk_angle_deg));
    std::string note;
    const Extremum x = WalkedExtremum(name, path, 0, -1, &note);
    if (x.index < 0) return;
    if (x.index == 0) {
      return Missing(name, "the walk from nose_top found no dip beside it");
    }
    Found(name, path.vertices[x.index],
          "rule " + std::to_string(rule) + ": walk from nose_top down to the " +
              (side > 0 ? "left" : "right") + ", local min z (" +
              Steps(path, x.index) + ")" + note,
          ExtremumConfidence(x));
  }

  // Rule 8. Bottom of the nose (top of the furrow): from the nose tip down
  // toward the centre of the lips to the local minimum z; on the way, the
  // vertex with the biggest angle formed by its two neighbours.
  // The centreline section first (the same curve on every tessellation);
  // where it runs into the mouth or finds no bend (a flat upper lip) the
  // edge walk with its chord fallback.
  void Rule08NoseBottom() {
    if (!Needs("nose_bottom", {"nose_tip"})) return;
    if (NoseBottomSection("nose_bottom", Vec3(0, -1, 0), "the centreline", 8,
                          /*report_missing=*/false, kSectionSpans)) {
      return;
    }
    NoseBottom("nose_bottom", Vec3(0, -1, 0), 8);
  }

  // Rules 9 and 10. Bottom left/right of the nose: the same, walking down to
  // that side of the nose.
  void Rule09NoseBottomLeft() {
    if (!Needs("nose_bottom_left", {"nose_tip"})) return;
    NoseBottomSide("nose_bottom_left", 1, 9);
  }
  void Rule10NoseBottomRight() {
    if (!Needs("nose_bottom_right", {"nose_tip"})) return;
    NoseBottomSide("nose_bottom_right", -1, 10);
  }

  // One point of a section of the surface.
  struct SectionPoint {
    Vec3 position;
    SurfacePoint point;
    int vertex = -1;  // the hit triangle's vertex with the largest weight
    double arc = 0;   // along the section from its start
  };

  // The front of the surface along the horizontal unit direction `h` from
  // `start`: every quarter mean edge length, the first hit of a ray cast
  // toward −z from in front of the mesh at start + s·h; up to max_arc of
  // section length. This is the surface's section by the vertical plane
  // through `start` along h (its front sheet), whatever the tessellation.
  std::vector<SectionPoint> FrontSection(const Vec3& start,
                                         const Vec3& h,
                                         double max_arc,
                                         bool* ran_off) {
    if (!tree_) tree_ = std::make_unique<AabbTree>(mesh_.topology, p_);
    const double z_front = BoundingBox(p_).max().z() + 0.1 * diagonal_;
    const double ds = std::max(0.25 * mean_edge_, 1e-4 * diagonal_);
    std::vector<SectionPoint> section;
    *ran_off = false;
    const Triangles& tris = mesh_.topology.triangles();
    for (int k = 0; k <= o_.max_walk_steps; ++k) {
      const Vec3 q = start + k * ds * h;
      const auto hit =
          tree_->Raycast(Vec3(q.x(), q.y(), z_front), -Vec3::UnitZ());
      int best = -1;
      if (hit) {
        int corner = 0;
        hit->barycentric.maxCoeff(&corner);
        best = tris(hit->triangle.value(), corner);
      }
      // The first hit from in front faces the viewer on an outward mesh; a
      // hit that faces away is the inside of the head seen through a hole.
      const auto facing = [&]() {
        const int t = hit->triangle.value();
        const Vec3 a = P(tris(t, 0)), b = P(tris(t, 1)), c = P(tris(t, 2));
        return (b - a).cross(c - a).z() > 0;
      };
      if (!hit || !active_[best] || !facing()) {
        *ran_off = true;  // a hole or the edge of the mesh
        break;
      }
      SectionPoint sp;
      sp.position = hit->point;
      sp.point.triangle = hit->triangle;
      sp.point.barycentric = hit->barycentric;
      sp.vertex = best;
      sp.arc = section.empty()
                   ? 0.0
                   : section.back().arc +
                         (hit->point - section.back().position).norm();
      if (sp.arc > max_arc) break;
      section.push_back(sp);
    }
    return section;
  }

  // Rules 9 and 10 on the section of the surface down the side of the nose.
  // NOTE: a greedy walk over edges cannot keep to a line at 45° on a
  // regular grid (it steps in stairs, and each stair is a bump of z that
  // passes for a local minimum); the section is the same curve on every
  // tessellation. Along it: the first local min z (or, where the cheek
  // recedes faster than the nose side, so there is none on the nose, the
  // end of nose_walk_length), and before it "the vertex with the biggest
  // angle formed by two neighbours", the sharpest concave bend (the nose
  // meeting the cheek).
  void NoseBottomSide(const std::string& name, double side, int rule) {
    NoseBottomSection(
        name, Downward(side, o_.nose_side_walk_angle_deg),
        std::string("the side of the nose, ") + (side > 0 ? "left" : "right"),
        rule, /*report_missing=*/true, kSectionSpans);
  }

  // The section rule for the nose bottoms (8–10) along horizontal
  // direction h from the tip. False if nothing was found (reported missing
  // only with report_missing).
  bool NoseBottomSection(const std::string& name,
                         const Vec3& direction,
                         const std::string& where,
                         int rule,
                         bool report_missing,
                         double spans) {
    const Vec3 h = direction.normalized();
    const auto fail = [&](const std::string& reason) {
      if (report_missing) Missing(name, reason);
      return false;
    };
    bool ran_off = false;
    const std::vector<SectionPoint> sec =
        FrontSection(result_.found[result_.Find("nose_tip")].position, h,
                     o_.nose_walk_length * diagonal_, &ran_off);
    const int n = static_cast<int>(sec.size());
    if (n < 3) {
      return fail("rule " + std::to_string(rule) + ": the section down " +
                  where + " leaves the mesh at once");
    }
    // First local min of z, confirmed by the hysteresis.
    const double hyst = o_.extremum_hysteresis * diagonal_;
    int low = 0;
    bool confirmed = false;
    double turn = 0;
    for (int i = 1; i < n && !confirmed; ++i) {
      if (sec[i].position.z() < sec[low].position.z()) {
        low = i;
      } else if (sec[i].position.z() - sec[low].position.z() > hyst) {
        confirmed = true;
        turn = sec[i].position.z() - sec[low].position.z();
      }
    }
    std::string note;
    double confidence = 1;
    if (!confirmed) {
      low = n - 1;
      if (ran_off) {
        return fail("rule " + std::to_string(rule) + ": the section down " +
                    where + " runs into a hole or the mesh's edge " +
                    Fmt("%.2f from the tip", sec[low].arc) +
                    ", before any local min z");
      } else {
        note =
            "; no local min z within nose_walk_length of the tip (the "
            "cheek recedes): the bend up to there";
        confidence = 0.5;
      }
    } else {
      confidence = std::max(0.25, std::min(1.0, turn / (4 * hyst)));
    }
    const double span = spans * o_.bend_span * diagonal_;
    int best = -1;
    double best_bend = 0;
    for (int i = 1; i <= low; ++i) {
      if (sec[i].arc < span) continue;  // the tip's own roundness
      int before = i, after = i;
      while (before > 0 && sec[i].arc - sec[before].arc < span) --before;
      while (after + 1 < n && sec[after].arc - sec[i].arc < span) ++after;
      if (before == i || after == i) continue;
      const Vec3 a = sec[before].position - sec[i].position;
      const Vec3 b = sec[after].position - sec[i].position;
      if (!(sec[i].position.z() <
            0.5 * (sec[before].position.z() + sec[after].position.z()))) {
        continue;  // convex: the tip or the wing, not the bottom
      }
      const double c = a.dot(b) / (a.norm() * b.norm());
      const double bend =
          180.0 - std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
      if (bend > best_bend) {
        best_bend = bend;
        best = i;
      }
    }
    if (best < 0) {
      return fail("rule " + std::to_string(rule) +
                  ": no concave bend on the section from nose_tip down " +
                  where + " before the local min z");
    }
    FoundPoint(name, sec[best].position, sec[best].vertex,
               "rule " + std::to_string(rule) +
                   ": section of the surface from nose_tip down " + where +
                   ", to the local min z (" + Fmt("%.2f along", sec[low].arc) +
                   "), sharpest concave "
                   "bend " +
                   Fmt("%.0f deg", best_bend) + Fmt(" at %.2f", sec[best].arc) +
                   note,
               confidence * std::min(1.0, best_bend / 45.0));
    return true;
  }

  void NoseBottom(const std::string& name, const Vec3& direction, int rule) {
    // The bottom of the nose is on the nose: the walk is kept within
    // nose_walk_length of the tip so that it cannot run off over the cheek.
    const Path path =
        WalkAlong(name, VertexOf("nose_tip"), std::vector<Vec3>{direction},
                  std::numeric_limits<double>::infinity(),
                  o_.nose_walk_length * diagonal_);
    std::string note;
    const Extremum x = WalkedExtremum(name, path, 0, -1, &note);
    if (x.index < 0) return;
    const double confidence = ExtremumConfidence(x);
    if (x.index < 1) return Missing(name, "the walk did not leave the tip");
    double bend = 0;
    const int i = SharpestBend(path, 1, x.index, &bend, /*concave=*/true);
    if (bend <= 0) {
      return Missing(name,
                     "no concave bend between nose_tip and the local "
                     "min z (" +
                         Steps(path, x.index) + ")");
    }
    Found(name, path.vertices[i],
          "rule " + std::to_string(rule) + ": walk down from nose_tip to the " +
              "local min z (" + Steps(path, x.index) + "), sharpest concave " +
              "bend " + Fmt("%.0f deg", bend) + " at step " +
              std::to_string(i) + note,
          confidence * std::min(1.0, bend / 45.0));
  }

  // Rule 11. Lip contact line: the duplicated vertices (the paper), else the
  // mouth boundary loop of an open-slit mesh. Gives the mouth corners and
  // lip_upper_NN / lip_lower_NN.
  void Rule11LipContactLine() {
    const std::vector<std::string> names = LipNames();
    if (!Has("nose_tip")) {
      for (const auto& n : names) Missing(n, "needs nose_tip");
      return;
    }
    if (!DuplicatedLipLine() && !OpenSlitLipLine()) {
      for (const auto& n : names) {
        Missing(n,
                "rule 11: no lip contact line (no chain of duplicated "
                "vertices and no mouth boundary loop below the nose)");
      }
      return;
    }
    result_.lips = lips_.kind;
    const std::string how = lips_.kind == "duplicated"
                                ? "rule 11: duplicated-vertex contact line"
                                : "rule 11: mouth boundary loop";
    Found("mouth_corner_right", lips_.upper.front(),
          how + ", its end at lowest x", 1.0);
    Found("mouth_corner_left", lips_.upper.back(),
          how + ", its end at highest x", 1.0);
    LipPoints("lip_upper_", lips_.upper, how + ", upper lip");
    LipPoints("lip_lower_", lips_.lower, how + ", lower lip");
  }

  std::vector<std::string> LipNames() const {
    std::vector<std::string> names = {"mouth_corner_right",
                                      "mouth_corner_left"};
    for (const char* side : {"lip_upper_", "lip_lower_"}) {
      for (int k = 0; k < o_.lip_points_per_side; ++k)
        names.push_back(LipName(side, k));
    }
    return names;
  }
  static std::string LipName(const std::string& prefix, int k) {
    return prefix + (k < 10 ? "0" : "") + std::to_string(k);
  }

  // Evenly spaced by arc length strictly between the corners.
  void LipPoints(const std::string& prefix,
                 const std::vector<int>& line,
                 const std::string& how) {
    std::vector<double> arc{0};
    for (std::size_t i = 1; i < line.size(); ++i) {
      arc.push_back(arc.back() + (P(line[i]) - P(line[i - 1])).norm());
    }
    const int n = o_.lip_points_per_side;
    for (int k = 0; k < n; ++k) {
      const double s = arc.back() * (k + 1) / (n + 1);
      std::size_t best = 0;
      for (std::size_t i = 0; i < line.size(); ++i) {
        if (std::abs(arc[i] - s) < std::abs(arc[best] - s)) best = i;
      }
      const double error =
          std::abs(arc[best] - s) / std::max(arc.back(), 1e-300);
      Found(LipName(prefix, k), line[best],
            how + Fmt(", %.0f %% of the way from the right corner",
                      100.0 * (k + 1) / (n + 1)),
            std::max(0.25, 1.0 - 4 * error));
    }
  }

  // +1 if v's neighbours lie mostly above it (v is on the upper lip), −1
  // below, 0 undecided.
  int LipSide(int v) const {
    double above = 0;
    for (int w : mesh_.topology.VertexNeighbors(VertexId(v))) {
      above += P(w).y() - P(v).y();
    }
    return above > 0 ? 1 : (above < 0 ? -1 : 0);
  }

  bool DuplicatedLipLine() {
    const double y_limit = P(VertexOf("nose_tip")).y();
    struct Pair {
      int upper, lower;
    };
    std::vector<Pair> pairs;
    for (const auto& g :
         DuplicateVertexGroups(p_, o_.duplicate_tolerance * diagonal_)) {
      if (g.size() != 2) continue;
      const int a = g[0].value(), b = g[1].value();
      if (!active_[a] || !active_[b] || P(a).y() >= y_limit) continue;
      const int sa = LipSide(a), sb = LipSide(b);
      if (sa == sb || sa == 0 || sb == 0) continue;
      pairs.push_back(sa > 0 ? Pair{a, b} : Pair{b, a});
    }
    if (pairs.size() < 3) return false;
    // The largest chain of pairs whose upper copies are joined by edges.
    std::map<int, int> pair_of_upper;
    for (std::size_t i = 0; i < pairs.size(); ++i)
      pair_of_upper[pairs[i].upper] = i;
    std::vector<int> label(pairs.size(), -1);
    std::vector<int> best_chain;
    for (std::size_t s = 0; s < pairs.size(); ++s) {
      if (label[s] >= 0) continue;
      std::vector<int> chain{static_cast<int>(s)}, stack{static_cast<int>(s)};
      label[s] = static_cast<int>(s);
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        for (int w : mesh_.topology.VertexNeighbors(VertexId(pairs[i].upper))) {
          auto it = pair_of_upper.find(w);
          if (it == pair_of_upper.end() || label[it->second] >= 0) continue;
          label[it->second] = static_cast<int>(s);
          chain.push_back(it->second);
          stack.push_back(it->second);
        }
      }
      if (chain.size() > best_chain.size()) best_chain = chain;
    }
    if (best_chain.size() < 3) return false;
    std::sort(best_chain.begin(), best_chain.end(), [&](int a, int b) {
      return P(pairs[a].upper).x() < P(pairs[b].upper).x();
    });
    LipLine line;
    line.kind = "duplicated";
    for (int i : best_chain) {
      line.upper.push_back(pairs[i].upper);
      line.lower.push_back(pairs[i].lower);
    }
    // A corner is a single vertex next to both copies of the end pair,
    // further out; without one the end pair itself is the corner.
    const auto corner = [&](const Pair& end, double outward) {
      for (int w : mesh_.topology.VertexNeighbors(VertexId(end.upper))) {
        const auto lower = mesh_.topology.VertexNeighbors(VertexId(end.lower));
        if (std::find(lower.begin(), lower.end(), w) != lower.end() &&
            outward * (P(w).x() - P(end.upper).x()) > 0) {
          return w;
        }
      }
      return -1;
    };
    const int right = corner(pairs[best_chain.front()], -1);
    const int left = corner(pairs[best_chain.back()], 1);
    if (right >= 0) {
      line.upper.insert(line.upper.begin(), right);
      line.lower.insert(line.lower.begin(), right);
    }
    if (left >= 0) {
      line.upper.push_back(left);
      line.lower.push_back(left);
    }
    lips_ = std::move(line);
    return true;
  }

  bool OpenSlitLipLine() {
    const Vec3 tip = P(VertexOf("nose_tip"));
    const Box3 box = BoundingBox(p_);
    const Vec3 size = box.sizes();
    double best_distance = std::numeric_limits<double>::infinity();
    std::vector<VertexId> best;
    for (const auto& loop : mesh_.topology.BoundaryLoops()) {
      if (loop.size() < 4 || !active_[loop.front().value()]) continue;
      Vec3 centroid = Vec3::Zero();
      Box3 lb;
      for (VertexId v : loop) {
        centroid += P(v.value());
        lb.extend(P(v.value()));
      }
      centroid /= static_cast<double>(loop.size());
      const Vec3 ls = lb.sizes();
      // A mouth: below the nose tip, on the midline, in front, wider than
      // tall, and not the outline of the whole face.
      const double centre_x = box.center().x();
      if (centroid.y() >= tip.y() || lb.min().x() >= midline_x_ ||
          lb.max().x() <= midline_x_ || lb.min().x() >= centre_x ||
          lb.max().x() <= centre_x ||
          std::abs(centroid.x() - midline_x_) > 0.1 * size.x() ||
          centroid.z() < tip.z() - 0.4 * size.z() || ls.x() <= ls.y() ||
          ls.x() > 0.6 * size.x()) {
        continue;
      }
      const double distance = (centroid - tip).norm();
      if (distance < best_distance) {
        best_distance = distance;
        best = loop;
      }
    }
    if (best.empty()) return false;
    const int n = static_cast<int>(best.size());
    int right = 0, left = 0;
    for (int i = 0; i < n; ++i) {
      if (P(best[i].value()).x() < P(best[right].value()).x()) right = i;
      if (P(best[i].value()).x() > P(best[left].value()).x()) left = i;
    }
    // The two arcs of the loop between the corners, each right → left.
    std::vector<int> arc_a, arc_b;
    for (int i = right;; i = (i + 1) % n) {
      arc_a.push_back(best[i].value());
      if (i == left) break;
    }
    for (int i = right;; i = (i - 1 + n) % n) {
      arc_b.push_back(best[i].value());
      if (i == left) break;
    }
    const auto mean_y = [&](const std::vector<int>& arc) {
      double y = 0;
      for (int v : arc) y += P(v).y();
      return y / arc.size();
    };
    lips_.kind = "open_slit";
    const bool a_upper = mean_y(arc_a) > mean_y(arc_b);
    lips_.upper = a_upper ? arc_a : arc_b;
    lips_.lower = a_upper ? arc_b : arc_a;
    return true;
  }

  // The vertex of a lip line closest to the midline (its centre).
  int LipCentre(const std::vector<int>& line) const {
    int best = line.front();
    for (int v : line) {
      if (std::abs(P(v).x() - midline_x_) <
          std::abs(P(best).x() - midline_x_)) {
        best = v;
      }
    }
    return best;
  }

  // Rule 12. Top of the lip: from the centre of the upper lip contact line
  // up the centreline, the vertex with the local maximum z-value.
  void Rule12LipTop() {
    if (lips_.kind == "none") {
      return Missing("lip_top", "needs the lip contact line (rule 11)");
    }
    // The top of the lip is below the bottom of the nose: the walk stops
    // there rather than climbing the nose.
    const double lip_top_max_y = Has("nose_bottom")
                                     ? P(VertexOf("nose_bottom")).y()
                                     : std::numeric_limits<double>::infinity();
    const Path path = WalkAlong("lip_top", LipCentre(lips_.upper),
                                std::vector<Vec3>{Vec3::UnitZ(), Vec3::UnitY()},
                                lip_top_max_y);
    const Extremum plain = LocalExtremum(path, 0, 1);
    if (!plain.confirmed && path.hit_bound && path.vertices.size() > 2) {
      // The profile rises all the way to the nose (a flat upper lip): the
      // top of the lip is then the point furthest out (in z) above the
      // chord from the lip line to the bottom of the nose.
      const int last = static_cast<int>(path.vertices.size()) - 1;
      double height = 0;
      const int i = FurthestFromChord(path, 0, last, 1, &height);
      if (i > 0 && height > 0) {
        Found("lip_top", path.vertices[i],
              "rule 12: walk up the centreline from the upper lip line to "
              "nose_bottom; no local max z (the profile keeps rising): the "
              "point furthest above the chord (" +
                  Steps(path, i) + Fmt(", %.2f)", height),
              0.5 * std::min(1.0, height / (4 * o_.extremum_hysteresis *
                                            diagonal_)));
        return;
      }
    }
    std::string note;
    const Extremum x = WalkedExtremum("lip_top", path, 0, 1, &note);
    if (x.index < 0) return;
    Found("lip_top", path.vertices[x.index],
          "rule 12: walk up the centreline from the upper lip line, local "
          "max z (" +
              Steps(path, x.index) + ")" + note,
          ExtremumConfidence(x));
  }

  // Rule 13. Bottom of the lip: from the centre of the lower lip down the
  // centreline, the local minimum z after passing the local maximum.
  //
  // NOTE: the walk is the paper's, but the point it returns is the bottom
  // border of the lower lip, not the dip (mentolabial sulcus) the walk stops
  // at: the paper's label is "bottom of the lip", the point the references
  // mark (dlib 57, MediaPipe 17) is the lower vermilion border, and the dip
  // is a shallow trough whose lowest vertex slides along it from one
  // tessellation to the next. The border is where the profile has come down
  // half of the depth from the lower lip's crest (the local max z) to the
  // dip (the local min z): a surface point interpolated on the walk, so it
  // does not depend on where the vertices happen to be. The dip is kept as
  // the start of rule 14 (the paper: "from the bottom of the lip, search
  // downward ... local maximum z").
  void Rule13LipBottom() {
    if (lips_.kind == "none") {
      return Missing("lip_bottom", "needs the lip contact line (rule 11)");
    }
    const Path path =
        WalkAlong("lip_bottom", LipCentre(lips_.lower),
                  std::vector<Vec3>{Vec3::UnitZ(), -Vec3::UnitY()});
    std::string note;
    const Extremum top = WalkedExtremum("lip_bottom", path, 0, 1, &note);
    if (top.index < 0) return;
    const Extremum x = WalkedExtremum("lip_bottom", path, top.index, -1, &note);
    if (x.index < 0) return;
    sulcus_vertex_ = path.vertices[x.index];
    const double z_half =
        0.5 * (P(path.vertices[top.index]).z() + P(path.vertices[x.index]).z());
    Vec3 border = P(path.vertices[x.index]);
    int near = x.index;
    for (int i = top.index; i < x.index; ++i) {
      const Vec3 a = P(path.vertices[i]), b = P(path.vertices[i + 1]);
      if (a.z() >= z_half && b.z() < z_half) {
        const double t = (a.z() - z_half) / (a.z() - b.z());
        border = a + t * (b - a);
        near = t < 0.5 ? i : i + 1;
        break;
      }
    }
    FoundPoint("lip_bottom", border, path.vertices[near],
               "rule 13: walk down the centreline from the lower lip line to "
               "the local min z (" +
                   Steps(path, x.index) + ") after the local max z (step " +
                   std::to_string(top.index) +
                   "); the lower lip's border half-way down from that max to "
                   "that min" +
                   note,
               ExtremumConfidence(x));
  }

  // Rule 14. Chin: from the bottom of the lip down the centreline, the
  // vertex with the local maximum z-value.
  //
  // NOTE: the local max z is the most forward point of the chin
  // (pogonion). The paper's rule 15 says of the two sharpest bends below
  // the chin that "the other one should be near the chin point", i.e. its
  // chin is where the front of the chin turns under it, the menton (which
  // is also what dlib 8 and MediaPipe 152 mark). The walk goes on from the
  // local max z to the point where the profile faces half forward, half
  // down: the first local maximum of (z − y), the chin's extreme toward
  // (0, −1, 1)/√2. Like rules 1–4 this is an extreme in a direction, not a
  // curvature, so it is stable across tessellations.
  void Rule14Chin() {
    if (!Needs("chin", {"lip_bottom"})) return;
    const int start =
        sulcus_vertex_ >= 0 ? sulcus_vertex_ : VertexOf("lip_bottom");
    // The direction leans back so that the walk keeps making progress where
    // the chin turns under toward the throat.
    const Path path = WalkAlong("chin", start, Vec3(0, -1, -0.3));
    std::string note;
    const Extremum forward = WalkedExtremum("chin", path, 0, 1, &note);
    if (forward.index < 0) return;
    pogonion_vertex_ = path.vertices[forward.index];
    const auto halfway_down = [](const Vec3& p) { return p.z() - p.y(); };
    const Extremum x = LocalMax(path, forward.index, halfway_down);
    if (!x.confirmed && !(path.hit_boundary && x.index > forward.index)) {
      return Missing("chin",
                     "rule 14: below the local max z of the chin (step " +
                         std::to_string(forward.index) +
                         ") the walk found no point facing half down "
                         "(no local max of z - y; " +
                         std::to_string(path.vertices.size() - 1) + " steps)");
    }
    Found("chin", path.vertices[x.index],
          "rule 14: walk down the centreline from the dip below the lip, "
          "local max z (step " +
              std::to_string(forward.index) +
              "), then on to where the chin faces half down, the local max "
              "of z - y (" +
              Steps(path, x.index) + ")" +
              (x.confirmed ? "" : ", the end of the mesh there") + note,
          x.confirmed ? ExtremumConfidence(x) : 0.5 * ExtremumConfidence(x));
  }

  // Rule 15. Throat: from the chin down the centreline to the local minimum
  // z (or the end of the neck); of the two sharpest bends on the way, the
  // one with the smaller z (the other is under the chin).
  void Rule15Throat() {
    if (!Needs("throat", {"chin"})) return;
    // Under the chin the centreline runs back more than down: the walk
    // direction leans back so that it still makes progress there.
    // It starts from the chin's most forward point (rule 14's local max z),
    // so that the bend where the chin turns under is one of the two bends.
    const int start =
        pogonion_vertex_ >= 0 ? pogonion_vertex_ : VertexOf("chin");
    const Path p = WalkAlong("throat", start, Vec3(0, -1, -0.7));
    const Extremum x = LocalExtremum(p, 0, -1);
    const int last =
        x.confirmed ? x.index : static_cast<int>(p.vertices.size()) - 1;
    const double drop = P(p.vertices.front()).y() - P(p.vertices[last]).y();
    if (drop < 0.05 * diagonal_) {
      return Missing(
          "throat", "the centreline below the chin ends after " +
                        Fmt("%.1f %% of the diagonal", 100 * drop / diagonal_) +
                        " (a face mask or a cut under the chin)");
    }
    // The two sharpest bends at least 2 bend spans apart.
    std::vector<std::pair<double, int>> bends;
    for (int i = 1; i <= last; ++i) bends.push_back({BendDegrees(p, i), i});
    std::sort(bends.rbegin(), bends.rend());
    if (bends.empty() || bends.front().first <= 0) {
      return Missing("throat", "no bend along the walk below the chin");
    }
    const int first = bends.front().second;
    int second = -1;
    for (const auto& [bend, i] : bends) {
      if (std::abs(p.arc[i] - p.arc[first]) > 2 * o_.bend_span * diagonal_) {
        second = i;
        break;
      }
    }
    int throat = first;
    if (second >= 0 && P(p.vertices[second]).z() < P(p.vertices[first]).z()) {
      throat = second;
    }
    if (p.hit_boundary && !x.confirmed &&
        p.arc.back() - p.arc[throat] < 3 * o_.bend_span * diagonal_) {
      return Missing("throat",
                     "the centreline below the chin reaches the mesh boundary "
                     "right after its sharpest bend (a face mask cut under "
                     "the chin)");
    }
    Found("throat", p.vertices[throat],
          "rule 15: walk down the centreline from chin (" +
              std::to_string(last) + " steps" +
              (x.confirmed ? ", to the local min z" : ", to the end") +
              "), of the two sharpest bends the one with smaller z",
          (second >= 0 ? 1.0 : 0.5) * std::min(1.0, bends.front().first / 45));
  }

  const Mesh& mesh_;
  const Vertices& p_;
  const LandmarkSearchOptions& o_;
  LandmarkSearchResult result_;
  double diagonal_ = 0;
  double mean_edge_ = 0;
  double midline_x_ = 0;
  std::vector<bool> active_, boundary_;
  std::vector<std::vector<int>> neighbors_;
  LipLine lips_;
  std::unique_ptr<AabbTree> tree_;  // for FoundCap, built on first use
  int sulcus_vertex_ = -1;          // rule 13's local min z (start of rule 14)
  int pogonion_vertex_ = -1;        // rule 14's local max z (start of rule 15)
};

}  // namespace

bool LandmarkSearchOptions::Check(std::string* why) const {
  const auto fail = [&](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (!(degenerate_edge_ratio >= 0 && degenerate_edge_ratio < 1)) {
    return fail("degenerate_edge_ratio must be in [0, 1)");
  }
  if (!(extremum_hysteresis > 0 && extremum_hysteresis < 0.2)) {
    return fail("extremum_hysteresis must be in (0, 0.2)");
  }
  if (!(bend_span > 0 && bend_span < 0.2)) {
    return fail("bend_span must be in (0, 0.2)");
  }
  if (max_walk_steps < 1) return fail("max_walk_steps must be >= 1");
  if (!(nose_walk_length > 0)) return fail("nose_walk_length must be > 0");
  if (!(extreme_cap >= 0 && extreme_cap < 0.1)) {
    return fail("extreme_cap must be in [0, 0.1)");
  }
  if (lip_points_per_side < 0 || lip_points_per_side > 99) {
    return fail("lip_points_per_side must be in [0, 99]");
  }
  if (!(duplicate_tolerance >= 0 && duplicate_tolerance < 0.01)) {
    return fail("duplicate_tolerance must be in [0, 0.01)");
  }
  if (!(eye_walk_angle_deg > 0 && eye_walk_angle_deg < 90) ||
      !(nose_side_walk_angle_deg > 0 && nose_side_walk_angle_deg < 90)) {
    return fail("walk angles must be in (0, 90) degrees");
  }
  return true;
}

int LandmarkSearchResult::Find(const std::string& name) const {
  for (std::size_t i = 0; i < found.size(); ++i) {
    if (found[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

LandmarkSet LandmarkSearchResult::ToLandmarkSet() const {
  LandmarkSet set;
  for (const FoundLandmark& f : found) {
    Landmark lm;
    lm.name = f.name;
    lm.point = f.point;
    lm.position = f.position;
    lm.vertex = f.vertex;
    set.landmarks.push_back(std::move(lm));
  }
  return set;
}

std::string LandmarkSearchResult::BriefReport() const {
  std::ostringstream os;
  int manual = 0;
  for (const auto& f : found) manual += f.manual;
  os << found.size() << " landmarks found (" << manual << " manual), "
     << missing.size() << " missing; lip contact line: " << lips << "; "
     << degenerate_triangles << " degenerate triangles skipped\n";
  for (const auto& m : missing)
    os << "  missing " << m.name << ": " << m.reason << "\n";
  for (const auto& w : warnings) os << "  warning: " << w << "\n";
  return os.str();
}

LandmarkSearchResult SearchLandmarks(const Mesh& mesh,
                                     const LandmarkSearchOptions& options) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("landmark search options: " + why);
  }
  if (mesh.topology.empty() || mesh.num_vertices() == 0) {
    throw InvalidInputError("landmark search: the mesh has no faces");
  }
  if (mesh.topology.num_vertices() != mesh.num_vertices()) {
    throw InvalidInputError(
        "landmark search: topology and positions differ "
        "in vertex count");
  }
  if (!mesh.positions.allFinite()) {
    throw InvalidInputError("landmark search: non-finite vertex positions");
  }
  return LandmarkSearcher(mesh, options).Run();
}

namespace {

// The rotation (about the estimate's centre) that FindLandmarks applies to
// a mesh near the convention before the rules run: the rules walk along
// +Y, +Z and the x = 0 plane, and a few degrees of roll or yaw already
// move landmarks by centimetres (ICT's remeshing: an eye socket 8.8 cm
// off at 5 deg of yaw, 16 of 25 landmarks lost at 15 deg of roll). The
// mirror plane is what the estimate finds best (within 0.1 deg on ICT, 1.2
// deg on its remeshing), so roll and yaw are corrected whenever the
// detected left axis is more than max_roll_yaw_deg off +X. Pitch is not
// taken from the estimate: it comes from the principal axes and the nose's
// overhang, 1.6 deg off on upright ICT and 6.5 on its remeshing, and
// correcting by it made a 5-deg pitch worse (an eye socket 9.3 cm off
// instead of every landmark within 0.8 cm); FindLandmarks corrects pitch
// by the E-line instead. Identity: nothing to correct.
Mat3 SmallTiltCorrection(const OrientationEstimate& e,
                         const FindLandmarksOptions& o) {
  // The mirror plane's normal, signed toward +X: its sign comes from the
  // up and facing decisions, which may be wrong where the plane is not
  // (Suzanne: a perfect mirror plane at x = 0, facing read backwards).
  Vec3 left = e.left_in_mesh.normalized();
  if (left.x() < 0) left = -left;
  const double left_angle =
      std::acos(std::clamp(left.x(), -1.0, 1.0)) * 180.0 / kPi;
  if (!(left_angle > o.max_roll_yaw_deg)) return Mat3::Identity();
  return Eigen::Quaterniond::FromTwoVectors(left, Vec3::UnitX())
      .toRotationMatrix();
}

// The E-line (Ricketts' esthetic line, nose tip to chin) of a search, as
// its angle in degrees from -Y toward +Z in the y-z plane of `frame` (the
// found positions are in the mesh's frame; `frame` maps a direction into
// the searched copy). Unlike the principal axes or the nose's overhang it
// is a line between two points of the face, so it does not depend on the
// tessellation (upright: -19.1 deg on ICT, -21.1 on its remeshing, -20.4
// on MediaPipe, -22.1 / -23.5 on the built-in head's two tessellations,
// -24.3 / -23.9 on the long snout); NaN without a nose tip or chin (closed
// mouths: the chin needs the lip line).
double ELineDegrees(const LandmarkSearchResult& r, const Mat3& frame) {
  const int tip = r.Find("nose_tip");
  const int chin = r.Find("chin");
  if (tip < 0 || chin < 0) return std::numeric_limits<double>::quiet_NaN();
  const Vec3 d = frame * (r.found[chin].position - r.found[tip].position);
  if (!(d.y() < 0)) return std::numeric_limits<double>::quiet_NaN();
  return std::atan2(d.z(), -d.y()) * 180.0 / kPi;
}

Mat3 PitchBy(double degrees) {
  return Eigen::AngleAxisd(degrees * kPi / 180.0, Vec3::UnitX())
      .toRotationMatrix();
}

}  // namespace

namespace {

// FindLandmarks on a mesh of one part.
LandmarkSearchResult FindLandmarksOnOnePart(const Mesh& mesh,
                                            const FindLandmarksOptions& options);

}  // namespace

LandmarkSearchResult FindLandmarks(const Mesh& mesh,
                                   const FindLandmarksOptions& options) {
  const std::vector<std::vector<int>> parts = MeshParts(mesh.topology);
  if (parts.size() < 2) return FindLandmarksOnOnePart(mesh, options);
  // Several parts (eyeballs, teeth, a hair shell): the search runs on a copy
  // of the largest alone, so that the others change neither the estimated
  // orientation and size nor any rule's walks and rays; ids are mapped back.
  const std::vector<int>& skin = parts[0];
  const PartMesh extracted = ExtractPart(mesh, skin);
  const Mesh& part = extracted.mesh;
  LandmarkSearchResult r = FindLandmarksOnOnePart(part, options);
  const auto triangle = [&](TriangleId t) {
    return WholeMeshTriangle(extracted, mesh.topology, t);
  };
  for (FoundLandmark& l : r.found) {
    if (l.vertex >= 0) l.vertex = skin[l.vertex];
    if (l.nearest_vertex >= 0) l.nearest_vertex = skin[l.nearest_vertex];
    if (l.point.triangle.value() >= 0 &&
        l.point.triangle.value() < part.topology.num_triangles()) {
      l.point.triangle = triangle(l.point.triangle);
    }
  }
  for (LandmarkWalk& w : r.walks) {
    for (int& v : w.vertices) v = skin[v];
  }
  std::string sizes;
  for (std::size_t k = 1; k < parts.size() && k < 6; ++k) {
    sizes += (k > 1 ? ", " : "") + std::to_string(parts[k].size());
  }
  if (parts.size() > 6) sizes += ", …";
  r.warnings.insert(r.warnings.begin(),
                    std::to_string(parts.size()) +
                        " connected parts: searched on the largest (" +
                        std::to_string(skin.size()) + " vertices; the others " + sizes + ")");
  return r;
}

namespace {

LandmarkSearchResult FindLandmarksOnOnePart(const Mesh& mesh,
                                            const FindLandmarksOptions& options) {
  // A part wound inward (normals into the head): the rules read normals
  // (the nose's overhang gives up, the lips' and sockets' sides), so the
  // search runs with the winding reversed; vertices and positions are the
  // same, surface points are carried back.
  if (!mesh.topology.empty() && mesh.positions.allFinite() &&
      mesh.num_vertices() == mesh.topology.num_vertices()) {
    const double fraction = OutwardFacingFraction(mesh.topology, mesh.positions);
    if (fraction < 0.5) {
      const Mesh flipped{ReversedWinding(mesh.topology), mesh.positions};
      LandmarkSearchResult r = FindLandmarksOnOnePart(flipped, options);
      for (FoundLandmark& l : r.found) {
        const int t = l.point.triangle.value();
        if (t >= 0 && t < flipped.topology.num_triangles()) {
          l.point = ReversedWindingPoint(flipped.topology, l.point);
        }
      }
      std::ostringstream os;
      os.precision(3);
      os << "the mesh seems wound inward (" << 100 * fraction
         << " % of its area faces outward): searched with its winding reversed";
      r.warnings.insert(r.warnings.begin(), os.str());
      return r;
    }
  }
  if (options.up.empty() != options.forward.empty()) {
    throw InvalidInputError("give both --up and --forward, or neither");
  }
  // Search on a rotated copy; vertex ids and surface points are shared,
  // positions come back from the original mesh.
  const auto search_rotated = [&](const Mat3& rotation, const Vec3& center) {
    LandmarkSearchResult r =
        SearchLandmarks(RotateMesh(mesh, rotation, center), options.search);
    for (FoundLandmark& f : r.found) {
      f.position = f.vertex >= 0
                       ? Vec3(mesh.positions.row(f.vertex).transpose())
                       : Evaluate(mesh.topology, mesh.positions, f.point);
    }
    return r;
  };
  if (!options.up.empty()) {
    return search_rotated(RotationFromAxisNames(options.up, options.forward),
                          Vec3::Zero());
  }
  if (!options.check_orientation) return SearchLandmarks(mesh, options.search);
  if (mesh.topology.empty() || mesh.num_vertices() == 0) {
    throw InvalidInputError("landmark search: the mesh has no faces");
  }
  const OrientationEstimate e = EstimateOrientation(mesh);
  std::string why;
  if (ClearlyNotInConvention(e, &why)) {
    std::string up, forward;
    if (!options.auto_orient ||
        !SnapToAxes(e, options.auto_orient_max_deg, &up, &forward)) {
      throw InvalidInputError(why);
    }
    // The turned copy goes through the whole check (small tilts, pitch);
    // ids and surface points are shared, positions come from this mesh.
    FindLandmarksOptions turned_options = options;
    turned_options.auto_orient = false;
    LandmarkSearchResult r = FindLandmarksOnOnePart(
        RotateMesh(mesh, RotationFromAxisNames(up, forward), Vec3::Zero()), turned_options);
    for (FoundLandmark& f : r.found) {
      f.position = f.vertex >= 0 ? Vec3(mesh.positions.row(f.vertex).transpose())
                                 : Evaluate(mesh.topology, mesh.positions, f.point);
    }
    std::ostringstream os;
    os.precision(3);
    os << "the mesh is not +Y up / +Z forward: searched on it turned from up " << up
       << ", forward " << forward << " (detected " << e.report
       << "); positions stay in the mesh's frame. If that is wrong, give the axes (`--up` / "
          "`--forward`, `exclone clone --target-up` / `--source-up`) or rotate it with "
          "`exclone orient`";
    r.warnings.insert(r.warnings.begin(), os.str());
    r.auto_up = up;
    r.auto_forward = forward;
    return r;
  }
  const Mat3 tilt = SmallTiltCorrection(e, options);
  LandmarkSearchResult r = tilt.isIdentity(0)
                               ? SearchLandmarks(mesh, options.search)
                               : search_rotated(tilt, e.center);
  Mat3 rotation = tilt;
  // Pitch (a nod about +X): the E-line's angle against its mean on upright
  // faces. The rules misplace landmarks on a pitched face, but the nose tip
  // and chin stay near the right points, so the residual is corrected on a
  // rotated copy and measured again until it settles (a fixed point: on
  // the upright copy the landmarks, hence the angle, are the upright
  // ones). A face whose first search has no E-line is also searched at a
  // few trial pitches, since a nod can lose the chin (ICT's remeshing at
  // 5 and 20 deg). A face within max_pitch_deg of the mean is left as it
  // is: the E-line of upright faces spreads +-2.8 deg about it.
  const auto residual = [&](const LandmarkSearchResult& s, const Mat3& rot) {
    return ELineDegrees(s, rot) - options.upright_e_line_deg;
  };
  double off = residual(r, rotation);
  if (options.max_pitch_deg < 180 &&
      !(std::abs(off) <= options.max_pitch_deg)) {
    LandmarkSearchResult best;
    Mat3 best_rotation = rotation;
    double best_off = std::numeric_limits<double>::quiet_NaN();
    for (const double trial : {0.0, 10.0, -10.0, 20.0, -20.0}) {
      Mat3 rot = PitchBy(trial) * tilt;
      LandmarkSearchResult s = trial == 0 ? r : search_rotated(rot, e.center);
      double o = residual(s, rot);
      for (int i = 0; i < 6 && std::isfinite(o) && std::abs(o) > 0.25; ++i) {
        const Mat3 next = PitchBy(o) * rot;
        LandmarkSearchResult t = search_rotated(next, e.center);
        const double next_off = residual(t, next);
        if (!std::isfinite(next_off)) break;
        rot = next;
        s = std::move(t);
        o = next_off;
      }
      // A fixed point with a wrong nose tip (on an overshot copy; ICT at
      // 5 deg: 9.9 cm off) also has its E-line at the mean, but loses
      // landmarks: keep the trial that finds the most.
      if (!(std::abs(o) <= options.max_pitch_deg)) continue;
      if (std::isfinite(best_off) && (s.found.size() < best.found.size() ||
                                      (s.found.size() == best.found.size() &&
                                       std::abs(o) >= std::abs(best_off)))) {
        continue;
      }
      best = std::move(s);
      best_rotation = rot;
      best_off = o;
    }
    // Without a first E-line (no chin) only a search that finds more
    // replaces the first one.
    if (std::isfinite(best_off) &&
        (std::isfinite(off) || best.found.size() > r.found.size())) {
      r = std::move(best);
      rotation = best_rotation;
    }
  }
  if (rotation.isIdentity(0)) return r;
  const double angle =
      std::acos(std::clamp(0.5 * (rotation.trace() - 1.0), -1.0, 1.0)) * 180.0 /
      kPi;
  r.warnings.push_back("the mesh is tilted " + Fmt("%.1f", angle) +
                       " deg from +Y up / +Z forward: searched on it "
                       "rotated upright about its centre (" + e.report + ")");
  return r;
}

}  // namespace

std::string AutomaticCorrespondences::BriefReport() const {
  std::ostringstream os;
  os << "source: " << source_search.BriefReport()
     << "target: " << target_search.BriefReport() << source.size()
     << " correspondences matched by name";
  if (!dropped.empty()) {
    os << "; not used:";
    for (const auto& n : dropped) os << " " << n;
  }
  os << "\n";
  return os.str();
}

AutomaticCorrespondences FindCorrespondences(
    const Mesh& source,
    const Mesh& target,
    const FindLandmarksOptions& source_options,
    const FindLandmarksOptions& target_options) {
  AutomaticCorrespondences c;
  // Name the mesh a search refused (the two searches fail alike).
  const auto search = [](const Mesh& mesh, const FindLandmarksOptions& o,
                         const char* which) {
    try {
      return FindLandmarks(mesh, o);
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(std::string(which) + " mesh: " + e.what());
    }
  };
  c.source_search = search(source, source_options, "source");
  c.target_search = search(target, target_options, "target");
  const LandmarkSet s = c.source_search.ToLandmarkSet();
  const LandmarkSet t = c.target_search.ToLandmarkSet();
  const double s_eps = 1e-6 * c.source_search.diagonal;
  const double t_eps = 1e-6 * c.target_search.diagonal;
  const auto coincides = [](const LandmarkSet& set, const Vec3& p, double eps) {
    for (const Landmark& lm : set.landmarks) {
      if ((lm.position - p).norm() <= eps) return true;
    }
    return false;
  };
  const auto excluded = [&](const std::string& name) {
    for (const auto* list : {&source_options.exclude_from_correspondences,
                             &target_options.exclude_from_correspondences}) {
      if (std::find(list->begin(), list->end(), name) != list->end()) {
        return true;
      }
    }
    return false;
  };
  for (const Landmark& lm : s.landmarks) {
    const int j = t.Find(lm.name);
    if (j < 0 || excluded(lm.name) || coincides(c.source, lm.position, s_eps) ||
        coincides(c.target, t.landmarks[j].position, t_eps)) {
      c.dropped.push_back(lm.name);
      continue;
    }
    c.source.landmarks.push_back(lm);
    c.target.landmarks.push_back(t.landmarks[j]);
  }
  for (const Landmark& lm : t.landmarks) {
    if (s.Find(lm.name) < 0) c.dropped.push_back(lm.name);
  }
  return c;
}

void ApplyManualLandmarks(const LandmarkSet& manual,
                          LandmarkSearchResult* result) {
  for (const Landmark& lm : manual.landmarks) {
    FoundLandmark f;
    f.name = lm.name;
    f.vertex = lm.vertex;
    f.position = lm.position;
    f.point = lm.point;
    f.method = "manual";
    f.confidence = 1.0;
    f.manual = true;
    const int i = result->Find(lm.name);
    if (i >= 0) {
      result->found[i] = std::move(f);
    } else {
      result->found.push_back(std::move(f));
    }
    auto& missing = result->missing;
    missing.erase(std::remove_if(missing.begin(), missing.end(),
                                 [&](const MissingLandmark& m) {
                                   return m.name == lm.name;
                                 }),
                  missing.end());
  }
}

std::string LandmarkSearchJson(const LandmarkSearchResult& result) {
  using nlohmann::json;
  json list = json::array();
  json manual = json::array();
  for (const FoundLandmark& f : result.found) {
    json e;
    e["name"] = f.name;
    if (f.vertex >= 0) {
      e["vertex"] = f.vertex;
    } else {
      e["face"] = f.point.triangle.value();
      e["barycentric"] = {f.point.barycentric.x(), f.point.barycentric.y(),
                          f.point.barycentric.z()};
    }
    e["position"] = {f.position.x(), f.position.y(), f.position.z()};
    if (f.nearest_vertex >= 0) e["nearest_vertex"] = f.nearest_vertex;
    e["method"] = f.method;
    e["confidence"] = std::round(f.confidence * 1000) / 1000;
    e["manual"] = f.manual;
    if (f.manual) manual.push_back(f.name);
    list.push_back(std::move(e));
  }
  json missing = json::array();
  for (const MissingLandmark& m : result.missing) {
    missing.push_back({{"name", m.name}, {"reason", m.reason}});
  }
  json doc;
  doc["landmarks"] = std::move(list);
  doc["missing"] = std::move(missing);
  doc["manual"] = std::move(manual);
  doc["lips"] = result.lips;
  doc["warnings"] = result.warnings;
  doc["generator"] = "exclone landmarks (Noh & Neumann 2001, section 3)";
  return doc.dump(1) + "\n";
}

void WriteLandmarkSearch(const std::filesystem::path& path,
                         const LandmarkSearchResult& result) {
  const std::string text = LandmarkSearchJson(result);
  WriteFileAtomically(
      path, [&](std::ostream& os) { os << text; }, false);
}

}  // namespace exclone::clone
