// Video files from RGB buffers and back; 2D track CSV round trips and
// malformed files.
#include "exclone/capture_video/video_io.h"

#include "exclone/capture_video/marker_tracking.h"
#include "exclone/core/errors.h"

#include <fstream>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone {
namespace {

RgbFrame Gradient(int w, int h, int shift) {
  RgbFrame f;
  f.width = w;
  f.height = h;
  f.rgb.resize(std::size_t(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &f.rgb[(std::size_t(y) * w + x) * 3];
      p[0] = static_cast<std::uint8_t>((x * 4 + shift) % 256);
      p[1] = static_cast<std::uint8_t>(y * 4 % 256);
      p[2] = 128;
    }
  }
  return f;
}

double MeanAbsDiff(const RgbFrame& a, const RgbFrame& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    s += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  }
  return s / a.rgb.size();
}

TEST(VideoIo, MjpgAndH264RoundTripFramesInOrder) {
  const auto dir = test::CreateTestDir();
  for (const char* name : {"clip.avi", "clip.mp4"}) {
    const auto path = dir / name;
    {
      VideoFileWriter w(path, 25.0, 64, 48);
      for (int i = 0; i < 6; ++i) w.Write(Gradient(64, 48, 40 * i));
      w.Close();
      EXPECT_EQ(w.frames_written(), 6);
    }
    ASSERT_TRUE(std::filesystem::exists(path)) << name;
    EXPECT_FALSE(std::filesystem::exists(
        dir / (std::string(name) + ".partial" + path.extension().string())));
    // Lossy codecs: frame 3 is close to what was written as frame 3 and
    // far from frame 2 (a shift of 40 grey levels in red).
    const RgbFrame got = ReadVideoFrame(path, 3);
    ASSERT_EQ(got.width, 64);
    ASSERT_EQ(got.height, 48);
    EXPECT_LT(MeanAbsDiff(got, Gradient(64, 48, 120)), 6.0) << name;
    EXPECT_GT(MeanAbsDiff(got, Gradient(64, 48, 80)), 8.0) << name;
    EXPECT_THROW(ReadVideoFrame(path, 6), IoError) << name;
  }
}

TEST(VideoIo, BadArgumentsGiveClearErrors) {
  const auto dir = test::CreateTestDir();
  EXPECT_THROW(VideoFileWriter(dir / "clip.mkv", 25, 64, 48),
               InvalidInputError);
  EXPECT_THROW(VideoFileWriter(dir / "clip.avi", 0, 64, 48), InvalidInputError);
  {
    VideoFileWriter w(dir / "clip.avi", 25, 64, 48);
    EXPECT_THROW(w.Write(Gradient(32, 48, 0)), InvalidInputError);
    // Destroyed without Close(): nothing is left behind.
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "clip.avi"));
  EXPECT_FALSE(std::filesystem::exists(dir / "clip.avi.partial.avi"));
  EXPECT_THROW(ReadVideoFrame(dir / "missing.avi", 0), IoError);
}

TEST(TracksCsv, RoundTripKeepsGapsAndRate) {
  MarkerSequence s;
  s.labels = {"a", "b"};
  s.descriptions = {"", ""};
  s.frame_rate = 25;
  s.Allocate(4);
  for (int f = 0; f < 4; ++f) {
    s.SetPosition(f, MarkerId(0), Vec3(10.25 + f, 20.5, 0));
    if (f != 2) s.SetPosition(f, MarkerId(1), Vec3(1, 2.125 * f, 0));
  }
  const auto dir = test::CreateTestDir();
  WriteTracksCsv(dir / "t.csv", s);
  const MarkerSequence r = ReadTracksCsv(dir / "t.csv");
  ASSERT_EQ(r.labels, s.labels);
  ASSERT_EQ(r.num_frames(), 4);
  EXPECT_NEAR(r.frame_rate, 25.0, 1e-3);
  EXPECT_FALSE(r.IsValid(2, MarkerId(1)));
  EXPECT_TRUE(r.IsValid(3, MarkerId(1)));
  EXPECT_DOUBLE_EQ(r.Position(3, MarkerId(1)).y(), 6.375);
  EXPECT_DOUBLE_EQ(r.Position(1, MarkerId(0)).x(), 11.25);
}

TEST(TracksCsv, MalformedFilesNameTheLine) {
  const auto dir = test::CreateTestDir();
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "bad.csv") << text;
    return dir / "bad.csv";
  };
  EXPECT_THROW(ReadTracksCsv(dir / "missing.csv"), IoError);
  EXPECT_THROW(ReadTracksCsv(write("")), IoError);
  EXPECT_THROW(ReadTracksCsv(write("frame,time,a_u,b_v\n0,0,1,2\n")), IoError);
  EXPECT_THROW(ReadTracksCsv(write("frame,time,a_u,a_v\n")), IoError);
  try {
    ReadTracksCsv(write("frame,time,a_u,a_v\n0,0,1,2\n1,0.04,x,2\n"));
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
  try {
    ReadTracksCsv(write("frame,time,a_u,a_v\n0,0,1\n"));
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(":2:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace exclone
