// Landmarks of the procedural heads, found on the analytic surface with the
// rules of Noh & Neumann 2001 §3 (extremes of z along search paths), then
// attached to the nearest mesh vertex. Searching the surface rather than the
// mesh makes every landmark the same surface point on every tessellation.
#include "landmarks.h"

#include <cmath>
#include <functional>
#include <limits>

#include "head_model.h"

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
  te[7] = Along(Line(tip, Vec2(0, em)), sp, false);        // nose_bottom
  te[8] =
      Along(Line(tip, Vec2(0.3, tip_e - 0.10)), sp, false);  // nose_bottom_left
  te[9] = Along(Line(tip, Vec2(-0.3, tip_e - 0.10)), sp,
                false);                                // nose_bottom_right
  te[10] = Along(Line(Vec2(0, em), te[7]), sp, true);  // lip_top
  {
    // lip_bottom: the first minimum of z after the lower lip's maximum.
    const Path down = Line(Vec2(0, em), Vec2(0, em - 0.5));
    const Vec2 lower_lip = Along(down, sp, true);
    const double t0 = (em - lower_lip.y()) / 0.5;
    te[11] = Along(down, sp, false, t0 + 1e-3);
  }
  te[12] = Along(Line(te[11], Vec2(0, neck_e)), sp, true);  // chin
  {
    // throat: below the chin, where the centreline profile bends most
    // concavely (jaw underside turning into the neck); the paper's "two
    // maximum angles" rule picks the same bend.
    const Path path = Line(te[12], Vec2(0, neck_e));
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
