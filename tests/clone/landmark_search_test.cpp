// The §3 landmark search against independent references: ICT's 68 Multi-PIE
// landmark vertices (regions_and_landmarks.txt, dlib order), MediaPipe's
// landmark ids (vertex id = landmark id), plus bad input that must give clear
// reports (no mouth, several components, holes, odd proportions).
#include "exclone/clone/landmark_search.h"

#include "exclone/clone/clone_job.h"
#include "exclone/clone/face_region.h"
#include "exclone/clone/landmarks.h"
#include "exclone/clone/orientation.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/procedural_head.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Geometry>

#include "ict_facts.h"
#include "test_support.h"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::clone {
namespace {

using test::SharedData;

// The accuracy target of the issue: % of the face bounding-box diagonal.
constexpr double kTargetPercent = 3.0;
constexpr double kPi = 3.14159265358979323846;

// Our names → dlib 68 indices (0-based; subject's right = −X).
const std::map<std::string, int>& DlibReference() {
  static const std::map<std::string, int> kMap = {{"chin", 8},
                                                  {"nose_top", 27},
                                                  {"nose_tip", 30},
                                                  {"nose_bottom", 33},
                                                  {"nose_bottom_right", 31},
                                                  {"nose_bottom_left", 35},
                                                  {"eye_socket_right", 39},
                                                  {"eye_socket_left", 42},
                                                  {"mouth_corner_right", 48},
                                                  {"mouth_corner_left", 54},
                                                  {"lip_top", 51},
                                                  {"lip_bottom", 57}};
  return kMap;
}

// Our names → MediaPipe landmark ids (= vertex ids of the canonical face).
const std::map<std::string, int>& MediaPipeReference() {
  static const std::map<std::string, int> kMap = {{"nose_tip", 4},
                                                  {"nose_top", 168},
                                                  {"chin", 152},
                                                  {"mouth_corner_right", 61},
                                                  {"mouth_corner_left", 291},
                                                  {"lip_top", 0},
                                                  {"lip_bottom", 17},
                                                  {"nose_bottom", 2}};
  return kMap;
}

std::vector<int> IctMultiPie68() {
  return test::ReadIctFacts(SharedData("faces/ict_facekit/regions_and_landmarks.txt"))
      .MultiPie68();
}

// The box of ICT's "Face" region (vertices 0..9408, ICT's own definition),
// so the % is of the face, not of the head and neck.
double IctFaceDiagonal(const Mesh& mesh) {
  std::vector<int> face;
  for (int v = 0; v <= 9408; ++v) face.push_back(v);
  return BoundingBox(mesh.positions, face).diagonal().norm();
}

struct Row {
  std::string name;
  double percent = -1;  // -1: not found
};

// Distance of each referenced landmark to its reference vertex, in % of
// `diagonal`; prints the table.
std::vector<Row> Score(const std::string& label,
                       const Mesh& mesh,
                       const LandmarkSearchResult& r,
                       const std::map<std::string, int>& reference_vertex,
                       double diagonal) {
  std::vector<Row> rows;
  std::cout << "landmark accuracy on " << label << " (% of face diagonal "
            << diagonal << "):\n";
  for (const auto& [name, v] : reference_vertex) {
    Row row;
    row.name = name;
    const int i = r.Find(name);
    if (i >= 0) {
      row.percent =
          100 *
          (r.found[i].position - mesh.positions.row(v).transpose()).norm() /
          diagonal;
    }
    std::cout << "  " << std::setw(20) << std::left << name << std::right
              << std::setw(8) << std::fixed << std::setprecision(2)
              << row.percent << (i >= 0 ? "" : "  (not found)") << "  "
              << (i >= 0 ? r.found[i].method : "") << "\n";
    rows.push_back(row);
  }
  return rows;
}

// Every referenced landmark within the target (the references mark the same
// anatomical points the rules find: dlib 8 / MediaPipe 152 the menton,
// dlib 57 / MediaPipe 17 the lower lip's border).
void ExpectWithinTarget(const std::vector<Row>& rows) {
  for (const Row& row : rows) {
    EXPECT_GE(row.percent, 0) << row.name << " not found";
    EXPECT_LE(row.percent, kTargetPercent) << row.name;
  }
}

// Down the centreline: lip_top above lip_bottom above chin (above throat).
void ExpectCentrelineOrder(const LandmarkSearchResult& r) {
  const char* order[] = {"lip_top", "lip_bottom", "chin", "throat"};
  for (int i = 0; i + 1 < 4; ++i) {
    const int a = r.Find(order[i]), b = r.Find(order[i + 1]);
    if (a < 0 || b < 0) continue;
    EXPECT_GT(r.found[a].position.y(), r.found[b].position.y())
        << order[i] << " vs " << order[i + 1];
  }
}

class LandmarkSearchData : public ::testing::Test {
 protected:
  void SetUp() override { EXCLONE_REQUIRE_SHARED_DATA(); }
};

TEST_F(LandmarkSearchData, IctNeutralMatchesMultiPie) {
  const Mesh mesh = ReadMesh(SharedData("faces/ict_facekit/neutral.obj"));
  const auto ids = IctMultiPie68();
  ASSERT_EQ(ids.size(), 68u);
  std::map<std::string, int> ref;
  for (const auto& [name, k] : DlibReference()) ref[name] = ids[k];
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  std::cout << r.BriefReport();
  EXPECT_EQ(r.lips, "open_slit");
  EXPECT_GE(r.found.size(), 20u);
  ExpectWithinTarget(Score("ICT neutral", mesh, r, ref, IctFaceDiagonal(mesh)));
  ExpectCentrelineOrder(r);
  // The slit's corners are ICT's documented mouth corners.
  EXPECT_EQ(r.found[r.Find("mouth_corner_right")].vertex, 6648);
  EXPECT_EQ(r.found[r.Find("mouth_corner_left")].vertex, 6684);
  // A head with a neck has a throat, below the chin.
  ASSERT_GE(r.Find("throat"), 0);
  EXPECT_LT(r.found[r.Find("throat")].position.y(),
            r.found[r.Find("chin")].position.y());
}

TEST_F(LandmarkSearchData, IctIdentitySampleMatchesMultiPie) {
  const Mesh mesh =
      ReadMesh(SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  const auto ids = IctMultiPie68();
  ASSERT_EQ(ids.size(), 68u);
  std::map<std::string, int> ref;
  for (const auto& [name, k] : DlibReference()) ref[name] = ids[k];
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  std::cout << r.BriefReport();
  ExpectWithinTarget(
      Score("ICT identity_sample", mesh, r, ref, IctFaceDiagonal(mesh)));
  ExpectCentrelineOrder(r);
}

TEST_F(LandmarkSearchData, MediaPipeOpenMouthMatchesLandmarkIds) {
  const Mesh mesh = ReadMesh(SharedData(
      "faces/mediapipe_canonical_face/canonical_face_open_mouth_eyes.obj"));
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  std::cout << r.BriefReport();
  EXPECT_EQ(r.lips, "open_slit");
  ExpectWithinTarget(Score("MediaPipe canonical (open mouth)", mesh, r,
                           MediaPipeReference(),
                           BoundingBox(mesh.positions).diagonal().norm()));
  ExpectCentrelineOrder(r);
  // A face mask: cut under the chin, so there is no throat, and it says so.
  EXPECT_LT(r.Find("throat"), 0);
  bool reported = false;
  for (const auto& m : r.missing) reported |= m.name == "throat";
  EXPECT_TRUE(reported);
}

// The filled canonical face has no mouth opening and no duplicated lips:
// rule 11 cannot fire, every lip rule is reported missing by name, and the
// rules that do not need the lips still find their points.
TEST_F(LandmarkSearchData, MediaPipeFilledMouthReportsLipRulesMissing) {
  const Mesh mesh = ReadMesh(
      SharedData("faces/mediapipe_canonical_face/canonical_face_model.obj"));
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  EXPECT_EQ(r.lips, "none");
  for (const char* name : {"mouth_corner_left", "lip_top", "lip_bottom", "chin",
                           "throat", "lip_upper_00"}) {
    EXPECT_LT(r.Find(name), 0) << name;
    bool reported = false;
    for (const auto& m : r.missing) reported |= m.name == name;
    EXPECT_TRUE(reported) << name;
  }
  const double diagonal = BoundingBox(mesh.positions).diagonal().norm();
  // (nose_bottom is not checked here: without the mouth opening the walk
  // down from the tip does not stop under the nose, see the report.)
  for (const char* name : {"nose_tip", "nose_top"}) {
    const int i = r.Find(name);
    ASSERT_GE(i, 0) << name;
    const int ref = MediaPipeReference().at(name);
    EXPECT_LE(
        100 *
            (r.found[i].position - mesh.positions.row(ref).transpose()).norm() /
            diagonal,
        kTargetPercent)
        << name;
  }
}

// Suzanne (original: 3 components, eye holes, a groove mouth): no crash, the
// walk rules still end, the mouth is reported missing, and the component
// warning is given.
TEST_F(LandmarkSearchData, SuzanneReportsNoMouth) {
  const Mesh mesh = ReadMesh(SharedData("faces/suzanne/suzanne_original.obj"));
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  std::cout << r.BriefReport();
  EXPECT_EQ(r.lips, "none");
  EXPECT_LT(r.Find("lip_top"), 0);
  EXPECT_GE(r.Find("nose_tip"), 0);
  bool component_warning = false;
  for (const auto& w : r.warnings) {
    component_warning |= w.find("components") != std::string::npos;
  }
  EXPECT_TRUE(component_warning);
  EXPECT_EQ(r.found.size() + r.missing.size(),
            16u + 2u * LandmarkSearchOptions{}.lip_points_per_side);
}

// Every shared face: no exception, every name is found or reported, found
// landmarks lie on the mesh, and confidences are in [0, 1].
TEST_F(LandmarkSearchData, EverySharedFaceGivesACompleteReport) {
  for (const char* file :
       {"faces/makehuman_hm08/head_open_mouth.obj",
        "faces/makehuman_hm08/head_closed_mouth.obj",
        "faces/lee_perry_smith_head/lee_perry_smith_head.obj",
        "faces/demosthenes/demosthenes-low-res.obj",
        "faces/suzanne/suzanne_head_only.obj"}) {
    SCOPED_TRACE(file);
    const Mesh mesh = ReadMesh(SharedData(file));
    const LandmarkSearchResult r = SearchLandmarks(mesh);
    std::cout << file << ": " << r.BriefReport();
    EXPECT_EQ(r.found.size() + r.missing.size(),
              16u + 2u * LandmarkSearchOptions{}.lip_points_per_side);
    for (const auto& f : r.found) {
      if (f.vertex >= 0) {
        EXPECT_TRUE(
            f.position.isApprox(mesh.positions.row(f.vertex).transpose()));
      } else {  // a surface point (rules 2-4): on its triangle
        ASSERT_TRUE(f.point.triangle.is_valid()) << f.name;
        EXPECT_LT(
            (Evaluate(mesh.topology, mesh.positions, f.point) - f.position)
                .norm(),
            1e-9);
      }
      EXPECT_GE(f.confidence, 0);
      EXPECT_LE(f.confidence, 1);
    }
  }
}

// MakeHuman's open variant has a 38-vertex contact-line boundary; its corner
// vertices are documented (430 right, 2386 left).
TEST_F(LandmarkSearchData, MakeHumanContactLineCorners) {
  const Mesh mesh =
      ReadMesh(SharedData("faces/makehuman_hm08/head_open_mouth.obj"));
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  ASSERT_EQ(r.lips, "open_slit");
  EXPECT_EQ(r.found[r.Find("mouth_corner_right")].vertex, 430);
  EXPECT_EQ(r.found[r.Find("mouth_corner_left")].vertex, 2386);
}

// Arbitrary orientation: a rotated ICT head is detected and rotated back;
// the search on the result agrees with the search on the original.
TEST_F(LandmarkSearchData, RandomlyRotatedIctIsOrientedBack) {
  const Mesh mesh = ReadMesh(SharedData("faces/ict_facekit/neutral.obj"));
  const LandmarkSearchResult reference = SearchLandmarks(mesh);
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss;
  for (int trial = 0; trial < 3; ++trial) {
    SCOPED_TRACE(trial);
    const Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
    const Mat3 rotation = q.normalized().toRotationMatrix();
    const Mesh rotated = RotateMesh(mesh, rotation, Vec3(1, 2, 3));
    const OrientationEstimate e = EstimateOrientation(rotated);
    std::cout << e.report << "\n";
    std::string why;
    EXPECT_TRUE(ClearlyNotInConvention(e, &why) ||
                e.angle_from_convention_deg < 45);
    if (!why.empty()) {
      EXPECT_NE(why.find("exclone orient"), std::string::npos);
      EXPECT_NE(why.find("--up"), std::string::npos);
      EXPECT_NE(why.find("--forward"), std::string::npos);
    }
    // The detected frame undoes the rotation (up to a few degrees).
    const Mat3 recovered = e.convention_from_mesh * rotation;
    EXPECT_LT((recovered - Mat3::Identity()).norm(), 0.1);
    const Mesh oriented = RotateMesh(rotated, e.convention_from_mesh, e.center);
    const LandmarkSearchResult r = SearchLandmarks(oriented);
    for (const char* name : {"nose_tip", "nose_top", "mouth_corner_left",
                             "mouth_corner_right", "chin"}) {
      ASSERT_GE(r.Find(name), 0) << name;
      const int a = r.found[r.Find(name)].vertex;
      const int b = reference.found[reference.Find(name)].vertex;
      ASSERT_GE(a, 0);
      ASSERT_GE(b, 0);
      EXPECT_LT((mesh.positions.row(a) - mesh.positions.row(b)).norm() /
                    IctFaceDiagonal(mesh) * 100,
                kTargetPercent)
          << name;
    }
  }
}

// Meshes in the convention are not refused.
TEST_F(LandmarkSearchData, InConventionMeshesAreAccepted) {
  for (const char* file :
       {"faces/ict_facekit/neutral.obj",
        "faces/ict_facekit/identities/identity_sample.obj",
        "faces/mediapipe_canonical_face/canonical_face_model.obj",
        "faces/makehuman_hm08/head_open_mouth.obj",
        "faces/lee_perry_smith_head/lee_perry_smith_head.obj",
        "faces/suzanne/suzanne_head_only.obj",
        "faces/demosthenes/demosthenes-low-res.obj"}) {
    const Mesh mesh = ReadMesh(SharedData(file));
    const OrientationEstimate e = EstimateOrientation(mesh);
    std::cout << file << ": " << e.report << "\n";
    std::string why;
    EXPECT_FALSE(ClearlyNotInConvention(e, &why)) << file << ": " << why;
  }
}

// ---- synthetic meshes (no shared data needed) -----------------------------

// The built-in heads know their landmarks exactly (synth applies the §3
// rules to the analytic surface). Distances in % of the head's bounding-box
// diagonal; every style, the long snout (extreme proportions) included, must
// meet the 3 % target for every name and give a complete report.
TEST(LandmarkSearch, BuiltInHeadsMatchTheirExactLandmarks) {
  using synth::HeadStyle;
  using synth::Tessellation;
  for (HeadStyle style : {HeadStyle::kHuman, HeadStyle::kBigEars,
                          HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
    for (Tessellation tess :
         {Tessellation::kRegular, Tessellation::kJittered}) {
      synth::HeadOptions options;
      options.style = style;
      options.tessellation = tess;
      const synth::SynthHead head = synth::MakeHead(options);
      const std::string label =
          synth::StyleName(style) + "/" + synth::TessellationName(tess);
      SCOPED_TRACE(label);
      const LandmarkSearchResult r = SearchLandmarks(head.mesh);
      EXPECT_EQ(r.lips, "duplicated");
      EXPECT_EQ(r.found.size() + r.missing.size(),
                16u + 2u * LandmarkSearchOptions{}.lip_points_per_side);
      const double diagonal =
          BoundingBox(head.mesh.positions).diagonal().norm();
      std::cout << "built-in head " << label << " (% of diagonal " << diagonal
                << "): " << r.BriefReport();
      for (const synth::SynthLandmark& truth : head.landmarks) {
        const int i = r.Find(truth.name);
        const double percent =
            i < 0
                ? -1
                : 100 * (r.found[i].position - truth.surface_position).norm() /
                      diagonal;
        std::cout << "  " << std::setw(20) << std::left << truth.name
                  << std::right << std::setw(8) << std::fixed
                  << std::setprecision(2) << percent << "\n";
        EXPECT_GE(i, 0) << truth.name;
        EXPECT_LE(percent, kTargetPercent) << truth.name;
      }
    }
  }
}

// Worst distance (% of `diagonal`) of a search on `head` rotated by `tilt`
// about `centre` from the head's exact landmarks rotated the same way;
// `*missing` counts the exact landmarks the search did not find.
double WorstTiltedPercent(const synth::SynthHead& head, const Mat3& tilt,
                          const Vec3& centre, double diagonal,
                          const LandmarkSearchResult& r, int* missing) {
  double w = 0;
  *missing = 0;
  for (const synth::SynthLandmark& truth : head.landmarks) {
    const int i = r.Find(truth.name);
    if (i < 0) {
      ++*missing;
      continue;
    }
    const Vec3 want = tilt * (truth.surface_position - centre) + centre;
    w = std::max(w, 100 * (r.found[i].position - want).norm() / diagonal);
  }
  return w;
}

bool SaysTilted(const LandmarkSearchResult& r) {
  return std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.find("tilted") != std::string::npos;
  });
}

// A head a few degrees off the convention (roll and yaw, as scans come):
// the rules walk along +Y, +Z and x = 0, so FindLandmarks searches on a
// copy rotated so the detected mirror plane is x = 0, and every exact
// landmark is found again within the 3 % target, in the mesh's own frame.
// The same search on the tilted mesh as it is loses or misplaces some.
TEST(LandmarkSearch, SmallRollAndYawAreCorrectedBeforeTheRules) {
  synth::HeadOptions options;
  options.tessellation = synth::Tessellation::kJittered;
  const synth::SynthHead head = synth::MakeHead(options);
  const double diagonal = BoundingBox(head.mesh.positions).diagonal().norm();
  for (const auto& [roll, yaw] : std::vector<std::pair<double, double>>{
           {10.0, 0.0}, {0.0, 12.0}, {-8.0, 15.0}}) {
    SCOPED_TRACE(testing::Message() << "roll " << roll << ", yaw " << yaw);
    const Mat3 tilt =
        (Eigen::AngleAxisd(yaw * kPi / 180, Vec3::UnitY()) *
         Eigen::AngleAxisd(roll * kPi / 180, Vec3::UnitZ()))
            .toRotationMatrix();
    const Vec3 centre(0.5, 1.0, -2.0);
    const Mesh tilted = RotateMesh(head.mesh, tilt, centre);
    const auto worst = [&](const LandmarkSearchResult& r, int* missing) {
      return WorstTiltedPercent(head, tilt, centre, diagonal, r, missing);
    };
    const LandmarkSearchResult r = FindLandmarks(tilted);
    int missing = 0;
    EXPECT_LE(worst(r, &missing), kTargetPercent);
    EXPECT_EQ(missing, 0);
    EXPECT_TRUE(SaysTilted(r));
    FindLandmarksOptions off;
    off.max_roll_yaw_deg = 180;
    int missing_off = 0;
    const double worst_off = worst(FindLandmarks(tilted, off), &missing_off);
    std::cout << "roll " << roll << " yaw " << yaw << ": corrected worst "
              << worst(r, &missing) << " %, as it is " << worst_off << " % with "
              << missing_off << " missing\n";
    EXPECT_TRUE(worst_off > kTargetPercent || missing_off > 0);
  }
  // An upright head is searched as it is: no rotation, no warning.
  const LandmarkSearchResult upright = FindLandmarks(head.mesh);
  for (const std::string& w : upright.warnings) {
    EXPECT_EQ(w.find("tilted"), std::string::npos) << w;
  }
}

// A head nodding a few degrees (pitch about +X, as scans come): the rules'
// walks along +Y and +Z drift, so FindLandmarks also searches on a copy
// pitched until the E-line (nose tip to chin) is at its mean on upright
// faces, and every exact landmark is found again within the 3 % target in
// the mesh's own frame. The same search without the pitch correction
// loses or misplaces some.
TEST(LandmarkSearch, SmallPitchIsCorrectedBeforeTheRules) {
  for (const synth::Tessellation tessellation :
       {synth::Tessellation::kRegular, synth::Tessellation::kJittered}) {
    synth::HeadOptions options;
    options.tessellation = tessellation;
    const synth::SynthHead head = synth::MakeHead(options);
    const double diagonal = BoundingBox(head.mesh.positions).diagonal().norm();
    for (const double pitch : {-20.0, -10.0, 10.0, 20.0}) {
      SCOPED_TRACE(testing::Message() << synth::TessellationName(tessellation)
                                      << ", pitch " << pitch);
      const Mat3 tilt = Eigen::AngleAxisd(pitch * kPi / 180, Vec3::UnitX())
                            .toRotationMatrix();
      const Vec3 centre(0.5, 1.0, -2.0);
      const Mesh tilted = RotateMesh(head.mesh, tilt, centre);
      const auto worst = [&](const LandmarkSearchResult& r, int* missing) {
        return WorstTiltedPercent(head, tilt, centre, diagonal, r, missing);
      };
      const LandmarkSearchResult r = FindLandmarks(tilted);
      int missing = 0;
      const double worst_on = worst(r, &missing);
      EXPECT_LE(worst_on, kTargetPercent);
      EXPECT_EQ(missing, 0);
      EXPECT_TRUE(SaysTilted(r));
      FindLandmarksOptions off;
      off.max_pitch_deg = 180;
      int missing_off = 0;
      const double worst_off = worst(FindLandmarks(tilted, off), &missing_off);
      std::cout << synth::TessellationName(tessellation) << " pitch " << pitch
                << ": corrected worst " << worst_on << " %, as it is "
                << worst_off << " % with " << missing_off << " missing\n";
      EXPECT_TRUE(worst_off > kTargetPercent || missing_off > 0);
    }
  }
}

// A closed box: a mesh with no face features. The extreme rules fire; the
// walks end (no endless walk) and what cannot be found is reported.
TEST(LandmarkSearch, FeaturelessGridTerminatesAndReports) {
  // A height field z = 0 grid (a flat plate) facing +Z.
  const int n = 30;
  std::vector<std::vector<int>> quads;
  Vertices p(n * n, 3);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) p.row(i * n + j) << j, i, 0.0;
  }
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j + 1 < n; ++j) {
      quads.push_back(
          {i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j});
    }
  }
  Mesh mesh{MeshTopology::FromPolygons(n * n, quads), p};
  const LandmarkSearchResult r = SearchLandmarks(mesh);
  EXPECT_EQ(r.found.size() + r.missing.size(),
            16u + 2u * LandmarkSearchOptions{}.lip_points_per_side);
  EXPECT_EQ(r.lips, "none");
  EXPECT_LT(r.Find("nose_top"), 0);  // flat: no local minimum anywhere
}

// Holes where the rules walk: the built-in head with the polygons around
// the chin and around the left side of the nose removed. The search ends,
// every name is found or reported, what it finds lies on the mesh, and the
// landmarks whose surface is gone are not reported where the hole is.
TEST(LandmarkSearch, HolesWhereTheRulesWalkGiveACompleteReport) {
  const synth::SynthHead head = synth::MakeHead({});
  const Mesh& full = head.mesh;
  const double diagonal = BoundingBox(full.positions).diagonal().norm();
  const Vec3 chin = head.Landmark("chin").surface_position;
  const Vec3 nose_left = head.Landmark("nose_bottom_left").surface_position;
  std::vector<std::vector<int>> kept;
  for (int f = 0; f < full.topology.num_faces(); ++f) {
    std::vector<int> poly;
    Vec3 centroid = Vec3::Zero();
    for (int v : full.topology.FaceVertices(FaceId(f))) {
      poly.push_back(v);
      centroid += full.positions.row(v).transpose();
    }
    centroid /= static_cast<double>(poly.size());
    if ((centroid - chin).norm() < 0.04 * diagonal ||
        (centroid - nose_left).norm() < 0.03 * diagonal) {
      continue;
    }
    kept.push_back(poly);
  }
  ASSERT_LT(kept.size(), static_cast<std::size_t>(full.topology.num_faces()));
  const Mesh holed{MeshTopology::FromPolygons(full.num_vertices(), kept),
                   full.positions};
  const LandmarkSearchResult r = SearchLandmarks(holed);
  std::cout << "built-in head with two holes: " << r.BriefReport();
  for (const auto& f : r.found) {
    if (f.name == "chin" || f.name == "nose_bottom_left") {
      std::cout << "  " << f.name << ": " << f.method << "\n";
    }
  }
  EXPECT_EQ(r.found.size() + r.missing.size(),
            16u + 2u * LandmarkSearchOptions{}.lip_points_per_side);
  for (const auto& f : r.found) {
    EXPECT_GE(f.confidence, 0);
    EXPECT_LE(f.confidence, 1);
    const Vec3 on_mesh =
        f.vertex >= 0 ? Vec3(holed.positions.row(f.vertex).transpose())
                      : Evaluate(holed.topology, holed.positions, f.point);
    EXPECT_LT((on_mesh - f.position).norm(), 1e-9) << f.name;
  }
  // Rules away from the holes are unaffected.
  for (const char* name : {"nose_tip", "nose_top", "nose_bottom_right",
                           "mouth_corner_left", "lip_top"}) {
    const int i = r.Find(name);
    ASSERT_GE(i, 0) << name;
    EXPECT_LE(100 *
                  (r.found[i].position - head.Landmark(name).surface_position)
                      .norm() /
                  diagonal,
              kTargetPercent)
        << name;
  }
  // The two rules that run into the holes say so.
  for (const char* name : {"chin", "nose_bottom_left"}) {
    bool reported = false;
    for (const auto& m : r.missing) reported |= m.name == name;
    EXPECT_TRUE(reported) << name;
  }
  // Where the surface is gone no landmark is put: a found chin or left
  // nose bottom lies on the rim of its hole at least, not inside it.
  for (const auto& [name, centre, radius] :
       {std::tuple{"chin", chin, 0.04},
        {"nose_bottom_left", nose_left, 0.03}}) {
    const int i = r.Find(name);
    if (i >= 0) {
      EXPECT_GT((r.found[i].position - centre).norm(), 0.5 * radius * diagonal)
          << name;
    }
  }
}

TEST(LandmarkSearch, RejectsBadInput) {
  Mesh empty;
  EXPECT_THROW(SearchLandmarks(empty), InvalidInputError);
  LandmarkSearchOptions o;
  o.max_walk_steps = 0;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("max_walk_steps"), std::string::npos);
}

// Manual entries replace automatic ones by name and add new ones; the file
// written says which are manual and reads back with ReadLandmarks.
TEST(LandmarkSearch, ManualEditsReplaceAndAddAndRoundTrip) {
  Vertices p(4, 3);
  p << 0, 0, 1, 1, 0, 0, 0, 1, 0, -1, 0, 0;
  Triangles t(4, 3);
  t << 0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2;
  Mesh mesh{MeshTopology::FromTriangles(4, t), p};
  LandmarkSearchResult r = SearchLandmarks(mesh);
  ASSERT_GE(r.Find("nose_tip"), 0);
  EXPECT_EQ(r.found[r.Find("nose_tip")].vertex, 0);
  const LandmarkSet manual = ParseLandmarks(
      R"({"landmarks": [{"name": "nose_tip", "vertex": 2},
                        {"name": "extra", "position": [0.2, 0.2, 0.6]}]})",
      "manual.json", mesh);
  ApplyManualLandmarks(manual, &r);
  EXPECT_EQ(r.found[r.Find("nose_tip")].vertex, 2);
  EXPECT_TRUE(r.found[r.Find("nose_tip")].manual);
  ASSERT_GE(r.Find("extra"), 0);
  EXPECT_TRUE(r.found[r.Find("extra")].manual);
  const std::string text = LandmarkSearchJson(r);
  const auto doc = nlohmann::json::parse(text);
  EXPECT_EQ(doc["manual"].size(), 2u);
  const LandmarkSet back = ParseLandmarks(text, "out.json", mesh);
  ASSERT_EQ(back.size(), static_cast<int>(r.found.size()));
  for (const auto& f : r.found) {
    const int i = back.Find(f.name);
    ASSERT_GE(i, 0);
    EXPECT_LT((back.landmarks[i].position - f.position).norm(), 1e-9);
  }
}

TEST(Orientation, AxisNames) {
  const Mat3 r = RotationFromAxisNames("z", "-y");
  // Mesh +z (up) goes to +Y, mesh −y (forward) goes to +Z.
  EXPECT_TRUE((r * Vec3::UnitZ()).isApprox(Vec3::UnitY()));
  EXPECT_TRUE((r * -Vec3::UnitY()).isApprox(Vec3::UnitZ()));
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_THROW(RotationFromAxisNames("y", "-y"), InvalidInputError);
  EXPECT_THROW(RotationFromAxisNames("w", "z"), InvalidInputError);
}

// Debug aid: EXCLONE_DUMP_WALKS=<mesh relative path> prints every walk.
// `exclone clone` without landmark files runs the search on both meshes; a
// mesh it refuses is named by its file: here a target whose triangles all
// have zero area (every vertex on the x axis), and a source turned upside
// down (clearly not in the convention).
TEST(LandmarkSearch, CloneJobNamesTheMeshTheSearchRefuses) {
  const auto dir = test::CreateTestDir();
  const synth::SynthHead head = synth::MakeHead({});
  WriteObj(dir / "head.obj", head.mesh);
  Mesh flat = head.mesh;
  flat.positions.col(1).setZero();
  flat.positions.col(2).setZero();
  WriteObj(dir / "flat_target.obj", flat);
  // Rolled 50° about +Z: clearly not upright, and not axis-aligned either
  // (an axis-aligned turn, a Z-up export, is searched turned back).
  const Mesh tilted = RotateMesh(
      head.mesh, Eigen::AngleAxisd(50 * M_PI / 180, Vec3::UnitZ()).toRotationMatrix(),
      Vec3::Zero());
  WriteObj(dir / "tilted.obj", tilted);
  std::filesystem::create_directories(dir / "shapes");
  ObjWriteOptions v_only;
  v_only.write_faces = false;
  WriteObj(dir / "shapes/rest.obj", head.mesh.topology, head.mesh.positions,
           v_only);
  const auto expect_named = [&](const char* source, const char* target,
                                const char* named, const char* problem) {
    CloneJobOptions o;
    o.source = dir / source;
    o.target = dir / target;
    o.blendshapes = dir / "shapes";
    o.out = dir / "out";
    try {
      RunCloneJob(o);
      ADD_FAILURE() << "no error for " << named;
    } catch (const InvalidInputError& err) {
      const std::string m = err.what();
      EXPECT_EQ(m.rfind((dir / named).string() + ": ", 0), 0u) << m;
      EXPECT_NE(m.find(problem), std::string::npos) << m;
    }
  };
  expect_named("head.obj", "flat_target.obj", "flat_target.obj", "zero area");
  expect_named("tilted.obj", "head.obj", "tilted.obj", "exclone orient");
}

TEST(LandmarkSearchDebug, DumpWalks) {
  const char* file = std::getenv("EXCLONE_DUMP_WALKS");
  if (!file) GTEST_SKIP() << "set EXCLONE_DUMP_WALKS to a shared mesh";
  const Mesh mesh = ReadMesh(test::SharedData(file));
  LandmarkSearchOptions o;
  o.record_walks = true;
  const LandmarkSearchResult r = SearchLandmarks(mesh, o);
  for (const auto& w : r.walks) {
    std::cout << w.rule << ":";
    for (int v : w.vertices) {
      std::cout << " " << v << "(" << mesh.positions.row(v) << ")";
    }
    std::cout << "\n  start neighbours:";
    for (int w : mesh.topology.VertexNeighbors(VertexId(w.vertices[0]))) {
      std::cout << " " << w << "(" << mesh.positions.row(w) << ")";
    }
    std::cout << "\n";
  }
  std::cout << r.BriefReport();
}

// The face region (face_region.h) of the built-in head holds its face
// landmarks and not the back of the head; a slab hung under the chin (a
// bust's chest, not reaching forward of the nose) stays outside it.
// A head with eyeballs (and anything else in separate parts) is searched on
// the head alone: the same landmarks as on the head by itself, their ids
// and surface points those of the combined mesh (parts listed first here,
// so every head id moves).
TEST(LandmarkSearch, SeparatePartsDoNotChangeTheLandmarks) {
  const synth::SynthHead head = synth::MakeHead();
  const LandmarkSearchResult alone = FindLandmarks(head.mesh);
  ASSERT_GE(alone.found.size(), 10u);
  const Vec3 right_eye = alone.found[alone.Find("eye_socket_right")].position;
  const Vec3 left_eye = alone.found[alone.Find("eye_socket_left")].position;
  // Two octahedral "eyeballs" of radius 1.2 cm around the eye sockets,
  // 0.5 cm in front of them (they poke out of the head).
  std::vector<Vec3> points;
  std::vector<std::vector<int>> polygons;
  for (const Vec3& c : {right_eye, left_eye}) {
    const int first = static_cast<int>(points.size());
    const double r = 1.2;
    for (const Vec3& d : {Vec3(r, 0, 0), Vec3(-r, 0, 0), Vec3(0, r, 0), Vec3(0, -r, 0),
                          Vec3(0, 0, r), Vec3(0, 0, -r)}) {
      points.push_back(c + Vec3(0, 0, 0.5) + d);
    }
    for (const auto& t : {std::array<int, 3>{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                          {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}}) {
      polygons.push_back({first + t[0], first + t[1], first + t[2]});
    }
  }
  const int shift = static_cast<int>(points.size());
  for (int f = 0; f < head.mesh.topology.num_faces(); ++f) {
    std::vector<int> face;
    for (int v : head.mesh.topology.FaceVertices(FaceId(f))) face.push_back(v + shift);
    polygons.push_back(face);
  }
  Mesh with_eyes;
  with_eyes.positions.resize(shift + head.mesh.num_vertices(), 3);
  for (int i = 0; i < shift; ++i) with_eyes.positions.row(i) = points[i].transpose();
  with_eyes.positions.bottomRows(head.mesh.num_vertices()) = head.mesh.positions;
  with_eyes.topology =
      MeshTopology::FromPolygons(static_cast<int>(with_eyes.positions.rows()), polygons);

  const LandmarkSearchResult both = FindLandmarks(with_eyes);
  ASSERT_EQ(both.found.size(), alone.found.size());
  for (std::size_t k = 0; k < alone.found.size(); ++k) {
    const FoundLandmark& a = alone.found[k];
    const FoundLandmark& b = both.found[k];
    EXPECT_EQ(b.name, a.name);
    EXPECT_LT((b.position - a.position).norm(), 1e-12) << a.name;
    EXPECT_EQ(b.vertex, a.vertex < 0 ? -1 : a.vertex + shift) << a.name;
    if (a.vertex < 0) {
      // The surface point, on the combined mesh, is the same point.
      EXPECT_LT((Evaluate(with_eyes.topology, with_eyes.positions, b.point) - a.position).norm(),
                1e-9)
          << a.name;
    }
  }
  bool said = false;
  for (const std::string& w : both.warnings) {
    said |= w.find("3 connected parts: searched on the largest") != std::string::npos;
  }
  EXPECT_TRUE(said);
}

// A head whose faces are wound inward (normals into the head) gets the
// landmarks and the orientation of the outward head: the rules' normal cues
// are read with the winding reversed, and the search says so.
TEST(LandmarkSearch, InwardWoundHeadGivesTheSameLandmarks) {
  const synth::SynthHead head = synth::MakeHead();
  const Mesh inward{ReversedWinding(head.mesh.topology), head.mesh.positions};
  const LandmarkSearchResult a = FindLandmarks(head.mesh);
  const LandmarkSearchResult b = FindLandmarks(inward);
  ASSERT_GE(a.found.size(), 10u);
  ASSERT_EQ(b.found.size(), a.found.size());
  for (std::size_t k = 0; k < a.found.size(); ++k) {
    EXPECT_EQ(b.found[k].name, a.found[k].name);
    EXPECT_LT((b.found[k].position - a.found[k].position).norm(), 1e-12) << a.found[k].name;
    EXPECT_EQ(b.found[k].vertex, a.found[k].vertex) << a.found[k].name;
    EXPECT_LT((Evaluate(inward.topology, inward.positions, b.found[k].point) -
               a.found[k].position).norm(), 1e-9)
        << a.found[k].name;
  }
  bool said = false;
  for (const std::string& w : b.warnings) said |= w.find("wound inward") != std::string::npos;
  EXPECT_TRUE(said);
  const OrientationEstimate oa = EstimateOrientation(head.mesh);
  const OrientationEstimate ob = EstimateOrientation(inward);
  EXPECT_LT((oa.up_in_mesh - ob.up_in_mesh).norm(), 1e-12);
  EXPECT_LT((oa.forward_in_mesh - ob.forward_in_mesh).norm(), 1e-12);
  EXPECT_EQ(oa.nose_vertex, ob.nose_vertex);
}

// Meshes exported in another axis-aligned frame (Z up, upside down, facing
// +X) get the upright mesh's landmarks, found on them turned back, and a
// warning naming the axes; with auto_orient off they are refused.
TEST(LandmarkSearch, AxisAlignedTurnsAreSearchedTurnedBack) {
  const synth::SynthHead head = synth::MakeHead();
  const LandmarkSearchResult upright = FindLandmarks(head.mesh);
  ASSERT_GE(upright.found.size(), 10u);
  EXPECT_TRUE(upright.auto_up.empty());
  for (const auto& [up, forward] : std::vector<std::pair<std::string, std::string>>{
           {"z", "-y"}, {"-y", "-z"}, {"y", "x"}}) {
    SCOPED_TRACE(up + " / " + forward);
    // Turned from the convention into a mesh with these axes.
    const Mat3 to_mesh = RotationFromAxisNames(up, forward).transpose();
    Mesh turned = head.mesh;
    turned.positions = (head.mesh.positions * to_mesh.transpose()).eval();
    const LandmarkSearchResult r = FindLandmarks(turned);
    EXPECT_EQ(r.auto_up, up);
    EXPECT_EQ(r.auto_forward, forward);
    ASSERT_EQ(r.found.size(), upright.found.size());
    for (std::size_t k = 0; k < r.found.size(); ++k) {
      EXPECT_EQ(r.found[k].name, upright.found[k].name);
      EXPECT_LT((r.found[k].position - to_mesh * upright.found[k].position).norm(), 1e-9)
          << r.found[k].name;
    }
    ASSERT_FALSE(r.warnings.empty());
    EXPECT_NE(r.warnings[0].find("turned from up " + up), std::string::npos) << r.warnings[0];
    FindLandmarksOptions off;
    off.auto_orient = false;
    EXPECT_THROW(FindLandmarks(turned, off), InvalidInputError);
  }
}

// `exclone clone` without landmark files onto a target whose faces are wound
// inward: the same outputs as onto the outward file, and they keep the
// file's winding (before, the search read the nose's overhang upside down
// and refused the mesh as "178 deg from +Y up").
TEST(LandmarkSearch, CloneJobOntoAnInwardWoundTargetClonesAsOntoTheOutwardOne) {
  const auto dir = test::CreateTestDir();
  const synth::SynthHead source = synth::MakeHead({});
  synth::HeadOptions ho;
  ho.style = synth::HeadStyle::kBigEars;
  const synth::SynthHead target = synth::MakeHead(ho);
  WriteObj(dir / "source.obj", source.mesh);
  WriteObj(dir / "target.obj", target.mesh);
  const Mesh inward{ReversedWinding(target.mesh.topology), target.mesh.positions};
  WriteObj(dir / "target_inward.obj", inward);
  std::filesystem::create_directories(dir / "shapes");
  ObjWriteOptions v_only;
  v_only.write_faces = false;
  const int jaw = source.expressions.Find("jaw_open");
  ASSERT_GE(jaw, 0);
  WriteObj(dir / "shapes/jaw_open.obj", source.mesh.topology,
           Vertices(source.mesh.positions + source.expressions.deltas[jaw]), v_only);
  Vertices out[2];
  for (const bool flipped : {false, true}) {
    CloneJobOptions o;
    o.source = dir / "source.obj";
    o.target = dir / (flipped ? "target_inward.obj" : "target.obj");
    o.blendshapes = dir / "shapes";
    o.out = dir / (flipped ? "out_inward" : "out");
    RunCloneJob(o);
    const Mesh m = ReadMesh(o.out / "jaw_open.obj");
    out[flipped] = m.positions;
    // The output has the file's faces.
    const MeshTopology& want = flipped ? inward.topology : target.mesh.topology;
    ASSERT_EQ(m.topology.num_faces(), want.num_faces());
    for (int f = 0; f < want.num_faces(); f += 97) {
      EXPECT_EQ(m.topology.FaceVertices(FaceId(f))[1], want.FaceVertices(FaceId(f))[1]);
    }
  }
  const double motion = (out[0] - target.mesh.positions).cwiseAbs().maxCoeff();
  ASSERT_GT(motion, 0.5);
  EXPECT_LT((out[1] - out[0]).cwiseAbs().maxCoeff(), 1e-6 * motion);
}

// The orientation of a head with a separate part is the head's: a slab
// beside it (a prop, a shoulder pad) would tilt the principal axes.
TEST(Orientation, ASeparatePartDoesNotTiltTheHead) {
  const synth::SynthHead head = synth::MakeHead();
  const int n = head.mesh.num_vertices();
  std::vector<std::vector<int>> polygons;
  for (int f = 0; f < head.mesh.topology.num_faces(); ++f) {
    const auto face = head.mesh.topology.FaceVertices(FaceId(f));
    polygons.emplace_back(face.begin(), face.end());
  }
  // A 20 × 20 cm slab, tilted 30° and 15 cm to the head's left.
  const int grid = 10;
  Vertices p(n + grid * grid, 3);
  p.topRows(n) = head.mesh.positions;
  for (int i = 0; i < grid; ++i) {
    for (int j = 0; j < grid; ++j) {
      const double u = -10 + 20.0 * i / (grid - 1), v = -10 + 20.0 * j / (grid - 1);
      p.row(n + i * grid + j) = Vec3(15 + 0.5 * v, u, 0.87 * v).transpose();
      if (i + 1 < grid && j + 1 < grid) {
        const int a = n + i * grid + j;
        polygons.push_back({a, a + grid, a + grid + 1, a + 1});
      }
    }
  }
  Mesh with_slab;
  with_slab.positions = p;
  with_slab.topology = MeshTopology::FromPolygons(n + grid * grid, polygons);
  const OrientationEstimate a = EstimateOrientation(head.mesh);
  const OrientationEstimate b = EstimateOrientation(with_slab);
  EXPECT_LT((a.up_in_mesh - b.up_in_mesh).norm(), 1e-12);
  EXPECT_LT((a.forward_in_mesh - b.forward_in_mesh).norm(), 1e-12);
  EXPECT_LT((a.center - b.center).norm(), 1e-12);
  EXPECT_EQ(a.nose_vertex, b.nose_vertex);
}

TEST(FaceRegion, HoldsTheFaceAndLeavesTheChestOut) {
  const synth::SynthHead head = synth::MakeHead();
  Mesh bust = head.mesh;
  // The chest: a 30 × 10 cm slab 25 cm below the head centre, in front
  // of the neck but behind the nose.
  const double zmax = head.mesh.positions.col(2).maxCoeff();
  const int n0 = bust.num_vertices();
  const int grid = 12;
  Vertices p(n0 + grid * grid, 3);
  p.topRows(n0) = head.mesh.positions;
  for (int i = 0; i < grid; ++i) {
    for (int j = 0; j < grid; ++j) {
      p.row(n0 + i * grid + j) =
          Vec3(-15 + 30.0 * i / (grid - 1), -25 - 10.0 * j / (grid - 1), zmax - 4).transpose();
    }
  }
  Triangles t(head.mesh.topology.num_triangles() + 2 * (grid - 1) * (grid - 1), 3);
  t.topRows(head.mesh.topology.num_triangles()) = head.mesh.topology.triangles();
  int k = head.mesh.topology.num_triangles();
  for (int i = 0; i + 1 < grid; ++i) {
    for (int j = 0; j + 1 < grid; ++j) {
      const int a = n0 + i * grid + j, b = a + grid, c = a + 1, d = b + 1;
      t.row(k++) << a, b, c;  // normals toward +Z
      t.row(k++) << c, b, d;
    }
  }
  bust.positions = p;
  bust.topology = MeshTopology::FromTriangles(p.rows(), t);
  for (const Mesh* mesh : std::vector<const Mesh*>{&head.mesh, &bust}) {
    const FaceRegion r = FindFaceRegion(*mesh);
    ASSERT_TRUE(r.found) << r.report;
    EXPECT_TRUE(std::is_sorted(r.vertices.begin(), r.vertices.end()));
    std::vector<char> in(mesh->num_vertices(), 0);
    for (int v : r.vertices) in[v] = 1;
    for (const synth::SynthLandmark& l : head.landmarks) {
      if (l.name == "head_top" || l.name.rfind("side_", 0) == 0) continue;
      EXPECT_TRUE(in[l.vertex.value()]) << l.name << " outside the region: " << r.report;
    }
    int back = 0;
    for (int v = 0; v < head.mesh.num_vertices(); ++v) {
      if (head.mesh.positions(v, 2) < head.mesh.positions.col(2).minCoeff() + 1) {
        ++back;
        EXPECT_FALSE(in[v]) << "back of the head vertex " << v;
      }
    }
    EXPECT_GT(back, 0);
    for (int v = n0; v < mesh->num_vertices(); ++v) EXPECT_FALSE(in[v]) << "chest vertex " << v;
  }
}

// A Z-up export: the same region as upright, found on its own (auto_orient)
// or with --up z --forward -y; with auto_orient off it is refused (found =
// false, the report says why, nothing thrown).
TEST(FaceRegion, NamedAxesFindTheRegionOfATurnedMesh) {
  const synth::SynthHead head = synth::MakeHead();
  Mesh turned = head.mesh;
  const Mat3 R = RotationFromAxisNames("z", "-y").transpose();  // upright → Z up
  turned.positions = (head.mesh.positions * R.transpose()).eval();
  const FaceRegion upright = FindFaceRegion(head.mesh);
  const FaceRegion found = FindFaceRegion(turned);
  ASSERT_TRUE(found.found) << found.report;
  EXPECT_NEAR(found.radius, upright.radius, 1e-9 * upright.radius);
  EXPECT_EQ(found.vertices, upright.vertices);
  FaceRegionOptions off;
  off.landmarks.auto_orient = false;
  const FaceRegion refused = FindFaceRegion(turned, off);
  EXPECT_FALSE(refused.found);
  EXPECT_NE(refused.report.find("refused"), std::string::npos) << refused.report;
  FaceRegionOptions o;
  o.landmarks.up = "z";
  o.landmarks.forward = "-y";
  const FaceRegion named = FindFaceRegion(turned, o);
  ASSERT_TRUE(named.found) << named.report;
  EXPECT_NEAR(named.radius, upright.radius, 1e-9 * upright.radius);
  EXPECT_EQ(named.vertices, upright.vertices);
  EXPECT_THROW(FindFaceRegion(head.mesh, [] {
                 FaceRegionOptions bad;
                 bad.radius_per_nose_to_head_top = 0;
                 return bad;
               }()),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::clone
