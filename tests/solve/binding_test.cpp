#include "exclone/solve/binding.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "shapes.h"
#include "synthetic_face.h"

namespace exclone::solve {
namespace {

class BindingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    face_ = new test::SyntheticFace(test::MakeSyntheticFace(0.5));
    test::SyntheticTakeOptions o;
    o.num_frames = 40;
    take_ = new test::SyntheticTake(test::MakeSyntheticTake(*face_, o));
  }
  static void TearDownTestSuite() {
    delete face_;
    delete take_;
  }
  static test::SyntheticFace* face_;
  static test::SyntheticTake* take_;
};
test::SyntheticFace* BindingTest::face_ = nullptr;
test::SyntheticTake* BindingTest::take_ = nullptr;

TEST_F(BindingTest, FindsTheRigidHeadMarkers) {
  const auto rigid = FindRigidMarkers(take_->sequence, 1.0);
  for (const std::string& l : take_->rigid_labels) {
    const MarkerId id = *take_->sequence.FindMarker(l);
    EXPECT_NE(std::find(rigid.begin(), rigid.end(), id), rigid.end()) << l;
  }
  for (const char* l : {"lip_lo0", "lip_lo1", "lip_up1", "face0"}) {
    const MarkerId id = *take_->sequence.FindMarker(l);
    EXPECT_EQ(std::find(rigid.begin(), rigid.end(), id), rigid.end()) << l;
  }
}

TEST_F(BindingTest, NeutralFrameIsTheUndeformedOne) {
  const auto rigid = FindRigidMarkers(take_->sequence, 1.0);
  // The take opens with a neutral hold (frames 0..5 of 40) and ends neutral.
  const int f = FindNeutralFrame(take_->sequence, rigid);
  EXPECT_TRUE(f <= 5 || f == take_->sequence.num_frames() - 1) << f;
}

TEST_F(BindingTest, AlignsAndBindsWithoutHints) {
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult r = BindMarkers(take_->sequence, face_->mesh, o);
  // True scale: 0.1 cm per mm.
  EXPECT_NEAR(r.scale, 0.1, 0.002);
  EXPECT_EQ(r.mesh_unit, "cm");
  EXPECT_EQ(r.marker_unit, "mm");
  const Sim3 truth = take_->capture_from_source.Inverse();
  for (std::size_t j = 0; j < take_->sites.size(); ++j) {
    const int e = r.map.Find(take_->face_labels[j]);
    ASSERT_GE(e, 0);
    const MarkerMapEntry& entry = r.map.markers[e];
    EXPECT_NE(entry.role, MarkerRole::kIgnore);
    const Vec3 bound = entry.binding.Position(face_->mesh.topology,
                                              face_->mesh.positions);
    const Vec3 want = Evaluate(face_->mesh.topology, face_->mesh.positions,
                               take_->sites[j]);
    // The mask's only feature is the nose, so the cloud can slide a little
    // along the dome: sites within 5 mm, markers on the surface within 1 mm.
    EXPECT_LT((bound - want).norm(), 0.5) << entry.label;
    EXPECT_LT(r.markers[e].distance_mm, 2.0) << entry.label;
  }
  // The map's transform agrees with the generator's.
  const Vec3 p(30, -250, 1020);
  EXPECT_LT((r.source_from_capture.Apply(p) - truth.Apply(p)).norm(), 0.2);
  // The take was recorded on the mesh itself: same size, nothing to warn.
  EXPECT_NEAR(r.relative_size, 1.0, 0.02);
  for (const std::string& w : r.warnings) {
    EXPECT_EQ(w.find("do not fit"), std::string::npos) << w;
    EXPECT_EQ(w.find("times the size"), std::string::npos) << w;
  }
}

// A source with a separate part in front of the skin (an eyeball, a
// prop): one face marker sits on the part's outer tip in the neutral frame,
// 6.5 mm off the skin. The markers are bound to the skin (the largest part)
// alone, exactly as onto the skin by itself, and the binding says so.
TEST_F(BindingTest, BindsToTheSkinOfASourceWithSeveralParts) {
  const Mesh& face = face_->mesh;
  const int n = face.num_vertices();
  const int j = 0;
  const Vec3 site = Evaluate(face.topology, face.positions, take_->sites[j]);
  const Triangles& tris = face.topology.triangles();
  const auto t = tris.row(take_->sites[j].triangle.value());
  Vec3 normal = (face.positions.row(t(1)) - face.positions.row(t(0)))
                    .cross(face.positions.row(t(2)) - face.positions.row(t(0)))
                    .transpose()
                    .normalized();
  if (normal.dot(site - face.positions.colwise().mean().transpose()) < 0) normal = -normal;
  const Vec3 centre = site + 0.5 * normal;
  const double r = 0.15;
  Mat3 axes;
  axes.col(0) = normal.unitOrthogonal();
  axes.col(1) = normal.cross(axes.col(0));
  axes.col(2) = normal;  // vertex n + 4 is the outer tip
  const Mesh with_part = test::WithOctahedra(face, {{centre, r, axes}});
  MarkerSequence seq = take_->sequence;
  const MarkerId id = *seq.FindMarker(take_->face_labels[j]);
  seq.SetPosition(0, id, take_->capture_from_source.Apply(Vec3(centre + r * normal)));
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult res = BindMarkers(seq, with_part, o);
  // The same binding as onto the skin alone (this featureless mask's ICP
  // is weak in scale, so a marker 6.5 mm off the skin moves the whole fit:
  // compared with the same take, not with the truth).
  const BindingResult alone = BindMarkers(seq, face, o);
  EXPECT_EQ(res.scale, alone.scale);
  ASSERT_EQ(res.map.markers.size(), alone.map.markers.size());
  for (std::size_t k = 0; k < alone.map.markers.size(); ++k) {
    if (!alone.map.markers[k].binding.is_bound()) continue;
    const Vec3 pa = alone.map.markers[k].binding.Position(face.topology, face.positions);
    const Vec3 pw =
        res.map.markers[k].binding.Position(with_part.topology, with_part.positions);
    EXPECT_LT((pa - pw).norm(), 1e-9) << alone.map.markers[k].label;
  }
  const int e = res.map.Find(take_->face_labels[j]);
  ASSERT_GE(e, 0);
  const SurfacePoint bound = res.map.markers[e].binding.AsSurfacePoint(with_part.topology);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(with_part.topology.triangles()(bound.triangle.value(), k), n);
  }
  EXPECT_GT(res.markers[e].distance_mm, 0.1);  // on the part it would be 0
  EXPECT_TRUE(std::any_of(res.warnings.begin(), res.warnings.end(), [](const std::string& w) {
    return w.find("source mesh has 2 separate parts: markers are bound to the largest") !=
           std::string::npos;
  }));
}

// An actor three times the mesh's size: relative_size is the mesh's face
// over the actor's (1/3), and the binding says it is not a face of the
// mesh's size.
TEST_F(BindingTest, ReportsAnActorOfAnotherSize) {
  MarkerSequence big = take_->sequence;
  big.positions *= 3.0;
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult r = BindMarkers(big, face_->mesh, o);
  // The ICP of the featureless mask finds 1/3 within ~10 % here; the
  // point is the direction of relative_size and the warning.
  EXPECT_GT(r.relative_size, 0.25);
  EXPECT_LT(r.relative_size, 0.5);
  EXPECT_EQ(r.mesh_unit, "cm");
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.find("times the size") != std::string::npos;
  }));
}

// Markers that are not on this face (each face marker 80 mm off the skin
// in its own direction, as a take of another body part or another mesh):
// bound anyway, but most are far and the result says so.
TEST_F(BindingTest, WarnsWhenMostMarkersAreFarFromTheSurface) {
  MarkerSequence s = take_->sequence;
  for (std::size_t j = 0; j < take_->face_labels.size(); ++j) {
    const MarkerId id = *s.FindMarker(take_->face_labels[j]);
    const double a = 2.399963 * static_cast<double>(j);  // golden angle
    const Vec3 off = 80.0 * Vec3(std::cos(a), std::sin(a), std::cos(1.7 * a)).normalized();
    for (int f = 0; f < s.num_frames(); ++f) {
      s.positions.block<1, 3>(f, 3 * id.value()) += off.transpose();
    }
  }
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult r = BindMarkers(s, face_->mesh, o);
  ASSERT_GT(2 * r.num_far, static_cast<int>(take_->face_labels.size()));
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.find("do not fit") != std::string::npos;
  }));
}

TEST_F(BindingTest, HintsAndBadHints) {
  BindingOptions o;
  o.neutral_frame = 0;
  o.hints["nope"] = VertexId(1);
  EXPECT_THROW(BindMarkers(take_->sequence, face_->mesh, o), InvalidInputError);
  o.hints.clear();
  o.hints["face0"] = VertexId(1 << 29);
  EXPECT_THROW(BindMarkers(take_->sequence, face_->mesh, o), InvalidInputError);
}

// Worst distance (cm) from a face marker's bound point to its true site.
double WorstSiteError(const BindingResult& r, const test::SyntheticFace& face,
                      const test::SyntheticTake& take) {
  double worst = 0;
  for (std::size_t j = 0; j < take.sites.size(); ++j) {
    const int e = r.map.Find(take.face_labels[j]);
    if (e < 0 || !r.map.markers[e].binding.is_bound()) return 1e9;
    const Vec3 bound = r.map.markers[e].binding.Position(face.mesh.topology,
                                                         face.mesh.positions);
    const Vec3 want = Evaluate(face.mesh.topology, face.mesh.positions, take.sites[j]);
    worst = std::max(worst, (bound - want).norm());
  }
  return worst;
}

// A take in m or cm labelled mm (a CSV says nothing): read in the unit its
// spread says, with a warning, and every mm quantity (the rigid set's 1 mm
// tolerance, the distances, the scale) as for the same take in mm.
TEST_F(BindingTest, DetectsMarkersInTheWrongUnit) {
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult in_mm = BindMarkers(take_->sequence, face_->mesh, o);
  for (const auto& [unit, factor] : {std::pair<std::string, double>{"m", 1000.0},
                                     {"cm", 10.0}}) {
    SCOPED_TRACE(unit);
    MarkerSequence s = take_->sequence;
    s.positions /= factor;
    const BindingResult r = BindMarkers(s, face_->mesh, o);
    EXPECT_EQ(r.marker_unit, unit);
    EXPECT_EQ(r.map.capture_mm_per_unit, factor);
    EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(), [&](const std::string& w) {
      return w.find("look like " + unit) != std::string::npos;
    }));
    EXPECT_NEAR(r.scale, 0.1, 0.002);  // mesh cm per mm, as in mm
    EXPECT_EQ(r.rigid, in_mm.rigid);  // in m, every marker looked rigid
    for (const std::string& l : take_->rigid_labels) {
      EXPECT_NE(std::find(r.rigid.begin(), r.rigid.end(), *s.FindMarker(l)),
                r.rigid.end()) << l;
    }
    EXPECT_LT(WorstSiteError(r, *face_, *take_), 0.5);
    EXPECT_NEAR(r.mean_distance_mm, in_mm.mean_distance_mm, 1e-6);
    // The map round-trips the factor.
    EXPECT_EQ(ParseMarkerMap(MarkerMapToJson(r.map), "map").capture_mm_per_unit, factor);
  }
}

// The binding does not depend on how the capture frame is turned: the take
// turned by rotations that map no axis onto an axis binds every site where
// the unturned take does (the search tries the principal-axis pairings and
// several scales and offsets, not only the 24 axis-aligned turns).
TEST_F(BindingTest, BindsTheSameWhateverWayTheCaptureFrameIsTurned) {
  BindingOptions o;
  o.neutral_frame = 0;
  const double reference = WorstSiteError(BindMarkers(take_->sequence, face_->mesh, o),
                                          *face_, *take_);
  ASSERT_LT(reference, 0.5);
  const std::vector<Eigen::Quaterniond> turns = {
      Eigen::Quaterniond(Eigen::AngleAxisd(0.61, Vec3(0, 0, 1))),
      Eigen::Quaterniond(Eigen::AngleAxisd(2.3, Vec3(1, 2, -1).normalized())),
      Eigen::Quaterniond(Eigen::AngleAxisd(-1.9, Vec3(-3, 1, 2).normalized()))};
  for (const Eigen::Quaterniond& q : turns) {
    MarkerSequence s = take_->sequence;
    const Mat3 R = q.toRotationMatrix();
    for (int f = 0; f < s.num_frames(); ++f) {
      for (int i = 0; i < s.num_markers(); ++i) {
        auto p = s.positions.block<1, 3>(f, 3 * i);
        p = (R * p.transpose() + Vec3(400, -900, 250)).transpose();
      }
    }
    const BindingResult r = BindMarkers(s, face_->mesh, o);
    EXPECT_LT(WorstSiteError(r, *face_, *take_), 0.5) << q.coeffs().transpose();
    EXPECT_NEAR(r.scale, 0.1, 0.002);
  }
}

TEST_F(BindingTest, NeverVisibleMarkerIsIgnored) {
  MarkerSequence s = take_->sequence;
  const MarkerId id = *s.FindMarker("face3");
  for (int f = 0; f < s.num_frames(); ++f) s.SetInvalid(f, id);
  BindingOptions o;
  o.neutral_frame = 0;
  const BindingResult r = BindMarkers(s, face_->mesh, o);
  const int e = r.map.Find("face3");
  ASSERT_GE(e, 0);
  EXPECT_EQ(r.map.markers[e].role, MarkerRole::kIgnore);
  EXPECT_TRUE(r.markers[e].never_visible);
}

// A take without head markers whose most rigid markers are three close
// together (as three markers around the nose in Facial-Sing without its
// head band): the binding keeps them and says that they are small against
// the face; the take's own head markers, spread over the head, give no such
// warning; --rigid none (detect_rigid = false) binds without a rigid set.
TEST_F(BindingTest, WarnsWhenTheDetectedRigidSetIsSmallAgainstTheFace) {
  auto small_warning = [](const BindingResult& r) {
    for (const std::string& w : r.warnings) {
      if (w.find("detected rigid markers") != std::string::npos) return true;
    }
    return false;
  };
  BindingOptions o;
  o.neutral_frame = 0;
  EXPECT_FALSE(small_warning(BindMarkers(take_->sequence, face_->mesh, o)));

  // The head markers replaced by three shrunk copies of them: m + 0.1 (p − m)
  // about their centroid m, an affine combination of rigidly moving points,
  // so rigid too, and a tenth of the spread.
  const MarkerSequence& full = take_->sequence;
  MarkerSequence s;
  for (const std::string& l : full.labels) {
    if (std::find(take_->rigid_labels.begin(), take_->rigid_labels.end(), l) ==
        take_->rigid_labels.end()) {
      s.labels.push_back(l);
    }
  }
  const int face_markers = s.num_markers();
  for (int k = 0; k < 3; ++k) s.labels.push_back("small" + std::to_string(k));
  s.frame_rate = full.frame_rate;
  s.Allocate(full.num_frames());
  ASSERT_GE(take_->rigid_labels.size(), 3u);
  for (int f = 0; f < full.num_frames(); ++f) {
    // The face markers also wobble by up to 7 mm after the neutral frame 0
    // (this take's expressions leave most of them still, and still markers
    // would make a wide rigid set).
    for (int i = 0; i < face_markers; ++i) {
      const MarkerId from = *full.FindMarker(s.labels[i]);
      Vec3 wobble = Vec3::Zero();
      if (f > 0) {
        wobble = 4 * Vec3(std::sin(0.9 * f + 2.399 * i), std::cos(1.3 * f + 0.7 * i * i),
                          std::sin(1.7 * f + 1.3 * i));
      }
      if (full.IsValid(f, from)) {
        s.SetPosition(f, MarkerId(i), full.Position(f, from) + wobble);
      }
    }
    Vec3 m = Vec3::Zero();
    for (int k = 0; k < 3; ++k) m += full.Position(f, *full.FindMarker(take_->rigid_labels[k]));
    m /= 3;
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = full.Position(f, *full.FindMarker(take_->rigid_labels[k]));
      s.SetPosition(f, MarkerId(face_markers + k), m + 0.1 * (p - m));
    }
  }
  const BindingResult small = BindMarkers(s, face_->mesh, o);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NE(std::find(small.rigid.begin(), small.rigid.end(), MarkerId(face_markers + k)),
              small.rigid.end()) << k;
  }
  EXPECT_TRUE(small_warning(small)) << [&] {
    std::string all = "rigid " + std::to_string(small.rigid.size()) + ":";
    for (MarkerId r : small.rigid) all += " " + s.labels[r.value()];
    for (const std::string& w : small.warnings) all += "\n" + w;
    return all;
  }();
  o.detect_rigid = false;
  const BindingResult none = BindMarkers(s, face_->mesh, o);
  EXPECT_TRUE(none.rigid.empty());
  EXPECT_FALSE(small_warning(none));
  for (const std::string& w : none.warnings) {
    EXPECT_EQ(w.find("no rigid marker set"), std::string::npos) << w;
  }
}

}  // namespace
}  // namespace exclone::solve
