#include "exclone/clone/landmarks.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

TEST(Landmarks, ReadsTheThreeForms) {
  const Mesh cube = test::MakeCube();
  const std::string text = R"({"version": 1, "landmarks": [
      {"name": "corner", "vertex": 6, "note": "extra keys are fine"},
      {"name": "above_top", "position": [0.25, 1.7, 0.5]},
      {"name": "tri", "face": 3, "barycentric": [0.2, 0.3, 0.5]}]})";
  const LandmarkSet set = ParseLandmarks(text, "t.json", cube);
  ASSERT_EQ(set.size(), 3);
  EXPECT_EQ(set.landmarks[0].vertex, 6);
  EXPECT_TRUE(test::MatrixNear(set.landmarks[0].position,
                               cube.positions.row(6).transpose(), 0));
  // A position above the top face snaps straight down onto it (y = 1).
  EXPECT_TRUE(test::MatrixNear(set.landmarks[1].position,
                               Vec3(0.25, 1.0, 0.5), 1e-12));
  // face + barycentric is a point of triangle 3 of the triangulation.
  const Triangles& t = cube.topology.triangles();
  const Vec3 expected = 0.2 * cube.positions.row(t(3, 0)).transpose() +
                        0.3 * cube.positions.row(t(3, 1)).transpose() +
                        0.5 * cube.positions.row(t(3, 2)).transpose();
  EXPECT_TRUE(test::MatrixNear(set.landmarks[2].position, expected, 1e-12));
  EXPECT_EQ(set.Find("tri"), 2);
  EXPECT_EQ(set.Find("nope"), -1);
}

TEST(Landmarks, TheMostExactFormWins) {
  const Mesh cube = test::MakeCube();
  const LandmarkSet set = ParseLandmarks(
      R"({"landmarks": [{"name": "a", "vertex": 2, "position": [9, 9, 9]}]})",
      "t.json", cube);
  EXPECT_EQ(set.landmarks[0].vertex, 2);
  EXPECT_TRUE(test::MatrixNear(set.landmarks[0].position,
                               cube.positions.row(2).transpose(), 0));
}

TEST(Landmarks, WriteReadRoundTrip) {
  const Mesh cube = test::MakeCube();
  const LandmarkSet set = ParseLandmarks(
      R"({"landmarks": [{"name": "a", "vertex": 1},
          {"name": "b", "position": [0.5, 0.5, 3.0]}]})",
      "t.json", cube);
  const auto path = test::CreateTestDir() / "lm.json";
  WriteLandmarks(path, set);
  const LandmarkSet back = ReadLandmarks(path, cube);
  ASSERT_EQ(back.size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(back.landmarks[i].name, set.landmarks[i].name);
    EXPECT_TRUE(test::MatrixNear(back.landmarks[i].position,
                                 set.landmarks[i].position, 1e-12));
  }
}

// The written entries carry the issue's form: "vertex" (or "face" +
// "barycentric") and "position"; a reader that keeps only the positions
// (another tool) lands on the same points.
TEST(Landmarks, WrittenEntriesHaveVertexAndPosition) {
  const Mesh cube = test::MakeCube();
  const LandmarkSet set = ParseLandmarks(
      R"({"landmarks": [{"name": "a", "vertex": 1},
          {"name": "b", "face": 3, "barycentric": [0.2, 0.3, 0.5]}]})",
      "t.json", cube);
  const auto path = test::CreateTestDir() / "lm.json";
  WriteLandmarks(path, set);
  const nlohmann::json doc = nlohmann::json::parse(ReadFileToString(path));
  ASSERT_EQ(doc["landmarks"].size(), 2u);
  EXPECT_EQ(doc["landmarks"][0]["vertex"], 1);
  EXPECT_EQ(doc["landmarks"][1]["face"], 3);
  nlohmann::json positions_only;
  positions_only["landmarks"] = nlohmann::json::array();
  for (const auto& e : doc["landmarks"]) {
    ASSERT_TRUE(e.contains("position")) << e.dump();
    EXPECT_FALSE(e.contains("position_hint"));
    positions_only["landmarks"].push_back(
        {{"name", e["name"]}, {"position", e["position"]}});
  }
  const LandmarkSet back =
      ParseLandmarks(positions_only.dump(), "positions.json", cube);
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(test::MatrixNear(back.landmarks[i].position,
                                 set.landmarks[i].position, 1e-12));
  }
}

void ExpectThrowContaining(const std::function<void()>& f,
                           const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one mentioning '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << e.what();
  }
}

TEST(Landmarks, BadFilesGiveClearErrors) {
  const Mesh cube = test::MakeCube();
  auto parse = [&](const std::string& text) {
    return [&cube, text] { ParseLandmarks(text, "bad.json", cube); };
  };
  ExpectThrowContaining(parse("{\"landmarks\": [ {\"name\": }"), "bad.json: invalid JSON");
  ExpectThrowContaining(parse(R"({"points": []})"), "\"landmarks\" array");
  ExpectThrowContaining(parse(R"({"landmarks": [{"vertex": 1}]})"), "landmark #0");
  ExpectThrowContaining(parse(R"({"landmarks": [{"name": "a", "vertex": 99}]})"),
                        "vertex 99 is outside");
  ExpectThrowContaining(parse(R"({"landmarks": [{"name": "a", "face": 40, "barycentric": [1,0,0]}]})"),
                        "face 40");
  ExpectThrowContaining(parse(R"({"landmarks": [{"name": "a", "vertex": 1}, {"name": "a", "vertex": 2}]})"),
                        "\"a\"): the name is used twice");
  ExpectThrowContaining(parse(R"({"landmarks": [{"name": "a", "note": 1}]})"),
                        "give one of");
  ExpectThrowContaining(parse(R"({"landmarks": [{"name": "a", "position": [0, 1]}]})"),
                        "array of 3 numbers");
}

TEST(Landmarks, MatchReportsMismatchedNames) {
  const Mesh cube = test::MakeCube();
  const LandmarkSet a = ParseLandmarks(
      R"({"landmarks": [{"name": "nose", "vertex": 1}, {"name": "chin", "vertex": 2}, {"name": "ear", "vertex": 3}]})",
      "a", cube);
  const LandmarkSet b = ParseLandmarks(
      R"({"landmarks": [{"name": "ear", "vertex": 5}, {"name": "nose", "vertex": 4}, {"name": "brow", "vertex": 0}]})",
      "b", cube);
  ExpectThrowContaining([&] { MatchLandmarks(a, b); },
                        "only in source: chin; only in target: brow");
  const LandmarkSet c = ParseLandmarks(
      R"({"landmarks": [{"name": "chin", "vertex": 7}, {"name": "ear", "vertex": 5}, {"name": "nose", "vertex": 4}]})",
      "c", cube);
  const LandmarkPairs pairs = MatchLandmarks(a, c);
  ASSERT_EQ(pairs.names.size(), 3u);
  EXPECT_EQ(pairs.names[1], "chin");  // source order
  EXPECT_TRUE(test::MatrixNear(pairs.target.row(1), cube.positions.row(7), 0));
  EXPECT_TRUE(test::MatrixNear(pairs.target.row(0), cube.positions.row(4), 0));
}

}  // namespace
}  // namespace exclone::clone
