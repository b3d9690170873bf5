// MeshTopology and validation on the real ICT source face: its boundary
// loops must equal the ordered cycles listed in regions_and_landmarks.txt
// (computed independently of exclone), up to start and direction.
#include <algorithm>

#include <gtest/gtest.h>

#include "exclone/core/mesh_io.h"
#include "exclone/core/validation.h"
#include "ict_facts.h"
#include "test_support.h"

namespace exclone {
namespace {

// True if b is a rotation of a, or of a reversed.
bool SameCycle(std::vector<int> a, const std::vector<int>& b) {
  if (a.size() != b.size() || a.empty()) return false;
  for (int pass = 0; pass < 2; ++pass) {
    auto it = std::find(a.begin(), a.end(), b[0]);
    if (it != a.end()) {
      std::rotate(a.begin(), it, a.end());
      if (a == b) return true;
    }
    std::reverse(a.begin(), a.end());
  }
  return false;
}

TEST(IctTopology, BoundaryLoopsMatchTheListedCycles) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh mesh = ReadObj(test::SharedData("faces/ict_facekit/neutral.obj"));
  const test::IctFacts facts =
      test::ReadIctFacts(test::SharedData("faces/ict_facekit/regions_and_landmarks.txt"));
  const auto loops = mesh.topology.BoundaryLoops();
  ASSERT_EQ(loops.size(), 4u);
  std::vector<std::size_t> lengths;
  for (const auto& l : loops) lengths.push_back(l.size());
  std::sort(lengths.begin(), lengths.end());
  EXPECT_EQ(lengths, (std::vector<std::size_t>{42, 42, 54, 74}));
  for (const char* name : {"boundary_eye_left_subject",
                           "boundary_eye_right_subject", "boundary_mouth_slit",
                           "boundary_neck_cut"}) {
    const auto& expected = facts.List(name);
    bool found = false;
    for (const auto& l : loops) {
      std::vector<int> ids;
      for (VertexId v : l) ids.push_back(v.value());
      found = found || SameCycle(ids, expected);
    }
    EXPECT_TRUE(found) << name;
  }
}

TEST(IctTopology, NeutralIsACleanOutwardManifold) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh mesh = ReadObj(test::SharedData("faces/ict_facekit/neutral.obj"));
  const ValidationReport r = ValidateMesh(mesh.topology, mesh.positions);
  EXPECT_TRUE(r.IsValid()) << r.Summary();
  EXPECT_EQ(r.num_components, 1);
  EXPECT_TRUE(r.duplicate_vertex_groups.empty());  // open slit, no contact line
  EXPECT_TRUE(r.short_edge_faces.empty());
  EXPECT_FALSE(r.SeemsInward());
}

TEST(SharedTopology, OpenMouthMakeHumanHasItsLipBoundary) {
  EXCLONE_REQUIRE_SHARED_DATA();
  // The open-mouth MakeHuman head has a 38-vertex lip boundary (README).
  const Mesh open =
      ReadObj(test::SharedData("faces/makehuman_hm08/head_open_mouth.obj"));
  bool has_38 = false;
  for (const auto& l : open.topology.BoundaryLoops()) has_38 |= l.size() == 38;
  EXPECT_TRUE(has_38);
}

}  // namespace
}  // namespace exclone
