// BindToFace (pipeline/face_binding.h): the whole-mesh and the face-region
// bindings, the closer one kept, and the whole-mesh one when the region
// cannot be bound to.
#include "exclone/pipeline/face_binding.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "exclone/synth/procedural_head.h"
#include "exclone/synth/synthetic_recording.h"

namespace exclone::pipeline {
namespace {

struct Take {
  synth::SynthHead head = synth::MakeHead();
  synth::SyntheticRecording rec = synth::MakeRecording(
      head, synth::DefaultMarkerLayout(head.style), synth::DefaultPerformance(), {});
};

const Take& TheTake() {
  static const Take t;
  return t;
}

TEST(FaceBinding, KeepsTheCloserOfTheTwoFits) {
  const Take& t = TheTake();
  const FaceBindingResult r = BindToFace(t.rec.markers, t.head.mesh);
  ASSERT_TRUE(r.region.found) << r.region.report;
  ASSERT_GT(r.whole_mesh_mean_mm, 0);
  ASSERT_GT(r.region_mean_mm, 0);
  EXPECT_EQ(r.within_region, r.region_mean_mm < r.whole_mesh_mean_mm);
  EXPECT_DOUBLE_EQ(r.binding.mean_distance_mm,
                   std::min(r.whole_mesh_mean_mm, r.region_mean_mm));
  EXPECT_NE(r.report.find(r.within_region ? "kept the region's" : "kept the whole mesh's"),
            std::string::npos) << r.report;
  // Off, or a vertex range given: the whole mesh only, exactly BindMarkers.
  FaceBindingOptions off;
  off.face_region = false;
  const FaceBindingResult w = BindToFace(t.rec.markers, t.head.mesh, off);
  EXPECT_FALSE(w.region.found);
  EXPECT_EQ(w.region_mean_mm, -1);
  EXPECT_DOUBLE_EQ(w.binding.mean_distance_mm, r.whole_mesh_mean_mm);
}

// A region too small to hold a triangle (the nose tip alone): reported, and
// the whole-mesh binding kept instead of the job failing.
TEST(FaceBinding, ARegionWithoutTrianglesKeepsTheWholeMeshBinding) {
  const Take& t = TheTake();
  FaceBindingOptions o;
  o.region.radius_per_nose_to_head_top = 1e-9;
  const FaceBindingResult r = BindToFace(t.rec.markers, t.head.mesh, o);
  EXPECT_FALSE(r.within_region);
  EXPECT_DOUBLE_EQ(r.binding.mean_distance_mm, r.whole_mesh_mean_mm);
  EXPECT_NE(r.report.find("could not be bound"), std::string::npos) << r.report;
}

}  // namespace
}  // namespace exclone::pipeline
