// exclone synth head: writes the folder it promises and rejects bad values.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "command_registry.h"
#include "exclone/core/mesh_io.h"
#include "exclone/core/validation.h"
#include "test_support.h"

namespace exclone::cli {
namespace {

int RunSynthHead(std::vector<std::string> args) {
  for (const Command& c : Commands()) {
    if (c.name != "synth head") continue;
    args.insert(args.begin(), "exclone synth head");
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    return c.run(static_cast<int>(argv.size()), argv.data());
  }
  ADD_FAILURE() << "synth head is not registered";
  return -1;
}

TEST(SynthHeadCommand, WritesHeadExpressionsAndLandmarks) {
  const auto dir = test::CreateTestDir() / "head";
  ::testing::internal::CaptureStdout();
  const int rc = RunSynthHead({"--style", "wide-mouth", "--tessellation", "jittered",
                      "--resolution", "40", "--seed", "5", "--out",
                      dir.string()});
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

}  // namespace
}  // namespace exclone::cli
