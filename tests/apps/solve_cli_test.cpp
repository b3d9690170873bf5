// exclone solve --blendshapes: a take recorded by `exclone synth recording`
// from a known weight sequence of the built-in head's expressions, solved
// with the same head's expression OBJs (`exclone synth head`) as the
// blendshape layer: weights.csv must give back the recorded weights
// (take_truth/weights.csv), and without the flag nothing changes.
#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "exclone/capture/recording_io.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/marker_map.h"
#include "run_command.h"
#include "test_support.h"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::cli {
namespace {

// CSV with a header row: column name → values (rows in order).
std::map<std::string, std::vector<double>> ReadCsv(
    const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string n; std::getline(header, n, ',');) names.push_back(n);
  std::map<std::string, std::vector<double>> out;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string v;
    for (std::size_t i = 0; i < names.size() && std::getline(row, v, ',');
         ++i) {
      out[names[i]].push_back(std::stod(v));
    }
  }
  return out;
}

TEST(SolveCommand, BlendshapesWriteWeightsThatMatchTheRecordedOnes) {
  const auto dir = test::CreateTestDir();
  {
    std::ofstream f(dir / "perf.json");
    f << R"({"frame_rate": 30, "duration": 1,
             "keys": [{"time": 0},
                      {"time": 0.5, "weights": {"smile_left": 0.7, "brow_raise": 0.4}},
                      {"time": 1, "weights": {"jaw_open": 0.8, "pucker": 0.3}}],
             "head_motion": [{"time": 1, "rotation_deg": [0, 10, 0]}]})";
  }
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(RunCommand("synth head", {"--resolution", "48", "--out",
                                      (dir / "head").string()}),
            0);
  ASSERT_EQ(
      RunCommand("synth recording", {"--resolution", "48", "--performance",
                                     (dir / "perf.json").string(), "--out",
                                     (dir / "take.c3d").string()}),
      0);
  const auto truth = dir / "take_truth";
  const std::vector<std::string> common = {
      "--recording", (dir / "take.c3d").string(),
      "--source",    (truth / "head.obj").string(),
      "--map",       (truth / "marker_map.json").string()};
  auto with = common;
  with.insert(with.end(), {"--blendshapes", (dir / "head/expressions").string(),
                           "--out", (dir / "layer").string()});
  auto without = common;
  without.push_back("--out");
  without.push_back((dir / "plain").string());
  ::testing::internal::CaptureStderr();
  const int rc_with = RunCommand("solve", with);
  const int rc_without = RunCommand("solve", without);
  ::testing::internal::GetCapturedStderr();
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc_with, 0) << out;
  ASSERT_EQ(rc_without, 0) << out;
  EXPECT_NE(out.find("12 blendshapes"), std::string::npos) << out;

  const auto got = ReadCsv(dir / "layer/weights.csv");
  const auto want = ReadCsv(truth / "weights.csv");
  ASSERT_EQ(got.size(), 13u);  // frame + 12 shapes
  ASSERT_EQ(got.at("frame").size(), 31u);
  // The default prior (α = 0.01 mm²) biases the basis' weakest direction
  // (0.41 mm per unit weight at the sites, surprise against brow_raise +
  // ½ jaw_open) by up to ~6 % of it; 0.03 allows that and fails any wrong
  // fit (the take's weights reach 0.8).
  constexpr double kTolerance = 0.03;
  for (const auto& [name, values] : got) {
    if (name == "frame") continue;
    ASSERT_TRUE(want.count(name)) << name;
    for (std::size_t f = 0; f < values.size(); ++f) {
      EXPECT_NEAR(values[f], want.at(name)[f], kTolerance)
          << name << " frame " << f;
    }
  }
  std::ifstream sf(dir / "layer/summary.json");
  const nlohmann::json summary = nlohmann::json::parse(sf);
  ASSERT_TRUE(summary.contains("blendshapes"));
  EXPECT_EQ(summary["blendshapes"]["shapes"].size(), 12u);
  EXPECT_LT(summary["blendshapes"]["basis_rms_residual_mm"].get<double>(), 0.1);
  EXPECT_NEAR(summary["blendshapes"]["weight_max"][4].get<double>(), 0.8,
              kTolerance);  // jaw_open (folder order: sorted names)
  // Off by default: no weights, the summary as before.
  EXPECT_FALSE(std::filesystem::exists(dir / "plain/weights.csv"));
  std::ifstream pf(dir / "plain/summary.json");
  EXPECT_FALSE(nlohmann::json::parse(pf).contains("blendshapes"));
}

TEST(SolveCommand, BlendshapesOfAnotherMeshAreRejected) {
  const auto dir = test::CreateTestDir();
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(RunCommand("synth head", {"--resolution", "40", "--out",
                                      (dir / "small").string()}),
            0);
  ASSERT_EQ(RunCommand("synth recording", {"--resolution", "48", "--out",
                                           (dir / "take.c3d").string()}),
            0);
  ::testing::internal::GetCapturedStdout();
  ::testing::internal::CaptureStderr();
  // main() turns the error into an exit code; the command itself throws,
  // naming the OBJ whose vertex count differs.
  try {
    RunCommand("solve", {"--recording", (dir / "take.c3d").string(), "--source",
                         (dir / "take_truth/head.obj").string(), "--map",
                         (dir / "take_truth/marker_map.json").string(),
                         "--blendshapes", (dir / "small/expressions").string(),
                         "--out", (dir / "out").string()});
    ADD_FAILURE() << "blendshapes of another mesh were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(".obj"), std::string::npos)
        << e.what();
  }
  ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(std::filesystem::exists(dir / "out/summary.json"));
}

// Correlation of the face markers' bound height on a +Y-up mesh with their
// height in a Z-up capture at the map's neutral frame: ≈ 1 upright, < 0
// upside down.
double HeightCorrelation(const MarkerSequence& take, const solve::MarkerMap& map,
                         const Mesh& mesh) {
  const int nf = map.neutral_frame.value_or(0);
  std::vector<double> z, y;
  for (const solve::MarkerMapEntry& e : map.markers) {
    if (!solve::DrivesFace(e.role)) continue;
    const auto id = take.FindMarker(e.label);
    if (!id.has_value() || !take.IsValid(nf, *id)) continue;
    z.push_back(take.Position(nf, *id).z());
    y.push_back(e.binding.Position(mesh.topology, mesh.positions).y());
  }
  if (z.size() < 20u) {
    ADD_FAILURE() << "only " << z.size() << " face markers at the neutral frame";
    return 0;
  }
  const auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  const double mz = mean(z), my = mean(y);
  double szy = 0, szz = 0, syy = 0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    szy += (z[k] - mz) * (y[k] - my);
    szz += (z[k] - mz) * (z[k] - mz);
    syy += (y[k] - my) * (y[k] - my);
  }
  return szy / std::sqrt(szz * syy);
}

// Facial-Sing (a real take, Z up, the head band highest and the chin
// markers lowest) bound onto the whole ICT mesh (+Y up, no vertex range):
// the face comes out upright, and the same take turned by an oblique
// rotation and written in metres (a CSV says no unit) binds to the same
// surface points. Before the binding's wider start search, the take in its
// own frame landed upside down (brow markers on the chin) while the turned
// one did not.
TEST(BindCli, FacialSingBindsUprightWhateverTheCaptureFrame) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const auto c3d = test::SharedData("mocap/c3d/c3dorg_sample29/Facial-Sing.c3d");
  const auto ict = test::SharedData("faces/ict_facekit/neutral.obj");
  if (!std::filesystem::exists(c3d) || !std::filesystem::exists(ict)) {
    GTEST_SKIP() << "Facial-Sing.c3d or ICT neutral.obj not in the shared data";
  }
  const auto dir = test::CreateTestDir();
  const MarkerSequence take = capture::ReadRecording(c3d).sequence;
  MarkerSequence turned = take;
  const Mat3 R =
      Eigen::AngleAxisd(1.1, Vec3(1, -2, 3).normalized()).toRotationMatrix();
  for (int f = 0; f < turned.num_frames(); ++f) {
    for (int i = 0; i < turned.num_markers(); ++i) {
      auto p = turned.positions.block<1, 3>(f, 3 * i);
      p = ((R * p.transpose() + Vec3(500, 200, -300)) / 1000.0).transpose();
    }
  }
  capture::WriteRecording(dir / "turned_metres.csv", turned);
  ASSERT_EQ(RunCommand("bind", {"--recording", c3d.string(), "--source", ict.string(),
                                "--out", (dir / "a.json").string()}), 0);
  ASSERT_EQ(RunCommand("bind", {"--recording", (dir / "turned_metres.csv").string(),
                                "--source", ict.string(), "--out",
                                (dir / "b.json").string()}), 0);
  const Mesh mesh = ReadMesh(ict);
  const solve::MarkerMap a = solve::ReadMarkerMap(dir / "a.json");
  const solve::MarkerMap b = solve::ReadMarkerMap(dir / "b.json");
  EXPECT_EQ(a.capture_mm_per_unit, 1.0);
  EXPECT_EQ(b.capture_mm_per_unit, 1000.0);
  // Upright: the bound points' height on the mesh (y) follows the markers'
  // height in the capture (z) at the neutral frame.
  EXPECT_GT(HeightCorrelation(take, a, mesh), 0.95);
  double worst = 0;
  for (const solve::MarkerMapEntry& e : a.markers) {
    if (!solve::DrivesFace(e.role)) continue;
    const int jb = b.Find(e.label);
    ASSERT_GE(jb, 0) << e.label;
    const Vec3 pa = e.binding.Position(mesh.topology, mesh.positions);
    const Vec3 pb = b.markers[jb].binding.Position(mesh.topology, mesh.positions);
    worst = std::max(worst, (pa - pb).norm());
  }
  // The same surface points, to 0.1 mm (mesh in cm).
  EXPECT_LT(worst, 0.01);
}

// Demosthenes, a bearded bust (the head is the top third of the mesh):
// bound on the whole mesh the take landed upside down on the lower face and
// neck (height correlation -0.75, mean distance 5.13 mm); `exclone bind`
// now also binds within the face region the landmark search finds and keeps
// the closer fit, which is upright (4.68 mm). With --whole-mesh (the old
// behaviour) this test's correlation check fails.
TEST(BindCli, FacialSingBindsUprightOnTheFaceOfABust) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const auto c3d = test::SharedData("mocap/c3d/c3dorg_sample29/Facial-Sing.c3d");
  const auto bust = test::SharedData("faces/demosthenes/demosthenes-low-res.obj");
  if (!std::filesystem::exists(c3d) || !std::filesystem::exists(bust)) {
    GTEST_SKIP() << "Facial-Sing.c3d or the Demosthenes bust not in the shared data";
  }
  const auto dir = test::CreateTestDir();
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(RunCommand("bind", {"--recording", c3d.string(), "--source", bust.string(),
                                "--out", (dir / "map.json").string()}), 0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("kept the region's"), std::string::npos) << out;
  const Mesh mesh = ReadMesh(bust);
  const solve::MarkerMap map = solve::ReadMarkerMap(dir / "map.json");
  EXPECT_GT(HeightCorrelation(capture::ReadRecording(c3d).sequence, map, mesh), 0.95);
}

}  // namespace
}  // namespace exclone::cli
