// Boundary-loop correspondences (see the header; not in the paper, the
// eq. 19 arc-length pairing applied to closed loops).
#include "exclone/clone/boundary_correspondence.h"

#include <cmath>
#include <limits>

#include "exclone/core/geometry.h"

namespace exclone::clone {
namespace {

struct Loop {
  std::vector<int> ids;
  std::vector<double> param;  // normalised arc length at each vertex, [0, 1)
  double length = 0;
  Vec3 centroid = Vec3::Zero();
};

Loop MakeLoop(const std::vector<VertexId>& vs, const Vertices& p) {
  Loop l;
  for (VertexId v : vs) l.ids.push_back(v.value());
  const std::size_t n = l.ids.size();
  l.param.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) l.param[i] = l.param[i - 1] + (p.row(l.ids[i]) - p.row(l.ids[i - 1])).norm();
    l.centroid += p.row(l.ids[i]).transpose();
  }
  l.length = n ? l.param.back() + (p.row(l.ids.front()) - p.row(l.ids.back())).norm() : 0;
  for (double& t : l.param) t = l.length > 0 ? t / l.length : 0.0;
  if (n) l.centroid /= static_cast<double>(n);
  return l;
}

// The point of a closed polyline at normalised arc length t (mod 1).
Vec3 LoopPoint(const Loop& l, const Vertices& p, double t) {
  t -= std::floor(t);
  const std::size_t n = l.ids.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double a = l.param[i];
    const double b = i + 1 < n ? l.param[i + 1] : 1.0;
    if (t <= b || i + 1 == n) {
      const double w = b > a ? (t - a) / (b - a) : 0.0;
      const Vec3 pa = p.row(l.ids[i]).transpose();
      const Vec3 pb = p.row(l.ids[(i + 1) % n]).transpose();
      return (1 - w) * pa + w * pb;
    }
  }
  return p.row(l.ids.front()).transpose();
}

}  // namespace

bool BoundaryCorrespondenceOptions::Check(std::string* why) const {
  if (!(spacing >= 0) || !std::isfinite(spacing)) {
    if (why) *why = "spacing must be finite and >= 0";
    return false;
  }
  if (!(max_centroid_distance > 0) || !std::isfinite(max_centroid_distance)) {
    if (why) *why = "max_centroid_distance must be finite and > 0";
    return false;
  }
  return true;
}

BoundaryPairs MatchBoundaryLoops(const Mesh& source,
                                 const Vertices& morphed_source,
                                 const Mesh& target,
                                 const std::vector<char>& skip_source,
                                 const Vertices& existing_centres,
                                 const BoundaryCorrespondenceOptions& o) {
  BoundaryPairs out;
  std::vector<Loop> sl, ml, tl;  // source, morphed source, target
  for (const auto& vs : source.topology.BoundaryLoops()) {
    if (vs.size() < 3) continue;
    sl.push_back(MakeLoop(vs, source.positions));
    ml.push_back(MakeLoop(vs, morphed_source));
  }
  for (const auto& vs : target.topology.BoundaryLoops()) {
    if (vs.size() >= 3) tl.push_back(MakeLoop(vs, target.positions));
  }
  const double limit =
      o.max_centroid_distance * BoundingBox(target.positions).diagonal().norm();
  const double spacing = o.spacing * BoundingBox(source.positions).diagonal().norm();
  auto nearest = [](const Vec3& c, const std::vector<Loop>& among) {
    int best = -1;
    double d = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < among.size(); ++i) {
      const double di = (among[i].centroid - c).norm();
      if (di < d) {
        d = di;
        best = static_cast<int>(i);
      }
    }
    return std::make_pair(best, d);
  };
  std::vector<Vec3> centres;
  for (Eigen::Index i = 0; i < existing_centres.rows(); ++i) {
    centres.push_back(existing_centres.row(i).transpose());
  }
  std::vector<Vec3> src, dst;
  for (std::size_t s = 0; s < ml.size(); ++s) {
    const auto [t, d] = nearest(ml[s].centroid, tl);
    if (t < 0 || d > limit) continue;
    if (nearest(tl[t].centroid, ml).first != static_cast<int>(s)) continue;
    const double ratio = ml[s].length / std::max(tl[t].length, 1e-300);
    if (ratio < 0.5 || ratio > 2.0) continue;
    // Direction and cyclic shift of the target parameter that bring the
    // target loop closest to the morphed source loop.
    double best_cost = std::numeric_limits<double>::infinity();
    int best_dir = 1;
    double best_shift = 0;
    for (int dir : {1, -1}) {
      for (double shift : tl[t].param) {
        for (int k = 0; k < 8; ++k) {  // shifts between target vertices too
          const double sh = shift + k / (8.0 * tl[t].ids.size());
          double cost = 0;
          for (std::size_t i = 0; i < ml[s].ids.size(); ++i) {
            const Vec3 q = LoopPoint(tl[t], target.positions, dir * ml[s].param[i] + sh);
            cost += (q - morphed_source.row(ml[s].ids[i]).transpose()).squaredNorm();
          }
          if (cost < best_cost) {
            best_cost = cost;
            best_dir = dir;
            best_shift = sh;
          }
        }
      }
    }
    ++out.loops_matched;
    for (std::size_t i = 0; i < sl[s].ids.size(); ++i) {
      const int v = sl[s].ids[i];
      if (!skip_source.empty() && skip_source[v]) continue;
      const Vec3 p = source.positions.row(v).transpose();
      bool far = true;
      for (const Vec3& c : centres) {
        if ((c - p).norm() < spacing) {
          far = false;
          break;
        }
      }
      if (!far) continue;
      centres.push_back(p);
      src.push_back(p);
      dst.push_back(LoopPoint(tl[t], target.positions, best_dir * ml[s].param[i] + best_shift));
      out.names.push_back("loop" + std::to_string(s) + "_" + std::to_string(i));
    }
  }
  out.source.resize(static_cast<Eigen::Index>(src.size()), 3);
  out.target.resize(static_cast<Eigen::Index>(dst.size()), 3);
  for (std::size_t i = 0; i < src.size(); ++i) {
    out.source.row(i) = src[i].transpose();
    out.target.row(i) = dst[i].transpose();
  }
  return out;
}

}  // namespace exclone::clone
