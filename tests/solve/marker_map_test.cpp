#include "exclone/solve/marker_map.h"

#include <fstream>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::solve {
namespace {

MarkerMap SampleMap(const Mesh& mesh) {
  MarkerMap map;
  map.mesh = MeshSignature::Of(mesh.topology, mesh.positions);
  Sim3 s;
  s.scale = 0.1;
  s.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3::UnitY()));
  s.translation = Vec3(1, 2, 3);
  map.source_from_capture = s;
  map.neutral_frame = 7;
  MarkerMapEntry a{"root-1", MarkerRole::kRigid, MarkerBinding::AtVertex(VertexId(3)), 1.0};
  SurfacePoint p{TriangleId(5), Vec3(0.2, 0.3, 0.5)};
  MarkerMapEntry b{"lip up", MarkerRole::kUpperLip, MarkerBinding::AtSurface(p), 2.5};
  MarkerMapEntry c{"spare", MarkerRole::kIgnore, {}, 1.0};
  map.markers = {a, b, c};
  return map;
}

TEST(MarkerMap, RoundTripsThroughJson) {
  const Mesh mesh = test::MakeGrid(4, 4);
  const MarkerMap map = SampleMap(mesh);
  const auto dir = test::CreateTestDir();
  WriteMarkerMap(dir / "map.json", map);
  const MarkerMap back = ReadMarkerMap(dir / "map.json");
  ASSERT_EQ(back.markers.size(), 3u);
  EXPECT_EQ(back.markers[0].binding.kind, MarkerBinding::Kind::kVertex);
  EXPECT_EQ(back.markers[0].binding.vertex.value(), 3);
  EXPECT_EQ(back.markers[1].role, MarkerRole::kUpperLip);
  EXPECT_EQ(back.markers[1].binding.surface.triangle.value(), 5);
  EXPECT_TRUE(test::MatrixNear(back.markers[1].binding.surface.barycentric,
                               Vec3(0.2, 0.3, 0.5), 1e-15));
  EXPECT_DOUBLE_EQ(back.markers[1].weight, 2.5);
  EXPECT_EQ(back.markers[2].role, MarkerRole::kIgnore);
  ASSERT_TRUE(back.source_from_capture);
  EXPECT_NEAR(back.source_from_capture->rotation.angularDistance(
                  map.source_from_capture->rotation), 0, 1e-12);
  EXPECT_EQ(*back.neutral_frame, 7);
  EXPECT_NO_THROW(back.CheckAgainstMesh(mesh.topology, mesh.positions));
}

void ExpectIoError(const std::string& text, const std::string& must_contain) {
  try {
    ParseMarkerMap(text, "bad.json");
    ADD_FAILURE() << "no error for " << text;
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.json"), std::string::npos) << what;
    EXPECT_NE(what.find(must_contain), std::string::npos) << what;
  }
}

TEST(MarkerMap, ErrorsNameTheFileAndTheMarker) {
  ExpectIoError("{\"markers\": [", "invalid JSON");
  ExpectIoError("{}", "markers");
  ExpectIoError(R"({"markers": [{"label": "m1", "role": "nose", "vertex": 1}]})",
                "marker 'm1': unknown role 'nose'");
  ExpectIoError(R"({"markers": [{"label": "m2", "role": "face"}]})",
                "marker 'm2'");
  ExpectIoError(R"({"markers": [{"label": "m3", "triangle": 2,
                  "barycentric": [0.5, 0.5, 0.5]}]})", "marker 'm3'");
  ExpectIoError(R"({"markers": [{"label": "m4", "vertex": 1},
                               {"label": "m4", "vertex": 2}]})",
                "marker 'm4': duplicate");
  ExpectIoError(R"({"markers": [{"label": "m5", "vertex": 1, "weight": -1}]})",
                "marker 'm5'");
  EXPECT_THROW(ReadMarkerMap("/nonexistent/map.json"), IoError);
}

TEST(MarkerMap, RefusesAMapBoundToAnotherMesh) {
  const Mesh mesh = test::MakeGrid(4, 4);
  const MarkerMap map = SampleMap(mesh);
  const Mesh other = test::MakeGrid(5, 5);
  EXPECT_THROW(map.CheckAgainstMesh(other.topology, other.positions),
               InvalidInputError);
  // Same counts, different geometry.
  Mesh moved = mesh;
  moved.positions *= 3.0;
  EXPECT_THROW(map.CheckAgainstMesh(moved.topology, moved.positions),
               InvalidInputError);
  // No signature, but an index out of range names the marker.
  MarkerMap loose = map;
  loose.mesh = MeshSignature();
  loose.markers[0].binding.vertex = VertexId(1000);
  try {
    loose.CheckAgainstMesh(mesh.topology, mesh.positions, "m.json");
    ADD_FAILURE();
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.json: marker 'root-1'"),
              std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace exclone::solve
