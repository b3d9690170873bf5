// The exclone command table: every subcommand answers --help, and commands
// run through the same entry point as the binary.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "command_registry.h"
#include "run_command.h"
#include "exclone/core/mesh_io.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::cli {
namespace {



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

}  // namespace
}  // namespace exclone::cli
