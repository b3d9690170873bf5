// End-to-end tests of `exclone run` / `exclone batch` on a tiny built-in
// case (low-resolution heads, a few frames): all outputs written, byte-
// identical outputs for any --jobs / --shard / resume / cache state, cache
// hits reported, clear errors for bad job files. Contact sheets are drawn
// when a display is available (the tests run under xvfb-run) and are then
// part of the byte comparisons; without one they are skipped by the library.
#include <unistd.h>

#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <set>

#include "exclone/clone/orientation.h"
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/gltf_export.h"
#include "exclone/pipeline/batch.h"
#include "exclone/pipeline/contact_sheet.h"
#include "exclone/pipeline/run.h"
#include "exclone/pipeline/stages.h"
#include "exclone/synth/procedural_head.h"
#include "run_command.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::pipeline {
namespace {
namespace fs = std::filesystem;
using test::CreateTestDir;

// Every output file under `dir` (relative path → bytes), without the
// reports and the cache, which may differ between runs by design.
std::map<std::string, std::string> Outputs(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).generic_string();
    if (rel.rfind("cache/", 0) == 0 || rel.rfind("report", 0) == 0) continue;
    files[rel] = ReadFileToString(e.path());
  }
  return files;
}

void ExpectSameOutputs(const fs::path& a, const fs::path& b) {
  const auto fa = Outputs(a), fb = Outputs(b);
  std::set<std::string> names;
  for (const auto& [k, v] : fa) names.insert(k);
  for (const auto& [k, v] : fb) names.insert(k);
  for (const std::string& n : names) {
    ASSERT_TRUE(fa.count(n)) << n << " only in " << b;
    ASSERT_TRUE(fb.count(n)) << n << " only in " << a;
    EXPECT_TRUE(fa.at(n) == fb.at(n)) << n << " differs between " << a
                                      << " and " << b;
  }
}

constexpr const char* kSource = "builtin:human,resolution=32";

std::string TinyJob() {
  return R"({
  "source": "builtin:human,resolution=32",
  "recordings": [
    {"name": "tour", "recording": "builtin:tour,frames=7,resolution=32"},
    {"name": "noisy", "recording": "builtin:tour,frames=5,resolution=32,noise=0.3,seed=3"}
  ],
  "targets": [
    {"name": "ears", "mesh": "builtin:big-ears,tessellation=jittered,resolution=30,seed=7"},
    {"name": "mouth", "mesh": "builtin:wide-mouth,resolution=28"},
    {"mesh": "builtin:long-snout,resolution=26"}
  ],
  "options": {"sheet_frames": 2, "sheet_columns": 2, "tile_width": 64,
              "view_height": 64}
})";
}

class BatchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // CreateTestDir() needs a running test; the suite shares one folder,
    // one per process: ctest runs each test in its own process, in
    // parallel, and each sets the suite up again.
    root_ = new fs::path(fs::temp_directory_path() / "exclone_tests" /
                         ("PipelineBatchSuite-" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    fs::create_directories(*root_);
    WriteFileAtomically(*root_ / "job.json",
                        [](std::ostream& os) { os << TinyJob(); }, false);
    BatchOptions o;
    o.out = *root_ / "local";
    o.jobs = 2;
    *local_ = RunBatch(ReadBatchJob(*root_ / "job.json"), o);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*root_, ec);
    delete root_;
  }
  static BatchJob Job() { return ReadBatchJob(*root_ / "job.json"); }

  static fs::path* root_;
  static BatchReport* local_;
};
fs::path* BatchTest::root_ = nullptr;
BatchReport* BatchTest::local_ = new BatchReport;

TEST_F(BatchTest, RunsEveryJobAndWritesEveryOutput) {
  const BatchReport& r = *local_;
  ASSERT_EQ(r.jobs.size(), 6u);
  EXPECT_EQ(r.done, 6);
  EXPECT_EQ(r.failed, 0) << r.jobs[0].error;
  EXPECT_EQ(r.cache_builds, 3);  // one operator per target, both recordings
  EXPECT_EQ(r.cache_hits, 0);
  const fs::path out = *root_ / "local";
  for (const char* rec : {"tour", "noisy"}) {
    for (const char* f : {"animation.pc2", "head_pose.csv", "head_pose.json",
                          "marker_map.json", "summary.json"}) {
      EXPECT_TRUE(fs::exists(out / rec / "source" / f)) << rec << "/source/" << f;
    }
    for (const char* t : {"ears", "mouth", "long-snout-26"}) {
      for (const char* f : {"animation.pc2", "summary.json",
                            "source_landmarks.json", "target_landmarks.json"}) {
        EXPECT_TRUE(fs::exists(out / rec / t / f)) << rec << "/" << t << "/" << f;
      }
    }
  }
  EXPECT_TRUE(fs::exists(out / "report.json"));
  EXPECT_TRUE(fs::exists(out / "report.html"));
  // The cloned take has the recording's frames and the target's vertices.
  const FaceInput ears =
      LoadFace("builtin:big-ears,tessellation=jittered,resolution=30,seed=7");
  const Animation a = ReadPc2(out / "tour" / "ears" / "animation.pc2");
  EXPECT_EQ(a.num_frames(), 7);
  EXPECT_EQ(a.num_vertices(), ears.mesh.num_vertices());
  for (const BatchJobReport& j : r.jobs) {
    if (j.target == "ears") {
      EXPECT_EQ(j.vertices, ears.mesh.num_vertices());
    }
    EXPECT_GT(j.landmarks, 4) << j.target;
    // Built-in recording on built-in targets: exact references exist.
    EXPECT_GE(j.reference_error_percent, 0) << j.target;
  }
  std::string why;
  if (ContactSheetAvailable(&why)) {
    EXPECT_TRUE(fs::exists(out / "tour" / "ears" / "contact_sheet.png"));
    const std::string html = ReadFileToString(out / "report.html");
    EXPECT_NE(html.find("<img src=\"tour/ears/contact_sheet.png\""),
              std::string::npos);
  } else {
    std::cout << "contact sheets skipped: " << why << "\n";
  }
}

TEST_F(BatchTest, OneThreadGivesTheSameBytesAsTwo) {
  BatchOptions o;
  o.out = *root_ / "jobs1";
  o.jobs = 1;
  o.cache = *root_ / "jobs1-cache";
  const BatchReport r = RunBatch(Job(), o);
  EXPECT_EQ(r.done, 6);
  EXPECT_EQ(r.cache_builds, 3);
  ExpectSameOutputs(*root_ / "local", o.out);
}

TEST_F(BatchTest, ResumesAfterAnInterruptedRun) {
  BatchOptions o;
  o.out = *root_ / "resumed";
  o.jobs = 1;
  o.max_jobs = 2;  // as if killed after two jobs
  const BatchReport first = RunBatch(Job(), o);
  EXPECT_EQ(first.done, 2);
  EXPECT_EQ(first.not_run, 4);
  EXPECT_TRUE(fs::exists(o.out / "tour" / "mouth" / "summary.json"));
  EXPECT_FALSE(fs::exists(o.out / "tour" / "long-snout-26" / "summary.json"));
  o.max_jobs = -1;
  o.jobs = 2;
  const BatchReport second = RunBatch(Job(), o);
  EXPECT_EQ(second.skipped, 2);
  EXPECT_EQ(second.done, 4);
  // The first run's operators are in the cache: the second builds none.
  EXPECT_EQ(second.cache_builds, 1);  // the third target was never built
  EXPECT_EQ(second.cache_hits, 2);
  ExpectSameOutputs(*root_ / "local", o.out);
}

TEST_F(BatchTest, ShardsTogetherGiveTheLocalRun) {
  const fs::path out = *root_ / "sharded";
  for (int i = 0; i < 2; ++i) {
    BatchOptions o;
    o.out = out;
    o.shard_index = i;
    o.shard_count = 2;
    const BatchReport r = RunBatch(Job(), o);
    EXPECT_EQ(r.jobs.size(), 3u);
    EXPECT_EQ(r.done, 3);
    EXPECT_TRUE(fs::exists(out / ("report-shard-" + std::to_string(i) + "-of-2.json")));
  }
  EXPECT_FALSE(fs::exists(out / "report.json"));
  ExpectSameOutputs(*root_ / "local", out);
}

TEST_F(BatchTest, SecondRunHitsTheCache) {
  BatchOptions o;
  o.out = *root_ / "cached";
  o.cache = *root_ / "local" / "cache";
  o.jobs = 2;
  const BatchReport r = RunBatch(Job(), o);
  EXPECT_EQ(r.done, 6);
  EXPECT_EQ(r.cache_hits, 3);
  EXPECT_EQ(r.cache_builds, 0);
  for (const BatchJobReport& j : r.jobs) {
    EXPECT_TRUE(j.operator_from == "cached" || j.operator_from == "shared")
        << j.operator_from;
  }
  const std::string report = ReadFileToString(o.out / "report.json");
  EXPECT_NE(report.find("\"cache_hits\": 3"), std::string::npos);
  ExpectSameOutputs(*root_ / "local", o.out);
}

TEST(BatchJobFile, MalformedJsonNamesTheFile) {
  const fs::path dir = CreateTestDir();
  const fs::path bad = dir / "broken.json";
  WriteFileAtomically(bad, [](std::ostream& os) { os << "{\"recordings\": [ "; },
                      false);
  try {
    ReadBatchJob(bad);
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos);
  }
  // The command reports it and fails.
  testing::internal::CaptureStderr();
  EXPECT_THROW(cli::RunCommand("batch", {bad.string()}), IoError);
  testing::internal::GetCapturedStderr();
}

TEST(BatchJobFile, RefusesUnknownKeysAndDuplicateNames) {
  const fs::path p = "job.json";
  EXPECT_THROW(ParseBatchJob(R"({"recordings": [{"recording": "a.c3d", "mapp": "x"}],
                                "targets": [{"mesh": "t.obj"}]})", p),
               IoError);
  EXPECT_THROW(ParseBatchJob(R"({"recordings": [{"recording": "a.c3d"}],
                                "targets": [{"mesh": "t.obj"}, {"mesh": "x/t.obj"}]})", p),
               IoError);
  EXPECT_THROW(ParseBatchJob(R"({"recordings": [], "targets": [{"mesh": "t.obj"}]})", p),
               IoError);
  const BatchJob j = ParseBatchJob(
      R"({"recordings": [{"recording": "a.c3d", "map": "a.json"}],
          "targets": [{"mesh": "builtin:big-ears"}]})", "dir/job.json");
  EXPECT_EQ(j.recordings[0].recording, "dir/a.c3d");  // relative to the job
  EXPECT_EQ(j.recordings[0].map, fs::path("dir/a.json"));
  EXPECT_EQ(j.recordings[0].source, "builtin:human");
  EXPECT_EQ(j.targets[0].name, "big-ears");
}

// Options: an absent estimator keeps the clone's default (an options block
// without it meant "paper" before session 10); part rules per target.
TEST(BatchJobFile, ReadsPartRulesAndKeepsTheDefaultEstimator) {
  const fs::path p = "job.json";
  const BatchJob j = ParseBatchJob(
      R"({"recordings": [{"recording": "a.c3d"}],
          "targets": [{"name": "a", "mesh": "a.obj", "part_motion": "still"},
                      {"name": "b", "mesh": "b.obj",
                       "part_motion": {"all": "follow", "2": "rigid", "1": "still"}},
                      {"name": "c", "mesh": "c.obj"}],
          "options": {"glb": false, "part_motion": "follow"}})", p);
  EXPECT_EQ(j.options.clone.estimator, clone::CloneOptions{}.estimator);
  EXPECT_EQ(j.options.clone.part_motion, clone::PartMotion::kFollow);
  ASSERT_EQ(j.targets.size(), 3u);
  EXPECT_EQ(j.targets[0].part_motion, clone::PartMotion::kStill);
  EXPECT_TRUE(j.targets[0].part_overrides.empty());
  EXPECT_EQ(j.targets[1].part_motion, clone::PartMotion::kFollow);
  std::map<int, clone::PartMotion> b(j.targets[1].part_overrides.begin(),
                                     j.targets[1].part_overrides.end());
  EXPECT_EQ(b, (std::map<int, clone::PartMotion>{{1, clone::PartMotion::kStill},
                                                 {2, clone::PartMotion::kRigid}}));
  EXPECT_FALSE(j.targets[2].part_motion.has_value());
  for (const char* bad : {R"("frozen")", R"({"0": "still"})", R"({"x": "still"})",
                          R"({"1": 3})", "7"}) {
    const std::string text = std::string(R"({"recordings": [{"recording": "a.c3d"}],
        "targets": [{"mesh": "t.obj", "part_motion": )") + bad + "}]}";
    try {
      ParseBatchJob(text, p);
      ADD_FAILURE() << "accepted part_motion " << bad;
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("part_motion"), std::string::npos) << e.what();
    }
  }
}

// A target of two parts with the part held still by the job file: the
// part's vertices keep their rest positions in every frame, the skin moves.
TEST(BatchJobFile, ATargetsPartRuleReachesItsAnimation) {
  const fs::path dir = CreateTestDir();
  synth::HeadOptions ho;
  ho.resolution = 32;
  ho.style = synth::HeadStyle::kWideMouth;
  const Mesh head = synth::MakeHead(ho).mesh;
  const int n = head.num_vertices();
  const Vec3 c = head.positions.colwise().mean().transpose() + Vec3(2, 2, 3);
  const Mesh target = test::WithOctahedra(head, {{c, 1.0, Mat3::Identity()}});
  WriteMesh(dir / "eye.obj", target);
  const BatchJob job = ParseBatchJob(
      R"({"source": "builtin:human,resolution=32",
          "recordings": [{"recording": "builtin:tour,frames=4,resolution=32"}],
          "targets": [{"name": "eye", "mesh": "eye.obj", "part_motion": {"1": "still"}}],
          "options": {"contact_sheet": false, "glb": false}})",
      dir / "job.json");
  BatchOptions o;
  o.out = dir / "out";
  const BatchReport r = RunBatch(job, o);
  ASSERT_EQ(r.jobs.size(), 1u);
  ASSERT_EQ(r.jobs[0].status, "done") << r.jobs[0].error;
  const Animation a = ReadPc2(o.out / "tour" / "eye" / "animation.pc2");
  ASSERT_EQ(a.num_vertices(), n + 6);
  double skin = 0, part = 0;
  for (int f = 0; f < a.num_frames(); ++f) {
    const Vertices p = a.Frame(f);
    skin = std::max(skin, (p.topRows(n) - target.positions.topRows(n)).cwiseAbs().maxCoeff());
    part = std::max(part, (p.bottomRows(6) - target.positions.bottomRows(6)).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(skin, 0.1);
  EXPECT_LT(part, 1e-5);
  const std::string summary = ReadFileToString(o.out / "tour" / "eye" / "summary.json");
  EXPECT_NE(summary.find("\"still\""), std::string::npos);
}

TEST(BatchFailures, AFailedJobIsReportedAndTheOthersFinish) {
  const fs::path dir = CreateTestDir();
  const BatchJob job = ParseBatchJob(
      R"({"source": "builtin:human,resolution=32",
          "recordings": [{"recording": "builtin:tour,frames=3,resolution=32"}],
          "targets": [{"name": "gone", "mesh": "missing.obj"},
                      {"name": "ok", "mesh": "builtin:wide-mouth,resolution=28"}],
          "options": {"contact_sheet": false, "glb": false}})",
      dir / "job.json");
  BatchOptions o;
  o.out = dir / "out";
  const BatchReport r = RunBatch(job, o);
  ASSERT_EQ(r.jobs.size(), 2u);
  EXPECT_EQ(r.jobs[0].status, "failed");
  EXPECT_NE(r.jobs[0].error.find("missing.obj"), std::string::npos) << r.jobs[0].error;
  EXPECT_EQ(r.jobs[1].status, "done") << r.jobs[1].error;
  EXPECT_FALSE(fs::exists(o.out / "tour" / "gone" / "summary.json"));
  EXPECT_TRUE(fs::exists(o.out / "tour" / "ok" / "summary.json"));
  EXPECT_NE(ReadFileToString(o.out / "report.html").find("class=failed"),
            std::string::npos);
}

TEST(OperatorKey, EveryOptionThatShapesTheOperatorChangesTheKey) {
  // A cached operator must not serve options it was not built with (the
  // ICP schedule's default changed in session 4; these were not in the key).
  FaceInput source, target;
  source.mesh.positions = Vertices::Zero(3, 3);
  target.mesh.positions = Vertices::Identity(3, 3);
  const clone::CloneOptions base;
  const std::string key = OperatorKey(source, target, base);
  const std::vector<std::pair<std::string, std::function<void(clone::CloneOptions&)>>> changes = {
      {"icp_lambda_start", [](clone::CloneOptions& o) { o.icp_lambda_start *= 2; }},
      {"icp_lambda_end", [](clone::CloneOptions& o) { o.icp_lambda_end *= 2; }},
      {"icp_lambda", [](clone::CloneOptions& o) { o.icp_lambda *= 2; }},
      {"icp_point_to_plane", [](clone::CloneOptions& o) { o.icp_point_to_plane ^= true; }},
      {"icp_iterations", [](clone::CloneOptions& o) { o.icp_iterations += 1; }},
      {"boundary_loop_points", [](clone::CloneOptions& o) { o.boundary_loop_points ^= true; }},
      {"boundary.spacing", [](clone::CloneOptions& o) { o.boundary.spacing *= 2; }},
      {"lip_contact", [](clone::CloneOptions& o) { o.lip_contact ^= true; }},
      {"contact.falloff", [](clone::CloneOptions& o) { o.contact.falloff *= 2; }},
      {"dense.iterations", [](clone::CloneOptions& o) { o.dense.iterations += 5; }},
      {"dense.max_distance", [](clone::CloneOptions& o) { o.dense.max_distance *= 2; }},
      {"interpolation",
       [](clone::CloneOptions& o) { o.interpolation = clone::MotionInterpolation::kLinear; }},
      {"estimator",
       [](clone::CloneOptions& o) { o.estimator = clone::AdjustmentEstimator::kMorphJacobian; }},
      {"part_motion", [](clone::CloneOptions& o) { o.part_motion = clone::PartMotion::kStill; }},
      {"part_motion_overrides",
       [](clone::CloneOptions& o) { o.part_motion_overrides = {{1, clone::PartMotion::kStill}}; }},
      {"correspond_on_skin_only",
       [](clone::CloneOptions& o) { o.correspond_on_skin_only ^= true; }},
      {"lambda_along_source_axes",
       [](clone::CloneOptions& o) { o.lambda_along_source_axes ^= true; }},
      {"correspond_in_source_frame",
       [](clone::CloneOptions& o) { o.correspond_in_source_frame ^= true; }},
      {"source_frame_max_change",
       [](clone::CloneOptions& o) { o.source_frame_max_change = 0.25; }},
      {"icp_reject_boundary", [](clone::CloneOptions& o) { o.icp_reject_boundary ^= true; }},
      {"target_up", [](clone::CloneOptions& o) { o.target_up = Vec3::UnitZ(); }},
      {"source_up", [](clone::CloneOptions& o) { o.source_up = Vec3::UnitZ(); }},
      {"target_up_from_landmarks",
       [](clone::CloneOptions& o) { o.target_up_from_landmarks ^= true; }},
  };
  for (const auto& [name, change] : changes) {
    clone::CloneOptions o = base;
    change(o);
    EXPECT_NE(OperatorKey(source, target, o), key) << name;
  }
  clone::CloneOptions threads = base;
  threads.num_threads = 7;
  threads.dense.num_threads = 3;
  EXPECT_EQ(OperatorKey(source, target, threads), key)
      << "thread counts do not change the operator";
}

// A batch's operator between a source and a target both exported Z-up (no
// landmark files): the operator of the upright pair, in the turned frame
// (the search turns each back on its own; the lips' up follows).
TEST(OperatorBuild, ZUpSourceAndTargetGiveTheTurnedOperator) {
  FaceInput source, target;
  synth::HeadOptions small;
  small.resolution = 48;
  source.mesh = synth::MakeHead(small).mesh;
  small.style = synth::HeadStyle::kWideMouth;
  target.mesh = synth::MakeHead(small).mesh;
  const Mat3 to_zup = clone::RotationFromAxisNames("z", "-y").transpose();
  FaceInput source_zup = source, target_zup = target;
  source_zup.mesh.positions = (source.mesh.positions * to_zup.transpose()).eval();
  target_zup.mesh.positions = (target.mesh.positions * to_zup.transpose()).eval();
  const clone::CloneOptions o;
  const OperatorEntry upright = BuildOrLoadOperator(source, target, o, {});
  const OperatorEntry turned = BuildOrLoadOperator(source_zup, target_zup, o, {});
  const synth::SynthHead head = synth::MakeHead([] {
    synth::HeadOptions h;
    h.resolution = 48;
    return h;
  }());
  const int jaw = head.expressions.Find("jaw_open");
  ASSERT_GE(jaw, 0);
  const Vertices m = head.expressions.deltas[jaw];
  const Vertices a = upright.op.ApplyMotion(m);
  const Vertices b = turned.op.ApplyMotion(m * to_zup.transpose());
  const double size = a.cwiseAbs().maxCoeff();
  ASSERT_GT(size, 0.5);
  EXPECT_LT((b - a * to_zup.transpose()).cwiseAbs().maxCoeff(), 1e-4 * size);
}

TEST(Shard, ParsesZeroBasedIndices) {
  int i = -1, n = -1;
  ParseShard("1/2", &i, &n);
  EXPECT_EQ(i, 1);
  EXPECT_EQ(n, 2);
  EXPECT_THROW(ParseShard("2/2", &i, &n), InvalidInputError);
  EXPECT_THROW(ParseShard("1", &i, &n), InvalidInputError);
  EXPECT_THROW(ParseShard("a/2", &i, &n), InvalidInputError);
}

TEST(BuiltinSpec, RefusesUnknownKeys) {
  EXPECT_THROW(ParseBuiltinFace("builtin:human,resolutoin=40"), InvalidInputError);
  EXPECT_THROW(ParseBuiltinFace("builtin:cat"), InvalidInputError);
  EXPECT_EQ(FaceName("builtin:big-ears,tessellation=jittered,resolution=72"),
            "big-ears-jittered-72");
}

TEST(RunCommand, WritesEveryOutputAndASummary) {
  const fs::path out = CreateTestDir() / "run";
  std::string text;
  const int rc = cli::RunCommandCapturingStdout(
      "run",
      {"--recording", "builtin:tour,frames=5,resolution=32", "--source", kSource,
       "--target", "builtin:big-ears,resolution=30", "--target",
       "builtin:long-snout,tessellation=jittered,resolution=26", "--out",
       out.string(), "--sheet-frames", "2", "--no-progress"},
      &text);
  ASSERT_EQ(rc, 0) << text;
  EXPECT_NE(text.find("stages:"), std::string::npos) << text;
  EXPECT_NE(text.find("solve"), std::string::npos) << text;
  for (const char* f : {"source/animation.pc2", "source/summary.json",
                        "source/head_pose.csv", "big-ears-30/animation.pc2",
                        "big-ears-30/summary.json",
                        "long-snout-jittered-26/animation.pc2", "report.json"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  EXPECT_EQ(fs::exists(out / "big-ears-30" / "target.glb"),
            interchange::HaveGltfExport());
  std::string why;
  EXPECT_EQ(fs::exists(out / "contact_sheet.png"), ContactSheetAvailable(&why)) << why;
}

TEST(BatchCommand, ParsesShardAndJobLimit) {
  const fs::path dir = CreateTestDir();
  WriteFileAtomically(dir / "job.json", [](std::ostream& os) { os << TinyJob(); },
                      false);
  std::string text;
  // --max-jobs 0: nothing runs, the shard's report still lists its jobs.
  ASSERT_EQ(cli::RunCommandCapturingStdout(
                "batch", {(dir / "job.json").string(), "--out", (dir / "out").string(),
                          "--shard", "1/4", "--max-jobs", "0", "--no-progress"},
                &text),
            0)
      << text;
  EXPECT_NE(text.find("2 jobs: 0 done, 0 skipped, 0 failed, 2 not run"),
            std::string::npos)
      << text;  // jobs 1 and 5 of 6
  EXPECT_TRUE(fs::exists(dir / "out" / "report-shard-1-of-4.json"));
  EXPECT_THROW(cli::RunCommand("batch", {(dir / "job.json").string(), "--shard", "4/4"}),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::pipeline
