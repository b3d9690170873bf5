// The procedural heads as meshes: valid, outward, one component, the
// duplicated lip contact line, tessellations that differ in structure but
// sample the same surface, styles that differ in proportion, landmarks where
// the paper's rules put them.
#include "exclone/synth/procedural_head.h"

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/validation.h"

#include <algorithm>
#include <map>
#include <set>
#include <string>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::synth {
namespace {

const std::vector<HeadStyle> kStyles = {HeadStyle::kHuman, HeadStyle::kBigEars,
                                        HeadStyle::kWideMouth,
                                        HeadStyle::kLongSnout};

// Heads are generated once per (style, tessellation) for the whole suite.
const SynthHead& Head(HeadStyle style, Tessellation tessellation) {
  static std::map<std::pair<int, int>, SynthHead> cache;
  const auto key = std::make_pair(int(style), int(tessellation));
  auto it = cache.find(key);
  if (it == cache.end()) {
    HeadOptions o;
    o.style = style;
    o.tessellation = tessellation;
    o.seed = 7;
    it = cache.emplace(key, MakeHead(o)).first;
  }
  return it->second;
}

std::string Name(HeadStyle s, Tessellation t) {
  return StyleName(s) + "/" + TessellationName(t);
}

TEST(ProceduralHead, EveryStyleAndTessellationIsAValidOutwardManifold) {
  for (HeadStyle s : kStyles) {
    for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
      SCOPED_TRACE(Name(s, t));
      const SynthHead& h = Head(s, t);
      const ValidationReport r =
          ValidateMesh(h.mesh.topology, h.mesh.positions);
      EXPECT_TRUE(r.IsValid()) << r.Summary();
      EXPECT_TRUE(r.non_manifold_edges.empty());
      EXPECT_TRUE(r.non_manifold_vertices.empty());
      EXPECT_TRUE(r.degenerate_faces.empty());
      EXPECT_TRUE(r.short_edge_faces.empty());
      EXPECT_TRUE(r.inconsistent_orientation_edges.empty());
      EXPECT_TRUE(r.isolated_vertices.empty());
      EXPECT_EQ(r.num_components, 1);
      // Star-shaped around the origin and oriented outward: every polygon
      // faces away from the centre (a few grazing ones at the ears' and
      // nose's flanks may not, hence 0.99 rather than 1).
      EXPECT_GT(OutwardFacingFraction(h.mesh.topology, h.mesh.positions), 0.99);
      // Open at the neck and at the mouth slit, yet enclosing a head-sized
      // volume with positive sign (≈ 15 × 23 × 20 cm ellipsoid ≈ 3,600 cm³).
      const double volume = SignedVolume(h.mesh.topology, h.mesh.positions);
      EXPECT_GT(volume, 2000.0);
      EXPECT_LT(volume, 5000.0);
    }
  }
}

TEST(ProceduralHead, HasTheNeckAndMouthAsItsOnlyBoundaries) {
  for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
    const SynthHead& h = Head(HeadStyle::kHuman, t);
    auto loops = h.mesh.topology.BoundaryLoops();
    ASSERT_EQ(loops.size(), 2u);
    std::sort(loops.begin(), loops.end(),
              [](auto& a, auto& b) { return a.size() < b.size(); });
    // The mouth loop: both copies of every contact-line vertex + 2 corners.
    EXPECT_EQ(loops[0].size(), 2 * h.lip_pairs.size() + 2);
    for (VertexId v : loops[0])
      EXPECT_NE(h.lip_side[v.value()] == 0,
                v != h.mouth_corner_left && v != h.mouth_corner_right);
    // The neck loop lies at the bottom of the mesh.
    const Box3 box = BoundingBox(h.mesh.positions);
    for (VertexId v : loops[1]) {
      EXPECT_LT(h.mesh.positions(v.value(), 1), box.min().y() + 1.0);
    }
  }
}

TEST(ProceduralHead, PositionsAreTheSurfaceAtTheParameters) {
  for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
    const SynthHead& h = Head(HeadStyle::kWideMouth, t);
    ASSERT_EQ(h.parameters.size(), std::size_t(h.mesh.num_vertices()));
    ASSERT_EQ(h.lip_side.size(), h.parameters.size());
    for (int v = 0; v < h.mesh.num_vertices(); ++v) {
      const Vec3 p = HeadSurfacePoint(h.style, h.parameters[v]);
      ASSERT_EQ(p, h.mesh.positions.row(v).transpose()) << v;
    }
  }
}

TEST(ProceduralHead, LipContactLineIsDuplicatedWithUpperAndLowerPartners) {
  for (HeadStyle s : kStyles) {
    for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
      SCOPED_TRACE(Name(s, t));
      const SynthHead& h = Head(s, t);
      const auto groups = DuplicateVertexGroups(h.mesh.positions, 1e-9);
      // The paper's rule 11 finds exactly the contact line.
      ASSERT_EQ(groups.size(), h.lip_pairs.size());
      ASSERT_GE(h.lip_pairs.size(), 3u);
      std::set<std::pair<int, int>> pairs;
      for (auto [up, low] : h.lip_pairs) {
        pairs.insert({std::min(up.value(), low.value()),
                      std::max(up.value(), low.value())});
        EXPECT_EQ(h.lip_side[up.value()], 1);
        EXPECT_EQ(h.lip_side[low.value()], -1);
      }
      const double v_mouth = MouthParameters(s)[2];
      for (const auto& g : groups) {
        ASSERT_EQ(g.size(), 2u);
        EXPECT_TRUE(pairs.count({g[0].value(), g[1].value()}));
      }
      // The upper copy is used only by polygons above the line, the lower
      // copy only by polygons below it.
      for (auto [up, low] : h.lip_pairs) {
        for (VertexId copy : {up, low}) {
          const double side = h.lip_side[copy.value()];
          for (int f : h.mesh.topology.VertexFaces(copy)) {
            for (int w : h.mesh.topology.FaceVertices(FaceId(f))) {
              const double dv = h.parameters[w].y() - v_mouth;
              EXPECT_LE(side * dv, 1e-12) << "vertex " << copy.value();
            }
          }
        }
      }
      // Corners: single vertices on the line, at the mouth's extremes.
      EXPECT_EQ(h.lip_side[h.mouth_corner_left.value()], 0);
      EXPECT_GT(h.mesh.positions(h.mouth_corner_left.value(), 0), 1.0);
      EXPECT_LT(h.mesh.positions(h.mouth_corner_right.value(), 0), -1.0);
    }
  }
}

TEST(ProceduralHead, HumanHeadHasHumanDimensions) {
  const SynthHead& h = Head(HeadStyle::kHuman, Tessellation::kRegular);
  const Box3 box = BoundingBox(h.mesh.positions);
  const Vec3 size = box.sizes();
  EXPECT_NEAR(size.x(), 17.0, 2.0);  // ear to ear (head ≈ 15 cm + ears)
  EXPECT_NEAR(size.y(), 23.0, 1.5);  // top of head to neck cut
  EXPECT_NEAR(size.z(), 22.0, 2.0);  // nose tip to back of head
  // Mirror symmetric: the box is centred on x = 0.
  EXPECT_NEAR(box.min().x(), -box.max().x(), 1e-9);
}

TEST(ProceduralHead, TessellationsDifferInStructure) {
  const SynthHead& r = Head(HeadStyle::kHuman, Tessellation::kRegular);
  const SynthHead& j = Head(HeadStyle::kHuman, Tessellation::kJittered);
  EXPECT_NE(r.mesh.num_vertices(), j.mesh.num_vertices());
  EXPECT_NE(r.mesh.num_faces(), j.mesh.num_faces());
  EXPECT_FALSE(r.mesh.topology.IsTriangleMesh());  // quads + pole fan
  EXPECT_TRUE(j.mesh.topology.IsTriangleMesh());
  // Both sample the same surface: the mouth corners sit at the same
  // parameters, hence at the same point.
  EXPECT_EQ(r.mesh.positions.row(r.mouth_corner_left.value()),
            j.mesh.positions.row(j.mouth_corner_left.value()));
  EXPECT_EQ(r.mesh.positions.row(r.mouth_corner_right.value()),
            j.mesh.positions.row(j.mouth_corner_right.value()));
}

TEST(ProceduralHead, JitteredVerticesLieOnTheRegularMeshSurface) {
  // Every jittered vertex is a surface point; the regular mesh is a
  // piecewise-linear approximation of the same surface, so the distance
  // between them is the chordal error of the regular mesh: below 1 mm at
  // the default resolution (cells ≈ 3 mm on the face).
  const SynthHead& r = Head(HeadStyle::kHuman, Tessellation::kRegular);
  const SynthHead& j = Head(HeadStyle::kHuman, Tessellation::kJittered);
  const Box3 box_r = BoundingBox(r.mesh.positions);
  const Box3 box_j = BoundingBox(j.mesh.positions);
  EXPECT_LT((box_r.min() - box_j.min()).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_LT((box_r.max() - box_j.max()).cwiseAbs().maxCoeff(), 0.1);
  EXPECT_NEAR(SurfaceArea(r.mesh.topology, r.mesh.positions),
              SurfaceArea(j.mesh.topology, j.mesh.positions),
              0.005 * SurfaceArea(r.mesh.topology, r.mesh.positions));
}

TEST(ProceduralHead, SeedsAreReproducible) {
  HeadOptions o;
  o.tessellation = Tessellation::kJittered;
  o.resolution = 48;
  o.seed = 11;
  const SynthHead a = MakeHead(o), b = MakeHead(o);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.mesh.topology.triangles(), b.mesh.topology.triangles());
  o.seed = 12;
  const SynthHead c = MakeHead(o);
  ASSERT_EQ(a.mesh.num_vertices(), c.mesh.num_vertices());
  EXPECT_NE(a.mesh.positions, c.mesh.positions);
  EXPECT_NE(a.mesh.topology.triangles(), c.mesh.topology.triangles());
  // The regular grid ignores the seed.
  HeadOptions g;
  g.resolution = 48;
  g.seed = 1;
  const SynthHead g1 = MakeHead(g);
  g.seed = 2;
  EXPECT_EQ(g1.mesh.positions, MakeHead(g).mesh.positions);
}

TEST(ProceduralHead, StylesDifferInProportions) {
  auto lm = [](HeadStyle s, const char* name) {
    return Head(s, Tessellation::kRegular).Landmark(name).surface_position;
  };
  const double ear_human = lm(HeadStyle::kHuman, "side_left").x();
  const double ear_big = lm(HeadStyle::kBigEars, "side_left").x();
  EXPECT_GT(ear_big - ear_human, 1.5);
  auto mouth_width = [&](HeadStyle s) {
    return (lm(s, "mouth_corner_left") - lm(s, "mouth_corner_right")).norm();
  };
  EXPECT_GT(mouth_width(HeadStyle::kWideMouth),
            1.4 * mouth_width(HeadStyle::kHuman));
  EXPECT_GT(lm(HeadStyle::kLongSnout, "nose_tip").z() -
                lm(HeadStyle::kHuman, "nose_tip").z(),
            2.0);
  EXPECT_GT(lm(HeadStyle::kLongSnout, "lip_top").z() -
                lm(HeadStyle::kHuman, "lip_top").z(),
            2.5);
  // The cranium (head_top) is shared.
  EXPECT_NEAR(lm(HeadStyle::kBigEars, "head_top").y(),
              lm(HeadStyle::kHuman, "head_top").y(), 1e-9);
}

TEST(ProceduralHead, ExtremeLandmarksAreTheMeshExtremes) {
  for (HeadStyle s : kStyles) {
    for (Tessellation t : {Tessellation::kRegular, Tessellation::kJittered}) {
      SCOPED_TRACE(Name(s, t));
      const SynthHead& h = Head(s, t);
      const Vertices& x = h.mesh.positions;
      struct Rule {
        const char* name;
        int axis;
        double sign;
      };
      // Rules 1–4 of the paper: highest z, highest y, highest / lowest x.
      for (Rule rule : {Rule{"nose_tip", 2, 1}, Rule{"head_top", 1, 1},
                        Rule{"side_left", 0, 1}, Rule{"side_right", 0, -1}}) {
        SCOPED_TRACE(rule.name);
        const SynthLandmark& l = h.Landmark(rule.name);
        int best = 0;
        (rule.sign * x.col(rule.axis)).maxCoeff(&best);
        // The analytic extreme bounds every vertex...
        EXPECT_GE(rule.sign * l.surface_position[rule.axis],
                  rule.sign * x(best, rule.axis) - 1e-9);
        // ...and the extreme vertex is within one of its edges of it (the
        // landmark's vertex is the nearest one, which need not be the
        // extreme one).
        double longest_edge = 0;
        for (int w : h.mesh.topology.VertexNeighbors(VertexId(best))) {
          longest_edge =
              std::max(longest_edge, (x.row(w) - x.row(best)).norm());
        }
        EXPECT_LT((x.row(best).transpose() - l.surface_position).norm(),
                  longest_edge);
        EXPECT_LE((l.position - l.surface_position).norm(),
                  (x.row(best).transpose() - l.surface_position).norm());
      }
    }
  }
}

TEST(ProceduralHead, LandmarksFollowTheFace) {
  for (HeadStyle s : kStyles) {
    SCOPED_TRACE(StyleName(s));
    const SynthHead& h = Head(s, Tessellation::kRegular);
    auto p = [&](const char* name) {
      return h.Landmark(name).surface_position;
    };
    // Down the centreline, in the paper's order.
    const char* centre[] = {"head_top", "nose_top",   "nose_tip", "nose_bottom",
                            "lip_top",  "lip_bottom", "chin",     "throat"};
    // (The long snout's jaw reaches below its throat: there the throat is
    // only behind the chin, checked below.)
    const int checked = s == HeadStyle::kLongSnout ? 7 : 8;
    for (int i = 0; i + 1 < checked; ++i) {
      EXPECT_GT(p(centre[i]).y(), p(centre[i + 1]).y())
          << centre[i] << " vs " << centre[i + 1];
      EXPECT_NEAR(p(centre[i]).x(), 0.0, 1e-6) << centre[i];
    }
    // The middle of the contact line lies between lip_top and lip_bottom.
    const Vec3 mouth = HeadSurfacePoint(s, Vec2(0.5, MouthParameters(s)[2]));
    EXPECT_LT(mouth.y(), p("lip_top").y());
    EXPECT_GT(mouth.y(), p("lip_bottom").y());
    // The nose top is a dip between the eyes, in front of the sockets.
    EXPECT_LT(p("nose_top").z(), p("nose_tip").z() - 1.5);
    EXPECT_GT(p("nose_top").z(), p("eye_socket_left").z());
    // Nose bottom is the bend under the nose, behind the tip. The chin is
    // the menton, where the chin faces half down: further toward
    // (0, -1, 1) than the lower lip's border above it.
    EXPECT_LT(p("nose_bottom").z(), p("nose_tip").z());
    EXPECT_GT(p("chin").z() - p("chin").y(),
              p("lip_bottom").z() - p("lip_bottom").y());
    EXPECT_LT(p("throat").z(), p("chin").z() - 2.0);
    // Left is +X, and the two sides mirror each other.
    for (auto [l, r] : {std::pair{"eye_socket_left", "eye_socket_right"},
                        std::pair{"nose_bottom_left", "nose_bottom_right"},
                        std::pair{"mouth_corner_left", "mouth_corner_right"},
                        std::pair{"side_left", "side_right"}}) {
      EXPECT_GT(p(l).x(), 0.5) << l;
      EXPECT_NEAR(p(l).x(), -p(r).x(), 1e-6) << l;
      EXPECT_NEAR(p(l).y(), p(r).y(), 1e-6) << l;
      EXPECT_NEAR(p(l).z(), p(r).z(), 1e-6) << l;
    }
    EXPECT_GT(p("eye_socket_left").y(), p("nose_tip").y());
    // Every landmark's vertex is the mesh vertex nearest to it.
    for (const SynthLandmark& l : h.landmarks) {
      EXPECT_EQ(l.position, h.mesh.positions.row(l.vertex.value()).transpose());
      EXPECT_LT((l.position - l.surface_position).norm(), 0.6) << l.name;
    }
    EXPECT_EQ(h.Landmark("mouth_corner_left").vertex, h.mouth_corner_left);
  }
}

TEST(ProceduralHead, LandmarksAreTheSameSurfacePointsOnEveryTessellation) {
  const SynthHead& r = Head(HeadStyle::kBigEars, Tessellation::kRegular);
  const SynthHead& j = Head(HeadStyle::kBigEars, Tessellation::kJittered);
  ASSERT_EQ(r.landmarks.size(), LandmarkNames().size());
  for (std::size_t i = 0; i < r.landmarks.size(); ++i) {
    EXPECT_EQ(r.landmarks[i].name, LandmarkNames()[i]);
    EXPECT_EQ(r.landmarks[i].surface_position, j.landmarks[i].surface_position)
        << r.landmarks[i].name;
  }
}

TEST(ProceduralHead, RejectsBadOptionsAndNames) {
  HeadOptions o;
  o.resolution = 8;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("resolution"), std::string::npos);
  EXPECT_THROW(MakeHead(o), InvalidInputError);
  EXPECT_THROW(ParseStyle("yoda"), InvalidInputError);
  EXPECT_THROW(ParseTessellation("hex"), InvalidInputError);
  for (HeadStyle s : kStyles) EXPECT_EQ(ParseStyle(StyleName(s)), s);
  EXPECT_THROW(Head(HeadStyle::kHuman, Tessellation::kRegular).Landmark("tail"),
               InvalidInputError);
  // The smallest allowed resolution still holds a mouth.
  o.resolution = 24;
  EXPECT_TRUE(o.Check());
  const SynthHead small = MakeHead(o);
  EXPECT_TRUE(
      ValidateMesh(small.mesh.topology, small.mesh.positions).IsValid());
  EXPECT_GE(small.lip_pairs.size(), 1u);
}

}  // namespace
}  // namespace exclone::synth
