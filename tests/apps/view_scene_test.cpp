// `exclone view` scenes with live cloning (apps/view_scene.h): the target
// frame is the saved operator applied to the source frame at playback time,
// the deformed source (figure 12) moves with the source motion, recorded
// markers land on their bound points, and the landmark editing loop (pick,
// add, save, re-clone) rebuilds the operator from the edited landmarks.
#include "view_scene.h"

#include "exclone/capture/recording_io.h"
#include "exclone/clone/landmarks.h"
#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/marker_map.h"
#include "exclone/synth/procedural_head.h"
#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/viewer.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "run_command.h"
#include "test_heads.h"
#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::cli {
namespace {

namespace fs = std::filesystem;

// The landmark the target file lacks in the editing loop: p14 is on the
// front of the head (θ = 75°, φ = 0), visible from the camera.
constexpr const char* kMissing = "p14";

// float operator products of motions ~0.3 cm on a ~20 cm head.
constexpr double kFloatTolerance = 1e-4;

Vertices SmoothMotion(const Vertices& p) {
  Vertices m(p.rows(), 3);
  for (int i = 0; i < p.rows(); ++i) {
    m.row(i) = Eigen::RowVector3d(0.3 * std::sin(0.3 * p(i, 1)),
                                  0.2 * std::cos(0.2 * p(i, 0)),
                                  0.1 + 0.05 * std::sin(0.4 * p(i, 2)));
  }
  return m;
}

double MaxAbs(const Vertices& a, const Vertices& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

// A test head (source), its linear transform (target: same topology, so a
// landmark has the same vertex id on both), a 3-frame source animation
// (rest, half, full SmoothMotion) and landmark files of nearest vertices.
class ViewSceneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::CreateTestDir();
    source_ = test::MakeTestHead(20, 28, false).mesh;
    target_ = source_;
    Eigen::Matrix3d a = Eigen::Vector3d(1.2, 1.0, 0.9).asDiagonal();
    target_.positions = (source_.positions * a.transpose()).rowwise() +
                        Eigen::RowVector3d(0, 0.5, 0);
    // And a change of shape no affine map makes: the correspondence is
    // computed with the target mapped into the source's frame by the
    // landmarks' affine map, where a purely affine target is the source
    // itself whatever the landmarks (the editing test needs them to matter).
    for (int i = 0; i < target_.num_vertices(); ++i) {
      const Eigen::RowVector3d p = source_.positions.row(i);
      target_.positions.row(i) +=
          Eigen::RowVector3d(0.4 * std::sin(0.35 * p.y()), 0.3 * std::cos(0.3 * p.x()), 0.0);
    }
    WriteObj(dir_ / "source.obj", source_);
    WriteObj(dir_ / "target.obj", target_);
    // What the scene reads (OBJ text), so direct builds see the same input.
    source_ = ReadMesh(dir_ / "source.obj");
    target_ = ReadMesh(dir_ / "target.obj");
    Animation anim;
    anim.frame_rate = 30;
    anim.frames.resize(3, 3 * source_.num_vertices());
    const Vertices motion = SmoothMotion(source_.positions);
    for (int f = 0; f < 3; ++f) {
      anim.SetFrame(f, source_.positions + 0.5 * f * motion);
    }
    WritePc2(dir_ / "source.pc2", anim);
    frames_ = anim;
    for (const clone::Landmark& l :
         test::TestHeadLandmarks(source_).landmarks) {
      Eigen::Index v = 0;
      (source_.positions.rowwise() - l.position.transpose())
          .rowwise()
          .squaredNorm()
          .minCoeff(&v);
      // Two analytic points can snap to one vertex ("nose" and "p14" on
      // this tessellation): keep the first.
      if (std::find(ids_.begin(), ids_.end(), int(v)) != ids_.end()) continue;
      names_.push_back(l.name);
      ids_.push_back(static_cast<int>(v));
    }
  }

  // Viewer landmark file of the names/ids, leaving out `skip`.
  fs::path WriteViewerLandmarks(const std::string& file,
                                const Mesh& mesh,
                                const std::string& skip = "") const {
    std::vector<viewer::Landmark> lms;
    for (std::size_t i = 0; i < names_.size(); ++i) {
      if (names_[i] == skip) continue;
      lms.push_back({names_[i], VertexId(ids_[i]),
                     mesh.positions.row(ids_[i]).transpose()});
    }
    viewer::WriteLandmarks(dir_ / file, lms);
    return dir_ / file;
  }

  clone::CloneOperator DirectBuild(const std::string& skip = "") const {
    std::vector<int> ids;
    std::vector<std::string> names;
    for (std::size_t i = 0; i < names_.size(); ++i) {
      if (names_[i] == skip) continue;
      ids.push_back(ids_[i]);
      names.push_back(names_[i]);
    }
    return clone::CloneOperator::Build(
        source_, clone::LandmarksFromVertices(source_, ids, names), target_,
        clone::LandmarksFromVertices(target_, ids, names));
  }

  ViewSceneOptions BaseOptions() const {
    ViewSceneOptions o;
    o.files.source = dir_ / "source.obj";
    o.files.source_animation = dir_ / "source.pc2";
    o.files.target = dir_ / "target.obj";
    return o;
  }

  fs::path dir_;
  Mesh source_, target_;
  Animation frames_;
  std::vector<std::string> names_;
  std::vector<int> ids_;
};

TEST_F(ViewSceneTest, LiveCloningAppliesTheSavedOperatorPerFrame) {
  const clone::CloneOperator op = DirectBuild();
  op.Save(dir_ / "op.bin");
  ViewSceneOptions o = BaseOptions();
  o.operator_path = dir_ / "op.bin";
  const ViewScene v = BuildViewScene(o);
  // A loaded operator has no deformed source: two meshes, and a note.
  ASSERT_EQ(v.scene.meshes.size(), 2u);
  EXPECT_EQ(v.scene.meshes[kTargetMesh].derived_from, kSourceMesh);
  EXPECT_EQ(v.scene.meshes[kTargetMesh].animation, nullptr);
  for (int f = 0; f < 3; ++f) {
    const auto positions = viewer::ScenePositions(v.scene, f);
    const Vertices expected =
        target_.positions +
        op.ApplyMotion(frames_.Frame(f) - source_.positions);
    EXPECT_LT(MaxAbs(positions[kTargetMesh], expected), kFloatTolerance)
        << "frame " << f;
  }
  // Frame 0 is the source at rest: the target at rest.
  EXPECT_LT(MaxAbs(viewer::ScenePositions(v.scene, 0)[kTargetMesh],
                   target_.positions),
            kFloatTolerance);
  // The full motion moves the target (not a copy of the rest).
  EXPECT_GT(MaxAbs(viewer::ScenePositions(v.scene, 2)[kTargetMesh],
                   target_.positions),
            0.05);

  // With a deformed-source mesh: a third view that moves with the source.
  Mesh deformed = source_;
  deformed.positions = op.deformed_source();
  WriteObj(dir_ / "deformed.obj", deformed);
  o.deformed_source = dir_ / "deformed.obj";
  const ViewScene v3 = BuildViewScene(o);
  ASSERT_EQ(v3.scene.meshes.size(), 3u);
  EXPECT_EQ(v3.scene.num_views(), 3);
  const auto p2 = viewer::ScenePositions(v3.scene, 2);
  EXPECT_LT(MaxAbs(p2[2], op.deformed_source() +
                              (frames_.Frame(2) - source_.positions)),
            1e-5);  // OBJ text round trip of the deformed source
}

// `exclone render --operator`: the target half of the frames moves with the
// live-cloned motion (frame 0 = rest, frame 2 = full motion).
TEST_F(ViewSceneTest, RenderCommandClonesLive) {
  std::string why;
  if (!viewer::DisplayAvailable(&why)) {
    GTEST_SKIP() << "no display, render test skipped: " << why;
  }
  DirectBuild().Save(dir_ / "op.bin");
  std::string out;
  ASSERT_EQ(RunCommandCapturingStdout(
                "render",
                {"--source", (dir_ / "source.obj").string(),
                 "--source-animation", (dir_ / "source.pc2").string(),
                 "--target", (dir_ / "target.obj").string(), "--operator",
                 (dir_ / "op.bin").string(), "--out", (dir_ / "r").string(),
                 "--frames", "0,2", "--no-sheet", "--width", "400", "--height",
                 "200"},
                &out),
            0)
      << out;
  EXPECT_NE(out.find("live cloning"), std::string::npos) << out;
  const viewer::Image a = viewer::ReadPng(dir_ / "r" / "frame_0000.png");
  const viewer::Image b = viewer::ReadPng(dir_ / "r" / "frame_0002.png");
  ASSERT_EQ(a.width, 400);
  // Pixels that change between the frames, in the source (left) and the
  // target (right) half, away from the caption strip at the bottom.
  int left = 0, right = 0;
  for (int y = 0; y < 160; ++y) {
    for (int x = 0; x < a.width; ++x) {
      const bool changed = a.At(x, y) != b.At(x, y);
      (x < a.width / 2 ? left : right) += changed;
    }
  }
  EXPECT_GT(left, 100);
  EXPECT_GT(right, 100);  // the target moves: cloned, not its rest pose
}

TEST_F(ViewSceneTest, RejectsMismatchedOperatorsAndConflictingInputs) {
  Mesh other = test::MakeTestHead(12, 16, false).mesh;
  const clone::CloneOperator op =
      clone::CloneOperator::Build(source_, test::TestHeadLandmarks(source_),
                                  other, test::TestHeadLandmarks(other));
  op.Save(dir_ / "other.bin");
  ViewSceneOptions o = BaseOptions();
  o.operator_path = dir_ / "other.bin";
  try {
    BuildViewScene(o);
    FAIL() << "an operator for another target was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("other.bin"), std::string::npos)
        << e.what();
  }
  o.files.target_animation = dir_ / "source.pc2";
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("not both"), std::string::npos) << why;
  o = BaseOptions();
  o.build_operator = true;  // without landmark files
  EXPECT_FALSE(o.Check(&why));
  o = BaseOptions();
  o.recording = dir_ / "x.c3d";  // without a map
  EXPECT_FALSE(o.Check(&why));
}

TEST_F(ViewSceneTest, BuiltOperatorShowsTheDeformedSource) {
  ViewSceneOptions o = BaseOptions();
  o.build_operator = true;
  o.files.source_landmarks = WriteViewerLandmarks("s.json", source_);
  o.files.target_landmarks = WriteViewerLandmarks("t.json", target_);
  const ViewScene v = BuildViewScene(o);
  ASSERT_EQ(v.scene.meshes.size(), 3u);
  ASSERT_TRUE(*v.current);
  const clone::CloneOperator direct = DirectBuild();
  // The same landmarks give the same operator as a direct build.
  EXPECT_LT((direct.matrix() - (*v.current)->matrix()).norm(), 1e-6);
  const auto p = viewer::ScenePositions(v.scene, 2);
  EXPECT_LT(MaxAbs(p[2], direct.deformed_source() +
                             (frames_.Frame(2) - source_.positions)),
            1e-9);
  EXPECT_LT(MaxAbs(p[kTargetMesh],
                   target_.positions + direct.ApplyMotion(frames_.Frame(2) -
                                                          source_.positions)),
            kFloatTolerance);
  // The deformed-source overlay variant: wireframe in the target view.
  o.deformed_source_overlay = true;
  const ViewScene w = BuildViewScene(o);
  ASSERT_EQ(w.scene.meshes.size(), 3u);
  EXPECT_TRUE(w.scene.meshes[2].is_overlay);
  EXPECT_EQ(w.scene.meshes[2].view, w.scene.meshes[kTargetMesh].view);
  EXPECT_EQ(w.scene.num_views(), 2);
}

// Recorded interactor events: pick the target's "p14" vertex (front, on the
// nose), add the landmark (named after the one the target lacks), save,
// re-clone.
TEST_F(ViewSceneTest, EditingLoopAddsSavesAndReclones) {
  std::string why;
  if (!viewer::DisplayAvailable(&why)) {
    GTEST_SKIP() << "no display, viewer test skipped: " << why;
  }
  ViewSceneOptions o = BaseOptions();
  o.build_operator = true;
  o.files.source_landmarks = WriteViewerLandmarks("s.json", source_);
  o.files.target_landmarks = WriteViewerLandmarks("t.json", target_, kMissing);
  ViewScene setup = BuildViewScene(o);
  const auto before = *setup.current;
  ASSERT_TRUE(before);
  viewer::ViewerOptions vo;
  vo.width = 900;
  vo.height = 400;
  vo.offscreen = true;
  vo.start_playing = false;
  vo.landmark_files = {dir_ / "s_out.json", dir_ / "t_out.json"};
  vo.reclone = setup.reclone;
  viewer::Viewer view(std::move(setup.scene), vo);
  view.ShowFrame(0);

  const auto it = std::find(names_.begin(), names_.end(), kMissing);
  ASSERT_NE(it, names_.end());
  const int nose = ids_[it - names_.begin()];
  const viewer::SceneMesh& t = view.scene().meshes[kTargetMesh];
  const Eigen::Vector4d h =
      view.WorldToNdc(t.view) *
      target_.positions.row(nose).transpose().homogeneous();
  const viewer::PixelRect r = view.ViewRect(t.view);
  const int x = static_cast<int>(r.x + 0.5 * (h.x() / h.w() + 1) * r.width);
  const int y_down =
      static_cast<int>(r.y + (1 - 0.5 * (h.y() / h.w() + 1)) * r.height);
  const int y = vo.height - 1 - y_down;  // VTK display: origin bottom-left
  auto key = [](int px, int py, char k) {
    std::ostringstream os;
    const int code = static_cast<unsigned char>(k);
    os << "MouseMoveEvent " << px << " " << py << " 0 0 0 0\n"
       << "KeyPressEvent " << px << " " << py << " 0 " << code << " 1 " << k
       << "\n"
       << "CharEvent " << px << " " << py << " 0 " << code << " 1 " << k << "\n"
       << "KeyReleaseEvent " << px << " " << py << " 0 " << code << " 1 " << k
       << "\n";
    return os.str();
  };
  view.PlayEvents("# StreamVersion 1.1\n" + key(x, y, 'a') + key(10, 10, 's') +
                  key(10, 10, 'u'));

  // The landmark was added where the cursor was, with the missing name.
  const auto& lms = view.scene().meshes[kTargetMesh].landmarks;
  ASSERT_EQ(lms.size(), names_.size());
  EXPECT_EQ(lms.back().name, kMissing);
  EXPECT_EQ(lms.back().vertex, VertexId(nose));
  // The saved file reads back through clone's reader (the format the
  // clone command takes) with the new landmark at that vertex.
  ASSERT_TRUE(fs::exists(dir_ / "t_out.json"));
  const clone::LandmarkSet saved =
      clone::ReadLandmarks(dir_ / "t_out.json", target_);
  ASSERT_EQ(saved.size(), static_cast<int>(names_.size()));
  const int k = saved.Find(kMissing);
  ASSERT_GE(k, 0);
  EXPECT_EQ(saved.landmarks[k].vertex, nose);

  // Re-clone replaced the operator with one built from all the landmarks.
  EXPECT_EQ(view.summary().reclones, 1);
  const auto after = *setup.current;
  ASSERT_TRUE(after);
  EXPECT_NE(after, before);
  const clone::CloneOperator direct = DirectBuild();
  const clone::CloneOperator without_nose = DirectBuild(kMissing);
  EXPECT_LT((direct.matrix() - after->matrix()).norm(), 1e-6);
  // The edit changes the operator by far more than the 1e-6 the two
  // equalities allow (measured 0.14 on this warped target; on the purely
  // affine target used before session 13 it was 1.05e-5, and 3.8e-6 with the
  // correspondence in the source's frame, where that target is the source).
  EXPECT_GT((without_nose.matrix() - after->matrix()).norm(), 1e-3);
  EXPECT_LT((without_nose.matrix() - before->matrix()).norm(), 1e-6);
  // Playback continues with the new operator.
  view.ShowFrame(2);
  const auto p = viewer::ScenePositions(view.scene(), 2);
  EXPECT_LT(MaxAbs(p[kTargetMesh],
                   target_.positions + direct.ApplyMotion(frames_.Frame(2) -
                                                          source_.positions)),
            kFloatTolerance);
}

}  // namespace
}  // namespace exclone::cli

namespace exclone::cli {
namespace {

// The committed sample recording (recordings/README.md) on the head it was
// made from: after head stabilisation and the capture → source similarity,
// the rigid markers sit on their bound points in every frame although the
// head turns and sways, and the face markers do at the neutral frame.
TEST(ViewSceneMarkers, RecordedMarkersLandOnTheirBoundPositions) {
  const fs::path recording = "recordings/tour_clean.c3d";
  const fs::path map_file = "recordings/tour_clean.marker_map.json";
  if (!fs::exists(recording) || !fs::exists(map_file)) {
    GTEST_SKIP() << "run from the repository root (recordings/ missing)";
  }
  const fs::path dir = test::CreateTestDir();
  WriteObj(dir / "head.obj", synth::MakeHead().mesh);
  ViewSceneOptions o;
  o.files.source = dir / "head.obj";
  o.recording = recording;
  o.marker_map = map_file;
  const ViewScene v = BuildViewScene(o);
  ASSERT_EQ(v.scene.markers.size(), 2u);
  const viewer::MarkerSet& recorded = v.scene.markers[0];
  const viewer::MarkerSet& bound = v.scene.markers[1];
  ASSERT_EQ(recorded.frames.size(), bound.frames.size());
  ASSERT_GT(recorded.frames.size(), 200u);
  EXPECT_EQ(v.scene.num_frames(), static_cast<int>(recorded.frames.size()));
  const solve::MarkerMap map = solve::ReadMarkerMap(map_file);
  const MarkerSequence seq = capture::ReadRecording(recording).sequence;
  double rigid_max = 0, face_neutral_max = 0, face_moved_max = 0;
  for (std::size_t f = 0; f < recorded.frames.size(); ++f) {
    for (int k = 0; k < seq.num_markers(); ++k) {
      const int e = map.Find(seq.labels[k]);
      ASSERT_GE(e, 0);
      const double d =
          (recorded.frames[f].row(k) - bound.frames[f].row(k)).norm();
      ASSERT_TRUE(std::isfinite(d)) << "frame " << f << " marker " << k;
      if (map.markers[e].role == solve::MarkerRole::kRigid) {
        rigid_max = std::max(rigid_max, d);
      } else if (f == 0) {
        face_neutral_max = std::max(face_neutral_max, d);
      } else {
        face_moved_max = std::max(face_moved_max, d);
      }
    }
  }
  // cm; the recording stores mm with C3D float precision.
  EXPECT_LT(rigid_max, 0.02);
  EXPECT_LT(face_neutral_max, 0.02);
  // Expressions move face markers off the rest-pose bound points (the
  // source has no animation here): the markers follow the recording.
  EXPECT_GT(face_moved_max, 0.3);
}

}  // namespace
}  // namespace exclone::cli
