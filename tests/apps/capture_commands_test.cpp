// exclone inspect and exclone convert, run through the command table.
#include "exclone/capture/recording_io.h"

#include <filesystem>
#include <string>
#include <vector>

#include "command_registry.h"
#include "run_command.h"
#include "test_support.h"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::cli {
namespace {

int RunCapture(const std::string& name,
               std::vector<std::string> args,
               std::string* out) {
  return RunCommandCapturingStdout(name, std::move(args), out);
}

TEST(CaptureCommands, InspectJsonHasTheDocumentedKeys) {
  EXCLONE_REQUIRE_SHARED_DATA();
  std::string out;
  const auto path =
      test::SharedData("mocap/c3d/c3dorg_sample01/Eb015si.c3d").string();
  ASSERT_EQ(RunCapture("inspect", {path, "--json"}, &out), 0);
  const auto j = nlohmann::json::parse(out);
  for (const char* key :
       {"frames", "first_frame", "point_rate", "points", "labels", "units",
        "processor", "storage", "analog_channels", "analog_rate",
        "invalid_samples", "events", "warnings", "markers"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["frames"], 450);
  EXPECT_EQ(j["processor"], "mips");
  EXPECT_EQ(j["storage"], "int");
  EXPECT_EQ(j["points"], 26);
  EXPECT_EQ(j["analog_channels"], 16);
  EXPECT_EQ(j["invalid_samples"], 226);
  EXPECT_EQ(j["events"].size(), 3u);
  ASSERT_EQ(RunCapture("inspect", {path}, &out), 0);
  EXPECT_NE(out.find("RFT1"), std::string::npos);
}

TEST(CaptureCommands, ConvertFillsGapsAndWritesEveryFormat) {
  MarkerSequence s;
  s.labels = {"a"};
  s.frame_rate = 10;
  s.Allocate(10);
  for (int f = 0; f < 10; ++f)
    if (f != 4) s.SetPosition(f, MarkerId(0), Vec3(f, 0, 0));
  const auto dir = test::CreateTestDir();
  capture::WriteRecording(dir / "in.csv", s);
  std::string out;
  ASSERT_EQ(RunCapture("convert",
                       {(dir / "in.csv").string(), (dir / "out.c3d").string(),
                        "--fill-gaps", "2"},
                       &out),
            0);
  EXPECT_NE(out.find("filled 1 gaps"), std::string::npos) << out;
  const auto back = capture::ReadRecording(dir / "out.c3d").sequence;
  EXPECT_TRUE(back.IsValid(4, MarkerId(0)));
  EXPECT_NEAR(back.positions(4, 0), 4.0, 1e-6);
  ASSERT_EQ(RunCapture("convert",
                       {(dir / "out.c3d").string(), (dir / "out.trc").string()},
                       &out),
            0);
  EXPECT_EQ(capture::ReadRecording(dir / "out.trc").sequence.num_frames(), 10);
}

}  // namespace
}  // namespace exclone::cli
