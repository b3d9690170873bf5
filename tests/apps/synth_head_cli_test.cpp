// exclone synth head: writes the folder it promises and rejects bad values.
#include "exclone/capture/recording_io.h"
#include "exclone/core/mesh_io.h"
#include "exclone/core/validation.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "command_registry.h"
#include "run_command.h"
#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::cli {
namespace {

int RunSynthHead(std::vector<std::string> args) {
  return RunCommand("synth head", std::move(args));
}

TEST(SynthHeadCommand, WritesHeadExpressionsAndLandmarks) {
  const auto dir = test::CreateTestDir() / "head";
  ::testing::internal::CaptureStdout();
  const int rc = RunSynthHead({"--style", "wide-mouth", "--tessellation",
                               "jittered", "--resolution", "40", "--seed", "5",
                               "--out", dir.string()});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("landmarks.json"), std::string::npos) << out;
  const Mesh head = ReadObj(dir / "head.obj");
  EXPECT_TRUE(ValidateMesh(head.topology, head.positions).IsValid());
  EXPECT_TRUE(std::filesystem::exists(dir / "expressions" / "jaw_open.obj"));
  EXPECT_EQ(ReadObjPositions(dir / "expressions" / "smile_left.obj").rows(),
            head.num_vertices());
  EXPECT_TRUE(std::filesystem::exists(dir / "landmarks.json"));
}

TEST(SynthHeadCommand, RejectsBadResolution) {
  const auto dir = test::CreateTestDir() / "head";
  ::testing::internal::CaptureStderr();
  EXPECT_NE(RunSynthHead({"--resolution", "3", "--out", dir.string()}), 0);
  ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(std::filesystem::exists(dir / "head.obj"));
}

TEST(SynthRecordingCommand, WritesAC3dAndItsTruth) {
  const auto dir = test::CreateTestDir();
  const auto perf = dir / "perf.json";
  {
    std::ofstream f(perf);
    f << R"({"frame_rate": 30, "duration": 1,
             "keys": [{"time": 0}, {"time": 1, "weights": {"jaw_open": 1}}],
             "head_motion": [{"time": 1, "rotation_deg": [0, 10, 0]}]})";
  }
  ::testing::internal::CaptureStdout();
  const int rc = RunCommand(
      "synth recording",
      {"--resolution", "48", "--performance", perf.string(), "--noise", "0.2",
       "--dropout", "0.05", "--out", (dir / "take.c3d").string()});
  const std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0) << out;
  const auto rec = capture::ReadRecording(dir / "take.c3d");
  EXPECT_EQ(rec.sequence.num_frames(), 31);
  EXPECT_EQ(rec.sequence.num_markers(), 45);
  EXPECT_GT(rec.sequence.InvalidSampleCount(), 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "take_truth" / "truth.pc2"));
  EXPECT_TRUE(std::filesystem::exists(dir / "take_truth" / "marker_map.json"));
}

}  // namespace
}  // namespace exclone::cli
