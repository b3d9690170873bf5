// The analytic expressions: exact on every tessellation, the lips part on
// jaw_open, realistic magnitudes, no folded triangles, and linear
// interpolation of one tessellation's deltas converging to the other's.
#include "exclone/synth/expressions.h"

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/validation.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "test_support.h"
#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace exclone::synth {
namespace {

const SynthHead& Head(HeadStyle style,
                      Tessellation tessellation,
                      int resolution = 96) {
  static std::map<std::tuple<int, int, int>, SynthHead> cache;
  const auto key = std::make_tuple(int(style), int(tessellation), resolution);
  auto it = cache.find(key);
  if (it == cache.end()) {
    HeadOptions o;
    o.style = style;
    o.tessellation = tessellation;
    o.resolution = resolution;
    o.seed = 3;
    it = cache.emplace(key, MakeHead(o)).first;
  }
  return it->second;
}

Vec3 Delta(const SynthHead& h, const std::string& name, VertexId v) {
  return h.expressions.deltas[h.expressions.Find(name)].row(v.value());
}

TEST(Expressions, TheRequiredTenAndMoreAreBuiltIn) {
  ASSERT_GE(ExpressionNames().size(), 10u);
  for (const char* name :
       {"jaw_open", "smile_left", "smile_right", "frown", "brow_raise",
        "brow_furrow", "pucker", "lip_corner_down", "surprise", "squint"}) {
    EXPECT_GE(FindExpression(name), 0) << name;
  }
  EXPECT_EQ(FindExpression("wink"), -1);
  EXPECT_THROW(ExpressionDelta(HeadStyle::kHuman, "wink", Vec2(0.5, 0.5), 0),
               InvalidInputError);
  const SynthHead& h = Head(HeadStyle::kHuman, Tessellation::kRegular);
  EXPECT_EQ(h.expressions.names, ExpressionNames());
  for (const Vertices& d : h.expressions.deltas) {
    EXPECT_EQ(d.rows(), h.mesh.num_vertices());
    EXPECT_TRUE(d.allFinite());
  }
}

TEST(Expressions, HeadDeltasAreTheAnalyticFieldAtItsParameters) {
  for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
    const SynthHead& h = Head(HeadStyle::kLongSnout, t);
    for (int e = 0; e < h.expressions.size(); ++e) {
      const Vertices d = ExpressionDisplacements(
          h.style, h.expressions.names[e], h.parameters, h.lip_side);
      EXPECT_EQ(d, h.expressions.deltas[e]) << h.expressions.names[e];
    }
  }
}

TEST(Expressions, AreLinearInTheWeight) {
  const SynthHead& h = Head(HeadStyle::kHuman, Tessellation::kJittered);
  const Vertices zero =
      EvaluateExpression(h.style, "smile_left", h.parameters, h.lip_side, 0.0);
  EXPECT_TRUE(test::MatrixNear(zero, h.mesh.positions, 0.0));
  const Vertices half =
      EvaluateExpression(h.style, "jaw_open", h.parameters, h.lip_side, 0.5);
  EXPECT_TRUE(test::MatrixNear(
      half, h.mesh.positions + 0.5 * h.expressions.deltas[0], 1e-12));
  EXPECT_THROW(ExpressionDisplacements(h.style, "jaw_open", h.parameters, {}),
               InvalidInputError);
}

TEST(Expressions, SharedParametersGiveIdenticalDeltasOnEveryTessellation) {
  const SynthHead& r = Head(HeadStyle::kWideMouth, Tessellation::kRegular);
  const SynthHead& j = Head(HeadStyle::kWideMouth, Tessellation::kJittered);
  for (const std::string& name : ExpressionNames()) {
    EXPECT_EQ(Delta(r, name, r.mouth_corner_left),
              Delta(j, name, j.mouth_corner_left))
        << name;
    EXPECT_EQ(Delta(r, name, r.mouth_corner_right),
              Delta(j, name, j.mouth_corner_right))
        << name;
    EXPECT_EQ(Delta(r, name, VertexId(0)), Delta(j, name, VertexId(0)));
  }
}

TEST(Expressions, JawOpenPartsTheLipsAtTheContactLine) {
  for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
    for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kWideMouth,
                        HeadStyle::kLongSnout, HeadStyle::kBigEars}) {
      SCOPED_TRACE(StyleName(s) + "/" + TessellationName(t));
      const SynthHead& h = Head(s, t);
      const Vertices open = h.mesh.positions + h.expressions.deltas[0];
      double widest = 0;
      VertexId widest_upper;
      for (auto [up, low] : h.lip_pairs) {
        const double gap =
            (open.row(low.value()) - open.row(up.value())).norm();
        EXPECT_GT(gap, 1e-3);
        // The lower lip goes below the upper one.
        EXPECT_LT(open(low.value(), 1), open(up.value(), 1));
        if (gap > widest) {
          widest = gap;
          widest_upper = up;
        }
      }
      // Mid-mouth the lips part by well over a centimetre; the upper lip
      // stays where it was.
      EXPECT_GT(widest, 1.2);
      EXPECT_LT(Delta(h, "jaw_open", widest_upper).norm(), 0.05);
      // The corners stay closed: both neighbours of a corner move alike.
      const auto& [up0, low0] = h.lip_pairs.front();
      const auto& [up1, low1] = h.lip_pairs.back();
      EXPECT_LT((open.row(low0.value()) - open.row(up0.value())).norm(),
                0.3 * widest);
      EXPECT_LT((open.row(low1.value()) - open.row(up1.value())).norm(),
                0.3 * widest);
      // The chin turns rigidly with the jaw (full weight): down and back by
      // 1.5–2 cm on a human head, a little more on the long snout's longer
      // jaw.
      const SynthLandmark& chin_lm = h.Landmark("chin");
      const Vec3 chin = ExpressionDelta(s, "jaw_open", chin_lm.parameter, 0);
      const JawRotation jaw = JawOpenRotation();
      const Vec3 arm = chin_lm.surface_position - jaw.pivot;
      const Vec3 turned = Eigen::AngleAxisd(jaw.angle, Vec3::UnitX()) * arm;
      EXPECT_TRUE(test::MatrixNear(chin, turned - arm, 1e-12));
      EXPECT_GT(chin.norm(), 1.5);
      EXPECT_LT(chin.norm(), s == HeadStyle::kLongSnout ? 2.4 : 2.0);
      EXPECT_LT(chin.y(), -1.0);
      EXPECT_LT(chin.z(), 0.0);
      // The top and back of the head do not move.
      EXPECT_EQ(Delta(h, "jaw_open", h.Landmark("head_top").vertex),
                Vec3::Zero());
      EXPECT_EQ(ExpressionDelta(s, "jaw_open", Vec2(0.0, 0.5), 0),
                Vec3::Zero());
    }
  }
}

TEST(Expressions, MagnitudesAreRealistic) {
  const SynthHead& h = Head(HeadStyle::kHuman, Tessellation::kRegular);
  const Vec3 smile = Delta(h, "smile_left", h.mouth_corner_left);
  EXPECT_NEAR(smile.norm(), 0.8, 0.15);
  EXPECT_GT(smile.y(), 0.3);  // up
  EXPECT_GT(smile.x(), 0.1);  // outward (left is +X)
  EXPECT_LT(Delta(h, "smile_left", h.mouth_corner_right).norm(), 0.1);
  EXPECT_LT(Delta(h, "lip_corner_down", h.mouth_corner_left).y(), -0.4);
  const Vec3 pucker =
      ExpressionDelta(h.style, "pucker", h.Landmark("lip_top").parameter, 0);
  EXPECT_GT(pucker.z(), 0.5);
  for (int e = 0; e < h.expressions.size(); ++e) {
    const double largest = h.expressions.deltas[e].rowwise().norm().maxCoeff();
    EXPECT_GT(largest, 0.3) << h.expressions.names[e];
    EXPECT_LT(largest, 2.2) << h.expressions.names[e];
  }
}

TEST(Expressions, SmileRightMirrorsSmileLeft) {
  // θ(u) is odd about u = ½, so (u, v) ↦ (1 − u, v) mirrors x.
  for (const Vec2& uv : {Vec2(0.58, 0.77), Vec2(0.55, 0.7), Vec2(0.6, 0.8)}) {
    const Vec3 l = ExpressionDelta(HeadStyle::kHuman, "smile_left", uv, 0);
    const Vec3 r = ExpressionDelta(HeadStyle::kHuman, "smile_right",
                                   Vec2(1 - uv.x(), uv.y()), 0);
    EXPECT_NEAR(l.x(), -r.x(), 1e-12);
    EXPECT_NEAR(l.y(), r.y(), 1e-12);
    EXPECT_NEAR(l.z(), r.z(), 1e-12);
  }
}

TEST(Expressions, SurpriseIsBrowRaisePlusHalfJawOpenPlusWideEyes) {
  const SynthHead& h = Head(HeadStyle::kHuman, Tessellation::kRegular);
  const Vertices rest = h.expressions.deltas[h.expressions.Find("surprise")] -
                        h.expressions.deltas[h.expressions.Find("brow_raise")] -
                        0.5 * h.expressions.deltas[0];
  // Away from the eyes the remainder vanishes (the eye term is a Gaussian
  // around the upper sockets, σ ≈ 1.3 cm across: below 1e-6 cm beyond 8 cm).
  const Vec3 eye = h.Landmark("eye_socket_left").surface_position;
  const Vec3 eye_r = h.Landmark("eye_socket_right").surface_position;
  for (int v = 0; v < h.mesh.num_vertices(); ++v) {
    const Vec3 x = h.mesh.positions.row(v);
    if ((x - eye).norm() > 8 && (x - eye_r).norm() > 8) {
      ASSERT_LT(rest.row(v).norm(), 1e-6) << v;
    }
  }
  EXPECT_GT(rest.rowwise().norm().maxCoeff(), 0.1);
}

TEST(Expressions, NoExpressionFoldsATriangle) {
  for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kWideMouth,
                      HeadStyle::kLongSnout, HeadStyle::kBigEars}) {
    for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
      const SynthHead& h = Head(s, t);
      const Vertices n0 = TriangleNormals(h.mesh.topology, h.mesh.positions);
      for (int e = 0; e < h.expressions.size(); ++e) {
        SCOPED_TRACE(StyleName(s) + "/" + TessellationName(t) + "/" +
                     h.expressions.names[e]);
        const Vertices moved = h.mesh.positions + h.expressions.deltas[e];
        const Vertices n1 = TriangleNormals(h.mesh.topology, moved);
        const double worst =
            (n0.array() * n1.array()).rowwise().sum().minCoeff();
        // The smoothest fields turn a normal by a few degrees, the jaw by
        // its 8.6° plus the stretch at the corners: never past 60°.
        EXPECT_GT(worst, 0.5);
        const ValidationReport r = ValidateMesh(h.mesh.topology, moved);
        EXPECT_TRUE(r.inconsistent_orientation_edges.empty());
        EXPECT_TRUE(r.degenerate_faces.empty());
      }
    }
  }
}

// Linear interpolation of a regular mesh's deltas at the jittered vertices'
// parameters (barycentric in the (u, v) triangle that contains them).
// Returns the largest error against the exact deltas and the fraction of
// jittered vertices located (the u seam at the back and the pole fan are
// skipped: there (u, v) triangles are not the surface's).
struct InterpolationError {
  double max_error = 0;
  double located = 0;
};

InterpolationError InterpolateAcross(const SynthHead& from,
                                     const SynthHead& to,
                                     int expression) {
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
  const Vertices& d = from.expressions.deltas[expression];
  InterpolationError out;
  int found = 0;
  for (int v = 0; v < to.mesh.num_vertices(); ++v) {
    // A contact-line vertex is looked up on its own lip's side.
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
      const Vec3 interp = (1 - w.sum()) * d.row(tris(t, 0)) +
                          w.x() * d.row(tris(t, 1)) + w.y() * d.row(tris(t, 2));
      const Vec3 exact = to.expressions.deltas[expression].row(v);
      out.max_error = std::max(out.max_error, (interp - exact).norm());
      ++found;
      break;
    }
  }
  out.located = double(found) / to.mesh.num_vertices();
  return out;
}

TEST(Expressions, JitteredDeltasAreTheRegularDeltasInterpolated) {
  // The deltas are smooth (C1 with bounded second derivatives) on each side
  // of the contact line, so the piecewise-linear interpolant of the regular
  // mesh's deltas approaches the exact delta at any other parameter with
  // error O(h²): doubling the resolution must cut the error about 4×
  // (asserted: at least 2.5×), and at the default resolution (face cells
  // ≈ 3 mm) it is well under a millimetre.
  const SynthHead& jittered = Head(HeadStyle::kHuman, Tessellation::kJittered);
  const SynthHead& coarse = Head(HeadStyle::kHuman, Tessellation::kRegular, 96);
  const SynthHead& fine = Head(HeadStyle::kHuman, Tessellation::kRegular, 192);
  for (int e = 0; e < coarse.expressions.size(); ++e) {
    SCOPED_TRACE(coarse.expressions.names[e]);
    const InterpolationError c = InterpolateAcross(coarse, jittered, e);
    const InterpolationError f = InterpolateAcross(fine, jittered, e);
    EXPECT_GT(c.located, 0.9);
    EXPECT_GT(f.located, 0.9);
    EXPECT_LT(c.max_error, 0.05);  // cm
    EXPECT_LT(f.max_error, c.max_error / 2.5);
  }
}

}  // namespace
}  // namespace exclone::synth
