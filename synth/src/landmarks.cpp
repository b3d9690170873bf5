// Landmarks of the procedural heads, found on the analytic surface with the
// rules of Noh & Neumann 2001 §3 (extremes of z along search paths), then
// attached to the nearest mesh vertex. Searching the surface rather than the
// mesh makes every landmark the same surface point on every tessellation.
#include "landmarks.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "head_model.h"
#include <Eigen/Geometry>  // cross

namespace exclone::synth::internal {
namespace {

constexpr int kPathSamples = 2000;

// A search path in (θ, e), t ∈ [0, 1].
using Path = std::function<Vec2(double t)>;

Vec3 PointAt(const StyleParams& sp, const Vec2& te) {
  return Radius(sp, te.x(), te.y()) * Direction(te.x(), te.y());
}

// Golden-section refinement of an extremum of f bracketed by [a, b].
double Refine(const std::function<double(double)>& f, double a, double b) {
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  double c = b - g * (b - a), d = a + g * (b - a);
  for (int i = 0; i < 100 && b - a > 1e-13; ++i) {
    if (f(c) < f(d))
      b = d;
    else
      a = c;
    c = b - g * (b - a);
    d = a + g * (b - a);
  }
  return 0.5 * (a + b);
}

// First local minimum of `score` along the path (sampled, then refined);
// the path's minimum if it has no interior local minimum. To search for a
// maximum pass −z.
double FirstLocalMin(const std::function<double(double)>& score,
                     double t_begin = 0.0) {
  std::vector<double> s(kPathSamples + 1);
  for (int i = 0; i <= kPathSamples; ++i) {
    s[i] = score(double(i) / kPathSamples);
  }
  const int first = static_cast<int>(std::ceil(t_begin * kPathSamples));
  int best = -1;
  for (int i = std::max(1, first); i < kPathSamples; ++i) {
    if (s[i] <= s[i - 1] && s[i] < s[i + 1]) {
      best = i;
      break;
    }
  }
  if (best < 0) {
    best = first;
    for (int i = first; i <= kPathSamples; ++i)
      if (s[i] < s[best]) best = i;
    return double(best) / kPathSamples;
  }
  const double h = 1.0 / kPathSamples;
  return Refine(score, (best - 1) * h, (best + 1) * h);
}

Vec2 Along(const Path& path,
           const StyleParams& sp,
           bool maximise,
           double t_begin = 0.0) {
  const double sign = maximise ? -1.0 : 1.0;
  auto score = [&](double t) { return sign * PointAt(sp, path(t)).z(); };
  return path(FirstLocalMin(score, t_begin));
}

// Compass search for the extremum of one coordinate near `start`.
Vec2 Extremum2d(const StyleParams& sp, Vec2 te, int axis, double sign) {
  auto f = [&](const Vec2& q) { return sign * PointAt(sp, q)[axis]; };
  double step = 0.02;
  double best = f(te);
  while (step > 1e-10) {
    bool moved = false;
    for (const Vec2& dir : {Vec2(1, 0), Vec2(-1, 0), Vec2(0, 1), Vec2(0, -1)}) {
      const Vec2 q = te + step * dir;
      const double value = f(q);
      if (value > best) {
        best = value;
        te = q;
        moved = true;
        break;
      }
    }
    if (!moved) step *= 0.5;
  }
  return te;
}

Path Line(Vec2 a, Vec2 b) {
  return [a, b](double t) { return Vec2(a + t * (b - a)); };
}

// (θ, e) of the direction of p.
Vec2 AnglesOf(const Vec3& p) {
  const double r = p.norm();
  return Vec2(std::atan2(p.x(), p.z()),
              std::asin(std::clamp(p.y() / r, -1.0, 1.0)));
}

// Rules 9 and 10 as the paper states them, on the analytic surface along
// the curve clone's mesh search walks (clone/src/landmark_search.cpp): the
// front sheet of the surface's section by the vertical plane through the nose
// tip whose horizontal unit direction h points down to that side at 45°. From
// the tip along that section to the first local minimum of z, or to `walk` of
// arc (the bottom of the nose is on the nose; the built-in cheeks recede faster
// than the nose side, so there is no local minimum on the nose); in that range
// "the vertex with the biggest angle formed by two neighbours": the sharpest
// concave bend of the section (the nose meeting the cheek), 180° minus the
// angle at the point between the section points `span` of arc before and
// after it. ComputeLandmarks passes the search's defaults (12 % and 1.2 % of
// the head's bounding-box diagonal).
// Rule 8 is the same along the centreline (h straight down).
Vec3 NoseBottomAlong(const StyleParams& sp,
                     const Vec3& tip,
                     const Vec3& h,
                     double walk,
                     double span) {
  // The front of the surface along the section: at every step along h, the
  // first surface crossing of a ray cast toward −z from in front (what the
  // mesh search ray-casts), found by stepping in then bisecting.
  const auto inside = [&](const Vec3& q) {
    const Vec2 te = AnglesOf(q);
    return q.norm() < Radius(sp, te.x(), te.y());
  };
  // Consecutive section points are walk / kSectionSamples apart (≈ 3e-3 cm
  // on the built-in heads) and the front sheet is continuous along a path
  // that walks down and sideways off the nose tip, so each search starts
  // 0.5 cm in front of the previous point's depth instead of far in front:
  // that and the sample count were 4 s per head (8,000 samples × ~150
  // surface evaluations each).
  constexpr int kSectionSamples = 1500;
  std::vector<Vec3> section;
  std::vector<double> arc;
  double z_prev = tip.z();
  for (int i = 0; i <= 2 * kSectionSamples; ++i) {
    const Vec3 q0 = tip + (walk / kSectionSamples) * i * h;
    double hi = z_prev + 0.5;
    while (inside(Vec3(q0.x(), q0.y(), hi))) hi += 0.5;
    double lo = hi;
    while (!inside(Vec3(q0.x(), q0.y(), lo)) && lo > -100) lo -= 0.02;
    for (int k = 0; k < 40; ++k) {
      const double mid = 0.5 * (lo + hi);
      (inside(Vec3(q0.x(), q0.y(), mid)) ? lo : hi) = mid;
    }
    const Vec3 q(q0.x(), q0.y(), 0.5 * (lo + hi));
    z_prev = q.z();
    arc.push_back(section.empty() ? 0.0
                                  : arc.back() + (q - section.back()).norm());
    section.push_back(q);
    if (arc.back() > walk + span) break;
  }
  const int count = static_cast<int>(section.size());
  int last = count - 1;
  for (int i = 1; i + 1 < count; ++i) {
    if (arc[i] > walk || (section[i].z() <= section[i - 1].z() &&
                          section[i].z() < section[i + 1].z())) {
      last = i;
      break;
    }
  }
  int best = 1;
  double best_bend = -1;
  for (int i = 1; i <= last; ++i) {
    if (arc[i] < span) continue;  // the tip's own shape is no bend
    int before = i, after = i;
    while (before > 0 && arc[i] - arc[before] < span) --before;
    while (after + 1 < count && arc[after] - arc[i] < span) ++after;
    if (!(section[i].z() < 0.5 * (section[before].z() + section[after].z()))) {
      continue;  // convex
    }
    const Vec3 u = section[before] - section[i];
    const Vec3 w = section[after] - section[i];
    const double c = u.dot(w) / (u.norm() * w.norm());
    const double bend = 180.0 - std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 /
                                    3.14159265358979323846;
    if (bend > best_bend) {
      best_bend = bend;
      best = i;
    }
  }
  return section[best];
}

}  // namespace

std::vector<SynthLandmark> ComputeLandmarks(const SynthHead& head) {
  const StyleParams& sp = Params(head.style);
  const double tip_e = sp.nose_tip_e;
  const double em = sp.mouth_e;
  const double neck_e = ElevationFromV(0.99);

  std::vector<Vec2> te(LandmarkNames().size());
  te[0] = Extremum2d(sp, Vec2(0, tip_e), 2, +1);                 // nose_tip
  te[1] = Vec2(0, 1.5707963267948966);                           // head_top
  te[2] = Extremum2d(sp, Vec2(sp.ear_theta, sp.ear_e), 0, +1);   // side_left
  te[3] = Extremum2d(sp, Vec2(-sp.ear_theta, sp.ear_e), 0, -1);  // side_right
  const Vec2 tip = te[0];
  te[4] = Along(Line(tip, Vec2(0, 0.7)), sp, false);  // nose_top
  const Vec2 top = te[4];
  te[5] = Along(Line(top, Vec2(0.36, 0.20)), sp, false);   // eye_socket_left
  te[6] = Along(Line(top, Vec2(-0.36, 0.20)), sp, false);  // eye_socket_right
  const Vec3 tip_point = PointAt(sp, tip);
  {
    // The diagonal of the analytic surface's box (sampled on a fixed grid,
    // so that it is the same for every tessellation).
    Eigen::AlignedBox3d box;
    for (int i = 0; i <= 200; ++i) {
      for (int j = 0; j <= 200; ++j) {
        box.extend(SurfacePoint(sp, i / 200.0, j / 200.0));
      }
    }
    const double diagonal = box.diagonal().norm();
    const double walk = 0.12 * diagonal, span = 2 * 0.012 * diagonal;
    const double a = 45.0 * 3.14159265358979323846 / 180.0;
    const Vec3 left(std::cos(a), -std::sin(a), 0),
        right(-left.x(), left.y(), 0);
    te[7] =
        AnglesOf(NoseBottomAlong(sp, tip_point, -Vec3::UnitY(), walk, span));
    te[8] = AnglesOf(NoseBottomAlong(sp, tip_point, left, walk, span));
    te[9] = AnglesOf(NoseBottomAlong(sp, tip_point, right, walk, span));
  }
  te[10] = Along(Line(Vec2(0, em), te[7]), sp, true);  // lip_top
  Vec2 sulcus, pogonion;
  {
    // lip_bottom (rule 13 as clone's search reads it): the first minimum of
    // z after the lower lip's maximum is the dip under the lip; the landmark
    // is the lip's lower border, where the profile has come down half of the
    // depth from that maximum to that minimum.
    const Path down = Line(Vec2(0, em), Vec2(0, em - 0.5));
    const Vec2 lower_lip = Along(down, sp, true);
    const double t0 = (em - lower_lip.y()) / 0.5;
    sulcus = Along(down, sp, false, t0 + 1e-3);
    const double t1 = (em - sulcus.y()) / 0.5;
    const double z_half =
        0.5 * (PointAt(sp, lower_lip).z() + PointAt(sp, sulcus).z());
    double lo = t0, hi = t1;  // z falls from lo to hi
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (lo + hi);
      (PointAt(sp, down(mid)).z() > z_half ? lo : hi) = mid;
    }
    te[11] = down(0.5 * (lo + hi));
  }
  {
    // chin (rule 14 as clone's search reads it): from the dip down, the
    // local maximum of z (the most forward point), then on to the first
    // local maximum of z − y, where the chin faces half forward, half down
    // (the menton).
    pogonion = Along(Line(sulcus, Vec2(0, neck_e)), sp, true);
    const Path on = Line(pogonion, Vec2(0, neck_e));
    auto score = [&](double t) {
      const Vec3 q = PointAt(sp, on(t));
      return -(q.z() - q.y());
    };
    te[12] = on(FirstLocalMin(score));
  }
  {
    // throat: below the chin, where the centreline profile bends most
    // concavely (jaw underside turning into the neck); the paper's "two
    // maximum angles" rule picks the same bend.
    // (from the chin's most forward point, as the search walks it)
    const Path path = Line(pogonion, Vec2(0, neck_e));
    auto profile = [&](double t) {
      const Vec3 p = PointAt(sp, path(t));
      return Vec2(p.z(), p.y());
    };
    const double h = 1e-3;
    auto bend = [&](double t) {
      const Vec2 a = profile(t - h), b = profile(t), c = profile(t + h);
      const Vec2 t1 = (b - a).normalized(), t2 = (c - b).normalized();
      // Walking down the front, a concave bend turns the tangent toward +z.
      return -(t1.x() * t2.y() - t1.y() * t2.x());
    };
    double best_t = 0.5, best = std::numeric_limits<double>::infinity();
    for (int i = 20; i < kPathSamples - 20; ++i) {
      const double t = double(i) / kPathSamples;
      const double b = bend(t);
      if (b < best) {
        best = b;
        best_t = t;
      }
    }
    te[13] = path(
        Refine(bend, best_t - 2.0 / kPathSamples, best_t + 2.0 / kPathSamples));
  }
  te[14] = Vec2(sp.mouth_half_theta, em);
  te[15] = Vec2(-sp.mouth_half_theta, em);

  std::vector<SynthLandmark> out;
  const Vertices& x = head.mesh.positions;
  for (std::size_t k = 0; k < te.size(); ++k) {
    SynthLandmark l;
    l.name = LandmarkNames()[k];
    l.parameter = Vec2(UFromTheta(te[k].x()), VFromElevation(te[k].y()));
    if (k == 1) l.parameter = Vec2(0.5, 0.0);
    l.surface_position = SurfacePoint(sp, l.parameter.x(), l.parameter.y());
    int nearest = 0;
    if (k == 1) {
      nearest = 0;  // the pole vertex
    } else if (k == 14) {
      nearest = head.mouth_corner_left.value();
    } else if (k == 15) {
      nearest = head.mouth_corner_right.value();
    } else {
      (x.rowwise() - l.surface_position.transpose())
          .rowwise()
          .squaredNorm()
          .minCoeff(&nearest);
    }
    l.vertex = VertexId(nearest);
    l.position = x.row(nearest).transpose();
    out.push_back(l);
  }
  return out;
}

}  // namespace exclone::synth::internal
