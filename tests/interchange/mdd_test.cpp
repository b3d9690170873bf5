#include "exclone/interchange/mdd.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

#include <cstring>
#include <fstream>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::interchange {
namespace {

uint32_t Be32(const std::string& b, size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data() + at);
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) |
         (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}
float BeFloat(const std::string& b, size_t at) {
  const uint32_t u = Be32(b, at);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

Animation Sample() {
  Animation a;
  a.frame_rate = 25;
  a.start_frame = 2;
  a.Resize(3, 2);
  for (int f = 0; f < 3; ++f)
    for (int c = 0; c < 6; ++c) a.frames(f, c) = 0.5f * f - 0.25f * c + 1.0f;
  return a;
}

TEST(Mdd, ByteLayoutFollowsTheFormatDescription) {
  const auto dir = test::CreateTestDir();
  const Animation a = Sample();
  WriteMdd(dir / "a.mdd", a);
  const std::string b = ReadFileToString(dir / "a.mdd");
  ASSERT_EQ(b.size(), 8u + 4 * 3 + 12 * 3 * 2);
  EXPECT_EQ(Be32(b, 0), 3u);  // frames, big-endian int32
  EXPECT_EQ(Be32(b, 4), 2u);  // points
  for (int f = 0; f < 3; ++f) {
    EXPECT_FLOAT_EQ(BeFloat(b, 8 + 4 * f), (2.0f + f) / 25.0f);  // seconds
  }
  for (int f = 0; f < 3; ++f)
    for (int c = 0; c < 6; ++c)
      EXPECT_EQ(BeFloat(b, 20 + 24 * f + 4 * c), a.frames(f, c));
}

TEST(Mdd, RoundTripKeepsFramesRateAndStart) {
  const auto dir = test::CreateTestDir();
  const Animation a = Sample();
  WriteMdd(dir / "a.mdd", a);
  const Animation b = ReadMdd(dir / "a.mdd");
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_NEAR(b.frame_rate, 25.0, 1e-4);
  EXPECT_NEAR(b.start_frame, 2.0, 1e-4);
}

TEST(Mdd, BlenderRestFrameIsDroppedAndBadSizesThrow) {
  const auto dir = test::CreateTestDir();
  WriteMdd(dir / "a.mdd", Sample());
  std::string b = ReadFileToString(dir / "a.mdd");
  // Insert a rest frame (24 bytes of zeros) before the frames.
  std::string with_rest =
      b.substr(0, 20) + std::string(24, '\0') + b.substr(20);
  std::ofstream(dir / "rest.mdd", std::ios::binary) << with_rest;
  EXPECT_EQ(ReadMdd(dir / "rest.mdd").frames, Sample().frames);
  std::ofstream(dir / "short.mdd", std::ios::binary)
      << b.substr(0, b.size() - 1);
  try {
    ReadMdd(dir / "short.mdd");
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("short.mdd"), std::string::npos);
  }
  std::ofstream(dir / "tiny.mdd", std::ios::binary) << "abc";
  EXPECT_THROW(ReadMdd(dir / "tiny.mdd"), IoError);
}

}  // namespace
}  // namespace exclone::interchange
