// Animation, PC2 point caches, OBJ sequences and blendshape folders.
#include "exclone/core/animation.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone {
namespace {
namespace fs = std::filesystem;
using test::CreateTestDir;
using test::MatrixNear;
using test::WriteBytes;

template <typename T>
std::string Bytes(T v) {  // the test host is little-endian, like PC2
  std::string s(sizeof(T), '\0');
  std::memcpy(s.data(), &v, sizeof(T));
  return s;
}

// A PC2 header built by hand from the format description (12-byte
// signature, int32 version, int32 points, float start, float rate, int32
// samples).
std::string Pc2Header(std::int32_t points,
                      float start,
                      float rate,
                      std::int32_t samples,
                      std::int32_t version = 1) {
  return std::string("POINTCACHE2\0", 12) + Bytes(version) + Bytes(points) +
         Bytes(start) + Bytes(rate) + Bytes(samples);
}

template <typename F>
void ExpectIoError(F read, const std::vector<std::string>& needles) {
  try {
    read();
    ADD_FAILURE() << "no IoError thrown";
  } catch (const IoError& e) {
    const std::string what = e.what();
    for (const std::string& needle : needles) {
      EXPECT_NE(what.find(needle), std::string::npos)
          << "message '" << what << "' lacks '" << needle << "'";
    }
  }
}

Animation RandomAnimation(int frames, int vertices) {
  Animation a;
  a.frame_rate = 24.0;
  a.start_frame = 12.0;
  a.Resize(frames, vertices);
  a.frames = Animation::FrameMatrix::Random(frames, 3 * vertices) * 10.0f;
  return a;
}

TEST(Animation, FrameAndSetFrameAreInverse) {
  Animation a;
  a.Resize(3, 4);
  EXPECT_EQ(a.num_frames(), 3);
  EXPECT_EQ(a.num_vertices(), 4);
  EXPECT_TRUE(a.frames.isZero());
  Vertices p(4, 3);
  p << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12;
  a.SetFrame(1, p);
  EXPECT_TRUE(MatrixNear(a.Frame(1), p, 0.0));
  // Row layout is x0 y0 z0 x1 ... as in PC2.
  EXPECT_EQ(a.frames(1, 3), 4.0f);
  EXPECT_EQ(a.frames(1, 11), 12.0f);
  EXPECT_TRUE(a.Frame(0).isZero());
  EXPECT_THROW(a.Frame(3), InvalidInputError);
  EXPECT_THROW(a.SetFrame(-1, p), InvalidInputError);
  EXPECT_THROW(a.SetFrame(0, p.topRows(2)), InvalidInputError);
  EXPECT_THROW(a.Resize(-1, 2), InvalidInputError);
}

TEST(Pc2, RoundTripIsExact) {
  const fs::path dir = CreateTestDir();
  const Animation a = RandomAnimation(7, 11);
  WritePc2(dir / "a.pc2", a);
  const Animation b = ReadPc2(dir / "a.pc2", 24.0);
  EXPECT_TRUE(MatrixNear(b.frames, a.frames, 0.0));
  EXPECT_EQ(b.start_frame, 12.0);
  EXPECT_EQ(b.frame_rate, 24.0);
}

TEST(Pc2, FileLayoutFollowsTheFormat) {
  const fs::path dir = CreateTestDir();
  const Animation a = RandomAnimation(2, 3);
  WritePc2(dir / "a.pc2", a);
  const std::string data = ReadFileToString(dir / "a.pc2");
  std::string floats;
  for (int f = 0; f < 2; ++f) {
    for (int c = 0; c < 9; ++c) floats += Bytes(a.frames(f, c));
  }
  EXPECT_EQ(data, Pc2Header(3, 12.0f, 1.0f, 2) + floats);
}

TEST(Pc2, ReadsAHandWrittenFileWithASampleStep) {
  const fs::path dir = CreateTestDir();
  std::string data = Pc2Header(2, 5.0f, 0.5f, 1);
  for (float v : {1.f, 2.f, 3.f, -4.f, 5.5f, 6.f}) data += Bytes(v);
  WriteBytes(dir / "h.pc2", data);
  const Animation a = ReadPc2(dir / "h.pc2", 30.0);
  ASSERT_EQ(a.num_frames(), 1);
  ASSERT_EQ(a.num_vertices(), 2);
  Vertices expected(2, 3);
  expected << 1, 2, 3, -4, 5.5, 6;
  EXPECT_TRUE(MatrixNear(a.Frame(0), expected, 0.0));
  EXPECT_EQ(a.start_frame, 5.0);
  // Two samples per scene frame at 30 fps: 60 samples per second.
  EXPECT_EQ(a.frame_rate, 60.0);
}

TEST(Pc2, EmptyAnimationRoundTrips) {
  const fs::path dir = CreateTestDir();
  Animation a;
  a.Resize(0, 5);
  WritePc2(dir / "e.pc2", a);
  const Animation b = ReadPc2(dir / "e.pc2");
  EXPECT_EQ(b.num_frames(), 0);
}

TEST(Pc2, LyingOrBrokenHeadersAreRefused) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "bad.pc2";
  const std::string six_floats(24, '\0');
  struct Case {
    std::string bytes;
    std::string what;
  };
  const Case cases[] = {
      {"POINTCACHE2", "too short"},
      {std::string("POINTCACHE3\0", 12) + std::string(20, '\0'),
       "not a PC2 file"},
      {Pc2Header(2, 0, 1, 1, 2) + six_floats, "version 2"},
      {Pc2Header(-2, 0, 1, 1) + six_floats, "negative"},
      {Pc2Header(2, 0, 1, -1) + six_floats, "negative"},
      {Pc2Header(2, 0, 0, 1) + six_floats, "sample rate"},
      {Pc2Header(2, std::numeric_limits<float>::infinity(), 1, 1) + six_floats,
       "start frame"},
      // More samples than the data holds (truncated file).
      {Pc2Header(2, 0, 1, 3) + six_floats, "needs 72 bytes"},
      // Counts so large that trusting them would allocate ~50 GB.
      {Pc2Header(2147483647, 0, 1, 2147483647) + six_floats, "file has 24"},
      {Pc2Header(2147483647, 0, 1, 1) + six_floats, "file has 24"},
      // Fewer samples than the data holds (trailing bytes).
      {Pc2Header(1, 0, 1, 1) + six_floats, "file has 24"},
      {Pc2Header(0, 0, 1, 5) + six_floats, "file has 24"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    WriteBytes(path, c.bytes);
    ExpectIoError([&] { ReadPc2(path); }, {path.string(), c.what});
  }
  ExpectIoError([&] { ReadPc2(dir / "missing.pc2"); }, {"missing.pc2"});
}

TEST(Pc2, NonFiniteDataNamesTheOffset) {
  const fs::path dir = CreateTestDir();
  std::string data = Pc2Header(2, 0, 1, 1);
  for (float v :
       {1.f, 2.f, 3.f, 4.f, std::numeric_limits<float>::quiet_NaN(), 6.f}) {
    data += Bytes(v);
  }
  WriteBytes(dir / "nan.pc2", data);
  ExpectIoError([&] { ReadPc2(dir / "nan.pc2"); },
                {"nan.pc2: byte 48:", "sample 0, point 1"});
}

TEST(Pc2, WriterRejectsBadAnimationsAndLeavesNoFile) {
  const fs::path dir = CreateTestDir();
  Animation a = RandomAnimation(2, 3);
  a.frames(1, 4) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(WritePc2(dir / "a.pc2", a), InvalidInputError);
  Animation b;
  b.frames.resize(2, 7);
  b.frames.setZero();
  EXPECT_THROW(WritePc2(dir / "b.pc2", b), InvalidInputError);
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(Pc2, MutatedFilesReadOrThrowIoError) {
  const fs::path dir = CreateTestDir();
  WritePc2(dir / "good.pc2", RandomAnimation(3, 4));
  const std::string good = ReadFileToString(dir / "good.pc2");
  int failures = 0;
  auto attempt = [&](const std::string& bytes) {
    WriteBytes(dir / "m.pc2", bytes);
    try {
      ReadPc2(dir / "m.pc2");
    } catch (const IoError&) {
      ++failures;
    }
  };
  for (std::size_t n = 0; n < good.size(); n += 13) attempt(good.substr(0, n));
  // Every header byte set to a few values (counts, rates, version).
  for (std::size_t at = 0; at < 32; ++at) {
    for (const char v : {'\0', '\xff'}) {
      std::string bytes = good;
      bytes[at] = v;
      attempt(bytes);
    }
  }
  EXPECT_GT(failures, 0);
}

std::vector<std::vector<int>> Polygons(const MeshTopology& t) {
  std::vector<std::vector<int>> polys;
  for (int f = 0; f < t.num_faces(); ++f) {
    const IndexRange r = t.FaceVertices(FaceId(f));
    polys.emplace_back(r.begin(), r.end());
  }
  return polys;
}

// Nothing but `names` in the folder (no temporary file left behind).
void ExpectOnlyFiles(const fs::path& dir, std::vector<std::string> names) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator(dir)) {
    found.push_back(e.path().filename().string());
  }
  std::sort(found.begin(), found.end());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(found, names);
}

// The streaming reader gives ReadPc2's frames in any block sizes, and the
// streaming writer's file is WritePc2's byte for byte.
TEST(Pc2Stream, BlocksReadAndWriteTheWholeFilesBytes) {
  const fs::path dir = CreateTestDir();
  const Animation a = RandomAnimation(7, 5);
  WritePc2(dir / "whole.pc2", a);
  Pc2Reader reader(dir / "whole.pc2", 24.0);
  EXPECT_EQ(reader.num_frames(), 7);
  EXPECT_EQ(reader.num_vertices(), 5);
  EXPECT_EQ(reader.start_frame(), 12.0);
  EXPECT_EQ(reader.frame_rate(), 24.0);
  Pc2Writer writer(dir / "blocks.pc2", 5, 7, 12.0);
  std::vector<float> block(3 * 15 * 3);
  for (int count : {3, 1, 0, 3}) {
    const int first = reader.next_frame();
    reader.Read(count, block.data());
    for (int f = 0; f < count; ++f) {
      for (int c = 0; c < 15; ++c) {
        ASSERT_EQ(block[f * 15 + c], a.frames(first + f, c)) << first + f;
      }
    }
    writer.Write(count, block.data());
  }
  EXPECT_EQ(reader.next_frame(), 7);
  EXPECT_THROW(reader.Read(1, block.data()), InvalidInputError);
  EXPECT_EQ(writer.frames_written(), 7);
  EXPECT_FALSE(fs::exists(dir / "blocks.pc2"));  // not before Commit
  writer.Commit();
  EXPECT_EQ(ReadFileToString(dir / "blocks.pc2"), ReadFileToString(dir / "whole.pc2"));
  ExpectOnlyFiles(dir, {"whole.pc2", "blocks.pc2"});
}

// A writer abandoned, short of frames, or handed a NaN leaves no file.
TEST(Pc2Stream, UnfinishedOrBadWritesLeaveNoFile) {
  const fs::path dir = CreateTestDir();
  std::vector<float> frame(6, 1.0f);
  {
    Pc2Writer abandoned(dir / "a.pc2", 2, 3);
    abandoned.Write(1, frame.data());
  }
  {
    Pc2Writer short_of_frames(dir / "b.pc2", 2, 3);
    const std::vector<float> two_frames(12, 2.0f);
    short_of_frames.Write(2, two_frames.data());
    try {
      short_of_frames.Commit();
      ADD_FAILURE() << "no error";
    } catch (const InvalidInputError& e) {
      EXPECT_NE(std::string(e.what()).find("2 of 3 frames"), std::string::npos) << e.what();
    }
    EXPECT_THROW(short_of_frames.Write(2, two_frames.data()),
                 InvalidInputError);  // beyond the 3 frames
  }
  {
    Pc2Writer with_nan(dir / "c.pc2", 2, 1);
    frame[4] = std::numeric_limits<float>::quiet_NaN();
    try {
      with_nan.Write(1, frame.data());
      ADD_FAILURE() << "no error";
    } catch (const InvalidInputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("c.pc2"), std::string::npos) << what;
      EXPECT_NE(what.find("point 1"), std::string::npos) << what;
    }
    EXPECT_EQ(with_nan.frames_written(), 0);
  }
  EXPECT_THROW(Pc2Writer(dir / "d.pc2", -1, 2), InvalidInputError);
  EXPECT_THROW(Pc2Writer(dir / "e.pc2", 2, 2, std::nan("")), InvalidInputError);
  ExpectOnlyFiles(dir, {});
}

// A NaN in a later block is found there, with the same offset ReadPc2 names.
TEST(Pc2Stream, ReaderNamesTheOffsetOfANonFiniteValueInALaterBlock) {
  const fs::path dir = CreateTestDir();
  std::string data = Pc2Header(1, 0.0f, 1.0f, 3);
  for (float v : {1.f, 2.f, 3.f, 4.f, 5.f, 6.f, 7.f, std::numeric_limits<float>::infinity(), 9.f}) {
    data += Bytes(v);
  }
  WriteBytes(dir / "n.pc2", data);
  Pc2Reader reader(dir / "n.pc2");
  std::vector<float> block(6);
  reader.Read(2, block.data());
  EXPECT_EQ(block[5], 6.f);
  // Byte 32 + 4·7 = 60: sample 2, point 0.
  ExpectIoError([&] { reader.Read(1, block.data()); },
                {"n.pc2", "byte 60", "sample 2", "point 0"});
  ExpectIoError([&] { ReadPc2(dir / "n.pc2"); }, {"byte 60", "sample 2"});
}

TEST(AtomicFileWriter, PublishesOnlyOnCommit) {
  const fs::path dir = CreateTestDir();
  {
    AtomicFileWriter w(dir / "sub" / "x.txt", false);
    w.stream() << "partial";
  }
  EXPECT_FALSE(fs::exists(dir / "sub" / "x.txt"));
  ExpectOnlyFiles(dir / "sub", {});
  WriteBytes(dir / "sub" / "x.txt", "old");
  {
    AtomicFileWriter w(dir / "sub" / "x.txt", false);
    w.stream() << "new";
    EXPECT_EQ(ReadFileToString(dir / "sub" / "x.txt"), "old");  // untouched until Commit
    w.Commit();
  }
  EXPECT_EQ(ReadFileToString(dir / "sub" / "x.txt"), "new");
  ExpectOnlyFiles(dir / "sub", {"x.txt"});
}

TEST(ObjSequence, WritesOneFilePerFrameWithTheTopology) {
  const fs::path dir = CreateTestDir();
  const MeshTopology topology =
      MeshTopology::FromPolygons(5, {{0, 1, 2, 3}, {1, 4, 2}});
  const Animation a = RandomAnimation(3, 5);
  WriteObjSequence(dir / "seq", "frame_", topology, a);
  for (int f = 0; f < 3; ++f) {
    const fs::path file =
        dir / "seq" / ("frame_000" + std::to_string(f) + ".obj");
    ASSERT_TRUE(fs::exists(file)) << file;
    const Mesh m = ReadObj(file);
    EXPECT_EQ(Polygons(m.topology), Polygons(topology));
    // Nine significant digits read back to the same float.
    EXPECT_TRUE(
        MatrixNear(m.positions.cast<float>().cast<double>(), a.Frame(f), 0.0));
  }
  EXPECT_FALSE(fs::exists(dir / "seq" / "frame_0003.obj"));
  EXPECT_THROW(
      WriteObjSequence(dir / "x", "f", topology, RandomAnimation(1, 4)),
      InvalidInputError);
}

BlendshapeSet TwoShapes(int vertices) {
  BlendshapeSet set;
  set.names = {"zeta", "alpha"};  // not sorted on purpose
  set.deltas = {Vertices::Random(vertices, 3), Vertices::Random(vertices, 3)};
  return set;
}

TEST(Blendshapes, FindAndCombine) {
  const BlendshapeSet set = TwoShapes(4);
  EXPECT_EQ(set.size(), 2);
  EXPECT_EQ(set.Find("alpha"), 1);
  EXPECT_EQ(set.Find("beta"), -1);
  const Vertices neutral = Vertices::Random(4, 3);
  const Vertices combined = set.Combine(neutral, {0.5, -2.0});
  for (int v = 0; v < 4; ++v) {
    for (int k = 0; k < 3; ++k) {
      const double expected =
          neutral(v, k) + 0.5 * set.deltas[0](v, k) - 2.0 * set.deltas[1](v, k);
      EXPECT_NEAR(combined(v, k), expected, 1e-15);
    }
  }
  EXPECT_THROW(set.Combine(neutral, {1.0}), InvalidInputError);
  EXPECT_THROW(set.Combine(neutral.topRows(3), {1.0, 1.0}), InvalidInputError);
  EXPECT_THROW(
      set.Combine(neutral, {std::numeric_limits<double>::quiet_NaN(), 0.0}),
      InvalidInputError);
}

TEST(Blendshapes, FolderRoundTripSortsByName) {
  const fs::path dir = CreateTestDir();
  const MeshTopology topology =
      MeshTopology::FromPolygons(5, {{0, 1, 2, 3}, {1, 4, 2}});
  const Vertices neutral = Vertices::Random(5, 3);
  const BlendshapeSet set = TwoShapes(5);
  WriteBlendshapeFolder(dir / "shapes", topology, neutral, set);
  WriteBytes(dir / "shapes" / "STATS.tsv", "not a shape\n");
  const BlendshapeSet back = ReadBlendshapeFolder(dir / "shapes", neutral);
  ASSERT_EQ(back.names, (std::vector<std::string>{"alpha", "zeta"}));
  // (neutral + delta) - neutral: one rounding of values below 2.
  EXPECT_TRUE(MatrixNear(back.deltas[0], set.deltas[1], 1e-15));
  EXPECT_TRUE(MatrixNear(back.deltas[1], set.deltas[0], 1e-15));
  // The files carry the faces.
  EXPECT_EQ(Polygons(ReadObj(dir / "shapes" / "alpha.obj").topology),
            Polygons(topology));
}

TEST(Blendshapes, FolderReaderChecksCounts) {
  const fs::path dir = CreateTestDir();
  const Vertices neutral = Vertices::Random(3, 3);
  fs::create_directories(dir / "shapes");
  WriteBytes(dir / "shapes" / "a.obj", "v 0 0 0\nv 1 1 1\nv 2 2 2\n");
  WriteBytes(dir / "shapes" / "b.obj", "v 0 0 0\nv 1 1 1\n");
  ExpectIoError([&] { ReadBlendshapeFolder(dir / "shapes", neutral); },
                {"b.obj", "has 2 vertices, expected 3"});
  fs::create_directories(dir / "empty");
  WriteBytes(dir / "empty" / "readme.txt", "nothing\n");
  EXPECT_THROW(ReadBlendshapeFolder(dir / "empty", neutral), InvalidInputError);
  ExpectIoError([&] { ReadBlendshapeFolder(dir / "nowhere", neutral); },
                {"nowhere"});
}

TEST(Blendshapes, WriterRejectsBadNames) {
  const fs::path dir = CreateTestDir();
  const Vertices neutral = Vertices::Random(5, 3);
  BlendshapeSet set = TwoShapes(5);
  set.names = {"same", "same"};
  EXPECT_THROW(WriteBlendshapeFolder(dir / "a", {}, neutral, set),
               InvalidInputError);
  set.names = {"ok", "../escape"};
  EXPECT_THROW(WriteBlendshapeFolder(dir / "a", {}, neutral, set),
               InvalidInputError);
  EXPECT_FALSE(fs::exists(dir / "a"));
}

}  // namespace
}  // namespace exclone
