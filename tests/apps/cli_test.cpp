// The exclone command table: every subcommand answers --help, and commands
// run through the same entry point as the binary.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "command_registry.h"
#include "run_command.h"
#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::cli {
namespace {

// The built-in head written twice by `exclone synth head`: regular in a,
// jittered tessellation in b (each with head.obj, landmarks.json and
// expressions/).
struct TessellationPair {
  std::string a, b;
};
TessellationPair SynthTessellationPair(const std::filesystem::path& dir) {
  TessellationPair p{(dir / "a").string(), (dir / "b").string()};
  EXPECT_EQ(RunCommand("synth head", {"--out", p.a}), 0);
  EXPECT_EQ(RunCommand("synth head", {"--tessellation", "jittered", "--out", p.b}), 0);
  return p;
}

// `exclone clone` arguments: a's expressions cloned onto b into out.
std::vector<std::string> CloneArgs(const TessellationPair& p, const std::string& out) {
  return {"--source", p.a + "/head.obj", "--source-landmarks", p.a + "/landmarks.json",
          "--target", p.b + "/head.obj", "--target-landmarks", p.b + "/landmarks.json",
          "--blendshapes", p.a + "/expressions", "--out", out};
}

// `exclone clone` (CloneArgs plus extra) into out; its summary.json.
nlohmann::json CloneSummary(const TessellationPair& p, const std::string& out,
                            const std::vector<std::string>& extra) {
  std::vector<std::string> args = CloneArgs(p, out);
  args.insert(args.end(), extra.begin(), extra.end());
  EXPECT_EQ(RunCommand("clone", args), 0);
  std::ifstream in(out + "/summary.json");
  return nlohmann::json::parse(in);
}

// `exclone evaluate --json` of out against b's expressions.
nlohmann::json EvaluateAgainstB(const TessellationPair& p, const std::string& out) {
  ::testing::internal::CaptureStdout();
  const int rc = RunCommand("evaluate", {"--result", out, "--reference", p.b + "/expressions",
                                         "--mesh", p.b + "/head.obj", "--json"});
  const std::string text = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(rc, 0);
  return nlohmann::json::parse(text);
}



TEST(Cli, EveryCommandAnswersHelp) {
  ASSERT_FALSE(Commands().empty());
  for (const Command& c : Commands()) {
    ::testing::internal::CaptureStdout();
    const int rc = RunCommand(c.name, {"--help"});
    const std::string out = ::testing::internal::GetCapturedStdout();
    EXPECT_EQ(rc, 0) << c.name;
    EXPECT_NE(out.find("Usage"), std::string::npos) << c.name << ": " << out;
    EXPECT_FALSE(c.description.empty()) << c.name;
  }
}

TEST(Cli, InfoReportsACubeInJson) {
  const auto dir = test::CreateTestDir();
  WriteObj(dir / "cube.obj", test::MakeCube());
  ::testing::internal::CaptureStdout();
  const int rc = RunCommand("info", {(dir / "cube.obj").string(), "--json"});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0);
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["vertices"], 8);
  EXPECT_EQ(j["polygons"], 6);
  EXPECT_EQ(j["edges"], 12);
  EXPECT_EQ(j["components"], 1);
  EXPECT_TRUE(j["boundary_loops"].empty());
  EXPECT_TRUE(j["validation"]["valid"]);
  EXPECT_DOUBLE_EQ(j["bounding_box"]["size"][1].get<double>(), 1.0);
}

TEST(Cli, InfoNamesTheFileOfABrokenMesh) {
  const auto dir = test::CreateTestDir();
  {
    std::ofstream f(dir / "bad.obj");
    f << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n";
  }
  try {
    RunCommand("info", {(dir / "bad.obj").string()});
    FAIL() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("bad.obj"), std::string::npos)
        << e.what();
  }
}

// `exclone clone --interpolation gradient` end to end: built-in head,
// regular → jittered tessellation, scored by `exclone evaluate` against the
// analytic expressions evaluated on the jittered head (independent of the
// operator). The gradient-corrected motion must beat the linear one there
// (clone/README.md, exact landmarks: 1.6 % against 3.3 % mean eq. 20), and
// it is the default: `exclone clone` without --interpolation scores the
// same as with --interpolation gradient.
TEST(Cli, CloneGradientInterpolationBeatsLinearAcrossTessellations) {
  const auto dir = test::CreateTestDir();
  const TessellationPair heads = SynthTessellationPair(dir);
  auto mean_eq20 = [&](const std::string& interpolation) {
    const std::string out =
        (dir / ("out_" + (interpolation.empty() ? "default" : interpolation))).string();
    std::vector<std::string> args = CloneArgs(heads, out);
    if (!interpolation.empty()) {
      args.push_back("--interpolation");
      args.push_back(interpolation);
    }
    EXPECT_EQ(RunCommand("clone", args), 0);
    return EvaluateAgainstB(heads, out);
  };
  const nlohmann::json linear = mean_eq20("linear");
  const nlohmann::json gradient = mean_eq20("gradient");
  const nlohmann::json by_default = mean_eq20("");
  ASSERT_TRUE(linear.contains("mean_eq20_percent") && gradient.contains("mean_eq20_percent"));
  const double el = linear["mean_eq20_percent"], eg = gradient["mean_eq20_percent"];
  EXPECT_EQ(by_default["mean_eq20_percent"].get<double>(), eg);
  // Measured 2026-12-13 with the nearest-vertex landmarks `synth head`
  // writes: linear 8.39 %, gradient 7.55 %; with the annealed ICP (session
  // 4, ending at 10 × GCV): linear 4.90 %, gradient 3.68 % (brow_furrow
  // 7.18 → 3.60 %). The brow bumps, narrower than a few source triangles,
  // are where linear interpolation loses most.
  EXPECT_LT(eg, el);
  const auto& brow_l = linear["expressions"][0];
  const auto& brow_g = gradient["expressions"][0];
  ASSERT_EQ(brow_l["name"], "brow_furrow");
  ASSERT_EQ(brow_g["name"], "brow_furrow");
  EXPECT_LT(brow_g["eq20_percent"].get<double>(),
            0.75 * brow_l["eq20_percent"].get<double>());
}

// --dense-refinement pulls the morphed source onto the target before the
// binding: summary.json reports it, the gap to the target shrinks and, across
// the built-in head's tessellations with the nearest-vertex landmarks,
// eq. 20 improves (measured by clone_accuracy, session 6: 3.68 → 3.54 %).
TEST(Cli, CloneDenseRefinementClosesTheGapAndHelpsAcrossTessellations) {
  const auto dir = test::CreateTestDir();
  const TessellationPair heads = SynthTessellationPair(dir);
  auto run = [&](const std::string& iterations) {
    const std::string out = (dir / ("out_" + iterations)).string();
    const nlohmann::json summary = CloneSummary(heads, out, {"--dense-refinement", iterations});
    return std::make_pair(summary, EvaluateAgainstB(heads, out));
  };
  const auto [off_summary, off] = run("0");
  const auto [on_summary, on] = run("10");
  EXPECT_EQ(off_summary["dense_refinement"]["iterations"], 0);
  ASSERT_EQ(on_summary["dense_refinement"]["iterations"], 10);
  const double before = on_summary["dense_refinement"]["mean_distance_before"];
  const double after = on_summary["dense_refinement"]["mean_distance_after"];
  EXPECT_GT(before, 0);
  EXPECT_LT(after, 0.5 * before);
  EXPECT_LT(on["mean_eq20_percent"].get<double>(), off["mean_eq20_percent"].get<double>());
}

// --icp-lambda sets the one ridge λ of the closest-point refits: the last
// refit's λ (summary icp.lambda) is it × the annealing's end factor (10) ×
// the source's unit², the same for x, y and z; the landmark morph's GCV λ
// (rbf.lambda) does not change. --icp-lambda 0 re-estimates λ by GCV at
// every refit, a λ per coordinate.
TEST(Cli, CloneIcpLambdaReachesTheRefits) {
  const auto dir = test::CreateTestDir();
  const TessellationPair heads = SynthTessellationPair(dir);
  auto run = [&](const std::string& lambda) {
    return CloneSummary(heads, (dir / ("out_" + lambda)).string(), {"--icp-lambda", lambda});
  };
  const nlohmann::json fixed = run("0.05"), gcv = run("0");
  const double unit = fixed["units"]["source_per_cm"];
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(fixed["icp"]["lambda"][c].get<double>(), 0.05 * 10 * unit * unit, 1e-12);
    EXPECT_EQ(fixed["rbf"]["lambda"][c], gcv["rbf"]["lambda"][c]);
  }
  EXPECT_NE(gcv["icp"]["lambda"][0], gcv["icp"]["lambda"][1]);
}

// summary.json names the landmarks' affine map the correspondence undid
// (correspondence_frame): for a target stretched and moved by A, t it is
// A times the plain target's map (and t added); with
// --correspond-in-target-frame it is null.
TEST(Cli, CloneReportsTheCorrespondenceFrame) {
  const auto dir = test::CreateTestDir();
  const TessellationPair heads = SynthTessellationPair(dir);
  const Mat3 A = Eigen::AngleAxisd(0.3, Vec3::UnitY()).toRotationMatrix() *
                 Vec3(1.5, 0.8, 1.1).asDiagonal();
  const Vec3 t(4, -3, 2);
  Mesh moved = ReadMesh(heads.b + "/head.obj");
  moved.positions = (moved.positions * A.transpose()).rowwise() + t.transpose();
  const TessellationPair stretched{heads.a, (dir / "stretched").string()};
  std::filesystem::create_directories(stretched.b);
  WriteMesh(stretched.b + "/head.obj", moved);
  // The landmarks as positions, moved with the mesh.
  std::ifstream in(heads.b + "/landmarks.json");
  nlohmann::json lm = nlohmann::json::parse(in);
  nlohmann::json out = {{"landmarks", nlohmann::json::array()}};
  for (const auto& l : lm["landmarks"]) {
    const Vec3 p(l["position"][0].get<double>(), l["position"][1].get<double>(),
                 l["position"][2].get<double>());
    const Vec3 q = A * p + t;
    out["landmarks"].push_back({{"name", l["name"]}, {"position", {q.x(), q.y(), q.z()}}});
  }
  std::ofstream(stretched.b + "/landmarks.json") << out.dump();
  auto frame = [](const nlohmann::json& j) {
    Mat3 L;
    for (int k = 0; k < 9; ++k) L(k / 3, k % 3) = j["correspondence_frame"]["linear"][k];
    Vec3 v;
    for (int k = 0; k < 3; ++k) v(k) = j["correspondence_frame"]["translation"][k];
    return std::make_pair(L, v);
  };
  const nlohmann::json plain = CloneSummary(heads, (dir / "plain").string(), {});
  const nlohmann::json moved_summary = CloneSummary(stretched, (dir / "moved").string(), {});
  EXPECT_EQ(plain["correspondence_frame"]["used"], true);
  EXPECT_EQ(moved_summary["correspondence_frame"]["used"], true);
  EXPECT_LT(plain["correspondence_frame"]["leave_one_out_change"].get<double>(), 0.5);
  const auto [L0, t0] = frame(plain);
  const auto [L1, t1] = frame(moved_summary);
  // The two regular/jittered heads are the same surface: nearly the identity.
  EXPECT_TRUE(test::MatrixNear(L0, Mat3::Identity(), 0.05)) << L0;
  // Landmarks snapped to the moved surface: the same points, moved.
  EXPECT_TRUE(test::MatrixNear(L1, A * L0, 1e-6)) << L1 << "\nvs\n" << A * L0;
  EXPECT_TRUE(test::MatrixNear(t1, A * t0 + t, 1e-5)) << t1.transpose();
  const nlohmann::json own =
      CloneSummary(stretched, (dir / "own").string(), {"--correspond-in-target-frame"});
  EXPECT_TRUE(own["correspondence_frame"].is_null());
}

// A target exported Z up (Blender's convention: +Z up, the face toward −Y)
// and named so with --target-up z --target-forward -y clones exactly as the
// same head in the +Y-up convention, turned: the landmark search runs on a
// turned copy and the lips use the target's up. Without the axes the mesh
// is refused with a message naming those flags. `exclone orient` snaps the
// detection (23° off by the principal axes) to the exact axes.
// A target with a separate part: --part K=RULE sets its rule, summary.json
// lists it, and a still part is written at its neutral in every output.
TEST(Cli, ClonePartRulesReachTheOutputs) {
  const auto dir = test::CreateTestDir();
  const std::string a = (dir / "a").string(), b = (dir / "b").string();
  ASSERT_EQ(RunCommand("synth head", {"--out", a}), 0);
  ASSERT_EQ(RunCommand("synth head", {"--style", "wide-mouth", "--out", b}), 0);
  const Mesh head = ReadMesh(b + "/head.obj");
  const int n = head.num_vertices();
  // An octahedral "eyeball" inside the head, 6 vertices appended.
  const Vec3 c = head.positions.colwise().mean().transpose() + Vec3(3, 2, 4);
  const Mesh target = test::WithOctahedra(head, {{c, 1.0, Mat3::Identity()}});
  const Vertices& p = target.positions;
  const std::string with_eye = (dir / "with_eye.obj").string();
  WriteMesh(with_eye, target);
  auto args = [&](std::vector<std::string> more) {
    std::vector<std::string> v = {"--source", a + "/head.obj", "--source-landmarks",
                                  a + "/landmarks.json", "--target", with_eye,
                                  "--target-landmarks", b + "/landmarks.json",
                                  "--blendshapes", a + "/expressions"};
    v.insert(v.end(), more.begin(), more.end());
    return v;
  };
  const std::string out = (dir / "still").string();
  const std::string op = (dir / "op.bin").string();
  ASSERT_EQ(RunCommand("clone", args({"--part", "1=still", "--out", out, "--save-operator", op})),
            0);
  std::ifstream in(out + "/summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in);
  ASSERT_EQ(summary["target_parts"].size(), 1u);
  EXPECT_EQ(summary["target_parts"][0]["part"], 1);
  EXPECT_EQ(summary["target_parts"][0]["vertices"], 6);
  EXPECT_EQ(summary["target_parts"][0]["motion"], "still");
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(a + "/expressions")) {
    const Mesh m = ReadMesh(out + "/" + entry.path().filename().string());
    ASSERT_EQ(m.num_vertices(), n + 6);
    // OBJ text keeps ~9 digits.
    EXPECT_LT((m.positions.bottomRows(6) - p.bottomRows(6)).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_GT((m.positions.topRows(n) - p.topRows(n)).cwiseAbs().maxCoeff(), 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // A saved operator keeps the rule; --part re-rules it without a rebuild.
  Animation take;
  const Mesh source = ReadMesh(a + "/head.obj");
  take.Resize(2, source.num_vertices());
  take.SetFrame(0, source.positions);
  // jaw_open, and the whole head 0.5 cm up, so that every part moves.
  take.SetFrame(1, ReadMesh(a + "/expressions/jaw_open.obj").positions.rowwise() +
                       Eigen::RowVector3d(0, 0.5, 0));
  const std::string pc2 = (dir / "take.pc2").string();
  WritePc2(pc2, take);
  const std::string saved = (dir / "saved").string(), rigid = (dir / "rigid").string();
  ASSERT_EQ(RunCommand("clone", {"--operator", op, "--animation", pc2, "--out", saved}), 0);
  ASSERT_EQ(RunCommand("clone", {"--operator", op, "--animation", pc2, "--out", rigid,
                                 "--part", "1=rigid"}), 0);
  const Animation a_saved = ReadPc2(saved + "/take.pc2");
  const Animation a_rigid = ReadPc2(rigid + "/take.pc2");
  const Vertices still_jaw = a_saved.Frame(1), rigid_jaw = a_rigid.Frame(1);
  EXPECT_LT((still_jaw.bottomRows(6) - p.bottomRows(6)).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_GT((rigid_jaw.bottomRows(6) - p.bottomRows(6)).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ((still_jaw.topRows(n) - rigid_jaw.topRows(n)).cwiseAbs().maxCoeff(), 0.0);
  std::ifstream rs(rigid + "/summary.json");
  EXPECT_EQ(nlohmann::json::parse(rs)["target_parts"][0]["motion"], "rigid");
  // Blendshapes through the saved operator, given its target mesh: the
  // build's outputs (OBJ text: ~9 digits).
  const std::string via_op = (dir / "via_op").string();
  ASSERT_EQ(RunCommand("clone", {"--operator", op, "--target", with_eye, "--blendshapes",
                                 a + "/expressions", "--out", via_op}), 0);
  for (const auto& entry : std::filesystem::directory_iterator(a + "/expressions")) {
    const std::string name = entry.path().filename().string();
    EXPECT_LT((ReadMesh(via_op + "/" + name).positions - ReadMesh(out + "/" + name).positions)
                  .cwiseAbs().maxCoeff(), 1e-5) << name;
  }
  // Without the target, or with another mesh, it is refused by name.
  EXPECT_EQ(RunCommand("clone", {"--operator", op, "--blendshapes", a + "/expressions",
                                 "--out", via_op + "_bad"}), 2);
  try {
    RunCommand("clone", {"--operator", op, "--target", b + "/head.obj", "--blendshapes",
                         a + "/expressions", "--out", via_op + "_bad"});
    ADD_FAILURE() << "another target was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("head.obj"), std::string::npos) << e.what();
  }
  // Malformed rules are usage errors; a part the target lacks is named.
  EXPECT_EQ(RunCommand("clone", args({"--part", "0=still", "--out", out + "_bad"})), 2);
  EXPECT_EQ(RunCommand("clone", args({"--part", "1=frozen", "--out", out + "_bad"})), 2);
  EXPECT_EQ(RunCommand("clone", args({"--part", "x=still", "--out", out + "_bad"})), 2);
  try {
    RunCommand("clone", args({"--part", "2=still", "--out", out + "_bad"}));
    ADD_FAILURE() << "part 2 of a one-part target was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("part 2"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out + "_bad/summary.json"));
}

TEST(Cli, CloneOntoAZUpTargetEqualsTheTurnedUprightClone) {
  const auto dir = test::CreateTestDir();
  const std::string a = (dir / "a").string(), b = (dir / "b").string();
  ASSERT_EQ(RunCommand("synth head", {"--resolution", "48", "--out", a}), 0);
  ASSERT_EQ(RunCommand("synth head", {"--resolution", "48", "--style", "wide-mouth",
                                      "--tessellation", "jittered", "--out", b}), 0);
  const Mesh upright = ReadMesh(b + "/head.obj");
  Mesh zup = upright;  // (x, y, z) → (x, −z, y): +Y up → +Z up, +Z forward → −Y
  for (int v = 0; v < zup.num_vertices(); ++v) {
    const Vec3 p = upright.positions.row(v).transpose();
    zup.positions.row(v) = Vec3(p.x(), -p.z(), p.y()).transpose();
  }
  WriteMesh(dir / "zup.obj", zup);
  const std::vector<std::string> common = {"--source", a + "/head.obj", "--blendshapes",
                                           a + "/expressions"};
  auto args = [&](std::vector<std::string> more) {
    std::vector<std::string> v = common;
    v.insert(v.end(), more.begin(), more.end());
    return v;
  };
  ASSERT_EQ(RunCommand("clone", args({"--target", b + "/head.obj", "--out",
                                      (dir / "up").string()})), 0);
  // Without axes the search finds the Z-up frame itself (and says so);
  // with --target-up / --target-forward it is told. Both: the turned clone.
  ASSERT_EQ(RunCommand("clone", args({"--target", (dir / "zup.obj").string(), "--out",
                                      (dir / "zup_auto").string()})), 0);
  {
    std::ifstream in(dir / "zup_auto" / "target_landmarks.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_NE(j.dump().find("turned from up z, forward -y"), std::string::npos);
  }
  ASSERT_EQ(RunCommand("clone", args({"--target", (dir / "zup.obj").string(),
                                      "--target-up", "z", "--target-forward", "-y",
                                      "--out", (dir / "zup").string()})), 0);
  int compared = 0;
  for (const auto& entry : std::filesystem::directory_iterator(a + "/expressions")) {
    const std::string name = entry.path().filename().string();
    const Mesh u = ReadMesh(dir / "up" / name);
    const Mesh za = ReadMesh(dir / "zup_auto" / name);
    const Mesh z = ReadMesh(dir / "zup" / name);
    EXPECT_LT((za.positions - z.positions).cwiseAbs().maxCoeff(), 1e-5) << name;
    double motion = 0, diff = 0;
    for (int v = 0; v < u.num_vertices(); ++v) {
      const Vec3 pz = z.positions.row(v).transpose();
      const Vec3 back(pz.x(), pz.z(), -pz.y());
      motion = std::max(motion, (u.positions.row(v) - upright.positions.row(v)).norm());
      diff = std::max(diff, (back - u.positions.row(v).transpose()).norm());
    }
    // OBJ text keeps ~9 digits: 1e-5 cm is far below any motion here.
    EXPECT_LT(diff, 1e-5) << name << " (largest motion " << motion << " cm)";
    ++compared;
  }
  EXPECT_GT(compared, 10);
  // orient: the Z-up head back to the upright one (about the centroid).
  std::string out;
  ASSERT_EQ(RunCommandCapturingStdout(
                "orient", {(dir / "zup.obj").string(), "--out", (dir / "or.obj").string()},
                &out), 0);
  EXPECT_NE(out.find("snapped to --up z --forward -y"), std::string::npos) << out;
  const Mesh oriented = ReadMesh(dir / "or.obj");
  const Eigen::RowVector3d shift =
      upright.positions.colwise().mean() - oriented.positions.colwise().mean();
  EXPECT_LT(((oriented.positions.rowwise() + shift) - upright.positions).cwiseAbs().maxCoeff(),
            1e-4);
}

}  // namespace
}  // namespace exclone::cli
