// OBJ and PLY readers/writers on small hand-written files: every statement
// form, round trips, and malformed input that must fail with an IoError
// naming the file and the line (or byte offset).
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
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

std::vector<std::vector<int>> Polygons(const MeshTopology& t) {
  std::vector<std::vector<int>> polys;
  for (int f = 0; f < t.num_faces(); ++f) {
    const IndexRange r = t.FaceVertices(FaceId(f));
    polys.emplace_back(r.begin(), r.end());
  }
  return polys;
}

// Runs `read` and expects an IoError whose message contains every needle.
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

// Files in `dir` whose names contain ".tmp." (WriteFileAtomically's
// temporaries).
int CountTemporaries(const fs::path& dir) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().find(".tmp.") != std::string::npos) {
      ++n;
    }
  }
  return n;
}

// A small mixed mesh: a quad, a triangle and a pentagon over 8 vertices.
Mesh MixedMesh() {
  Mesh mesh;
  mesh.positions.resize(8, 3);
  mesh.positions << 0, 0, 0,  //
      1, 0, 0,                //
      1, 1, 0,                //
      0, 1, 0,                //
      2, 0.5, 0,              //
      -0.25, 2, 0.125,        //
      0.1, 0.2, 0.3,          //
      -1e-7, 12345.678, 3e5;
  mesh.topology =
      MeshTopology::FromPolygons(8, {{0, 1, 2, 3}, {1, 4, 2}, {3, 2, 5, 7, 6}});
  return mesh;
}

// ---- OBJ -------------------------------------------------------------

TEST(ObjRead, AllCornerFormsGiveTheSameFaces) {
  std::istringstream in(
      "# a comment\n"
      "mtllib m.mtl\n"
      "o thing\n"
      "v 0 0 0\n"
      "v 1 0 0\n"
      "v 1 1 0 1.0\n"          // w
      "v 0 1 0 0.5 0.5 0.5\n"  // colours
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 0 1\n"
      "g group1\n"
      "usemtl skin\n"
      "s 1\n"
      "f 1 2 3\n"
      "f 1/1 2/2 3/3\n"
      "f 1//1 2//1 3//1\n"
      "f 1/1/1 2/2/1 3/3/1 4/4/1\n");
  const Mesh mesh = ReadObj(in, "corners.obj");
  ASSERT_EQ(mesh.num_vertices(), 4);
  const std::vector<std::vector<int>> expected = {
      {0, 1, 2}, {0, 1, 2}, {0, 1, 2}, {0, 1, 2, 3}};
  EXPECT_EQ(Polygons(mesh.topology), expected);
  EXPECT_EQ(mesh.topology.num_vertices(), 4);
  Vertices expected_positions(4, 3);
  expected_positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  EXPECT_TRUE(MatrixNear(mesh.positions, expected_positions, 0.0));
}

TEST(ObjRead, NegativeIndicesAreRelativeToTheVerticesSoFar) {
  std::istringstream in(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\n"
      "f -3/-3 -2/-2 -1/-1\n"
      "v 0 1 0\n"
      "f -4 -2 -1\n");  // -1 is now vertex 4
  const Mesh mesh = ReadObj(in, "neg.obj");
  const std::vector<std::vector<int>> expected = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(Polygons(mesh.topology), expected);
}

TEST(ObjRead, LineContinuationsCrlfAndBlankLines) {
  std::istringstream in(
      "v 0 0 \\\n0\r\n"
      "\n   \n\t\n"
      "v 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\n"
      "f 1 2 \\\n  3 \\\n 4\r\n");
  const Mesh mesh = ReadObj(in, "cont.obj");
  ASSERT_EQ(mesh.num_vertices(), 4);
  const std::vector<std::vector<int>> expected = {{0, 1, 2, 3}};
  EXPECT_EQ(Polygons(mesh.topology), expected);
  EXPECT_EQ(mesh.positions(0, 2), 0.0);
}

TEST(ObjRead, UvSeamsDoNotSplitVertices) {
  // Vertex 2 has two different texture coordinates in the two faces (a UV
  // seam); readers that weld by (v, vt) would make 5 vertices.
  std::istringstream in(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
      "f 1/1 2/2 3/3\nf 1/1 3/5 4/4\n");
  const Mesh mesh = ReadObj(in, "seam.obj");
  EXPECT_EQ(mesh.num_vertices(), 4);
  EXPECT_EQ(mesh.topology.num_vertices(), 4);
  const std::vector<std::vector<int>> expected = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(Polygons(mesh.topology), expected);
}

TEST(ObjRead, PositionsOnlyFileHasAnEmptyTopology) {
  std::istringstream in("v 1 2 3\nv 4 5 6\n");
  const Mesh mesh = ReadObj(in, "v.obj");
  EXPECT_EQ(mesh.num_vertices(), 2);
  EXPECT_TRUE(mesh.topology.empty());
  EXPECT_EQ(mesh.positions(1, 2), 6.0);
}

TEST(ObjRead, ForwardReferencesAreAllowedWhenTheVertexExists) {
  std::istringstream in("f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
  const Mesh mesh = ReadObj(in, "fwd.obj");
  EXPECT_EQ(mesh.num_faces(), 1);
}

TEST(ObjRead, NumberForms) {
  std::istringstream in("v +1.5 -2e-3 3E+2\nv .5 -0.0 1e-320\n");
  const Mesh mesh = ReadObj(in, "num.obj");
  EXPECT_EQ(mesh.positions(0, 0), 1.5);
  EXPECT_EQ(mesh.positions(0, 1), -2e-3);
  EXPECT_EQ(mesh.positions(0, 2), 300.0);
  EXPECT_EQ(mesh.positions(1, 0), 0.5);
  EXPECT_LT(mesh.positions(1, 2), 1e-300);  // underflow is not an error
}

struct BadObj {
  const char* text;
  const char* where;  // "<name>:<line>:"
  const char* what;
};

TEST(ObjRead, MalformedFilesNameFileAndLine) {
  const BadObj cases[] = {
      {"v 0 0 0\nv 1 0 0\nv 1 abc 0\n", "bad.obj:3:", "'abc'"},
      {"v 0 0 0\nv 1 0 0\nv 1 1.5x 0\n", "bad.obj:3:", "'1.5x'"},
      {"v 0 0\n", "bad.obj:1:", "3 coordinates"},
      {"v 0 0 nan\n", "bad.obj:1:", "finite"},
      {"v 0 0 inf\n", "bad.obj:1:", "finite"},
      {"v 0 0 1e999\n", "bad.obj:1:", "finite"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\n# c\nf 1 2 4\n",
       "bad.obj:5:", "out of range"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n", "bad.obj:4:", "index 0"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf -4 1 2\n", "bad.obj:4:", "relative"},
      {"v 0 0 0\nv 1 0 0\nf 1 2\n", "bad.obj:3:", "2 corners"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n", "bad.obj:4:", "'x'"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 2\n", "bad.obj:4:", "repeats"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/1 3/1\n",
       "bad.obj:4:", "texture coordinate index 1 out of range"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1/1/1/1 2 3\n",
       "bad.obj:4:", "bad face corner"},
      {"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 \\\n 2 \\\n 99\n",
       "bad.obj:4:", "out of range"},
      {"v 1 \\\n 2 \\\n q\n", "bad.obj:1:", "'q'"},
  };
  for (const BadObj& c : cases) {
    SCOPED_TRACE(c.text);
    std::istringstream in(c.text);
    ExpectIoError([&] { ReadObj(in, "bad.obj"); }, {c.where, c.what});
  }
}

TEST(ObjRead, ErrorsFromFilesNameThePath) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "broken.obj";
  WriteBytes(path, "v 0 0 0\nv 0 0 zz\n");
  ExpectIoError([&] { ReadObj(path); }, {path.string() + ":2:", "'zz'"});
  ExpectIoError([&] { ReadObjPositions(path); },
                {path.string() + ":2:", "'zz'"});
  ExpectIoError([&] { ReadObj(dir / "missing.obj"); }, {"missing.obj"});
}

TEST(ObjRead, PositionsReaderChecksTheCountAndIgnoresFaces) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "shape.obj";
  WriteBytes(path, "# shape\nv 1 2 3\nvt 0 0\nv 4 5 6\nf 1 2 7\n");
  const Vertices v = ReadObjPositions(path, 2);
  ASSERT_EQ(v.rows(), 2);
  EXPECT_EQ(v(1, 0), 4.0);
  ExpectIoError([&] { ReadObjPositions(path, 3); },
                {path.string(), "has 2 vertices, expected 3"});
}

TEST(ObjWrite, RoundTripIsExactWithShortestPrecision) {
  const fs::path dir = CreateTestDir();
  const Mesh mesh = MixedMesh();
  ObjWriteOptions options;
  options.precision = 0;
  options.header = "line one\nline two";
  WriteObj(dir / "m.obj", mesh, options);
  const Mesh back = ReadObj(dir / "m.obj");
  EXPECT_TRUE(MatrixNear(back.positions, mesh.positions, 0.0));
  EXPECT_EQ(Polygons(back.topology), Polygons(mesh.topology));
  const std::string text = ReadFileToString(dir / "m.obj");
  EXPECT_EQ(text.rfind("# line one\n# line two\n", 0), 0u) << text;
  EXPECT_EQ(CountTemporaries(dir), 0);
}

TEST(ObjWrite, DefaultPrecisionKeepsSevenSignificantDigits) {
  const fs::path dir = CreateTestDir();
  const Mesh mesh = MixedMesh();
  WriteObj(dir / "m.obj", mesh);
  const Mesh back = ReadObj(dir / "m.obj");
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    for (int k = 0; k < 3; ++k) {
      // Half a unit in the 7th significant digit.
      EXPECT_LE(std::abs(back.positions(i, k) - mesh.positions(i, k)),
                5e-7 * std::abs(mesh.positions(i, k)))
          << i << "," << k;
    }
  }
}

TEST(ObjWrite, PositionsOnlyOption) {
  const fs::path dir = CreateTestDir();
  ObjWriteOptions options;
  options.write_faces = false;
  WriteObj(dir / "v.obj", MixedMesh(), options);
  const std::string text = ReadFileToString(dir / "v.obj");
  EXPECT_EQ(text.find("\nf "), std::string::npos);
  EXPECT_EQ(ReadObjPositions(dir / "v.obj", 8).rows(), 8);
}

TEST(ObjWrite, FailureMidWriteLeavesNoFileAndKeepsTheOldOne) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "m.obj";
  // Large enough that the writer has flushed megabytes to the temporary
  // file before it meets the NaN in the last vertex.
  Mesh big;
  big.positions = Vertices::Random(60000, 3);
  big.positions(59999, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(WriteObj(path, big.topology, big.positions), InvalidInputError);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(CountTemporaries(dir), 0);

  WriteObj(path, MixedMesh());
  const std::string before = ReadFileToString(path);
  EXPECT_THROW(WriteObj(path, big.topology, big.positions), InvalidInputError);
  EXPECT_EQ(ReadFileToString(path), before);
  EXPECT_EQ(CountTemporaries(dir), 0);
}

TEST(ObjWrite, MismatchedSizesAreRejected) {
  const fs::path dir = CreateTestDir();
  const Mesh mesh = MixedMesh();
  const Vertices fewer = mesh.positions.topRows(5);
  EXPECT_THROW(WriteObj(dir / "m.obj", mesh.topology, fewer),
               InvalidInputError);
  EXPECT_FALSE(fs::exists(dir / "m.obj"));
}

TEST(AtomicWrite, ThrowingWriterLeavesNoPartialFile) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "out.bin";
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](std::ostream& out) {
                                     out << std::string(1 << 20, 'x');
                                     out.flush();
                                     throw std::runtime_error("boom");
                                   }),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(CountTemporaries(dir), 0);
}

// ---- PLY -------------------------------------------------------------

class PlyRoundTrip : public ::testing::TestWithParam<PlyFormat> {};

TEST_P(PlyRoundTrip, DoublesAreExactFloatsAreRounded) {
  const fs::path dir = CreateTestDir();
  const Mesh mesh = MixedMesh();
  WritePly(dir / "d.ply", mesh, GetParam(), /*double_precision=*/true);
  const Mesh back = ReadPly(dir / "d.ply");
  EXPECT_TRUE(MatrixNear(back.positions, mesh.positions, 0.0));
  EXPECT_EQ(Polygons(back.topology), Polygons(mesh.topology));

  WritePly(dir / "f.ply", mesh, GetParam(), /*double_precision=*/false);
  const Mesh back_f = ReadPly(dir / "f.ply");
  const Vertices as_float = mesh.positions.cast<float>().cast<double>();
  EXPECT_TRUE(MatrixNear(back_f.positions, as_float, 0.0));
  EXPECT_EQ(Polygons(back_f.topology), Polygons(mesh.topology));
  EXPECT_EQ(CountTemporaries(dir), 0);
}

INSTANTIATE_TEST_SUITE_P(AllFormats,
                         PlyRoundTrip,
                         ::testing::Values(PlyFormat::kAscii,
                                           PlyFormat::kBinaryLittleEndian,
                                           PlyFormat::kBinaryBigEndian));

TEST(PlyWrite, HeaderAndByteOrderFollowTheSpec) {
  const fs::path dir = CreateTestDir();
  Mesh tri;
  tri.positions.resize(3, 3);
  tri.positions << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  tri.topology = MeshTopology::FromPolygons(3, {{0, 1, 2}});
  WritePly(dir / "be.ply", tri, PlyFormat::kBinaryBigEndian);
  const std::string data = ReadFileToString(dir / "be.ply");
  const std::size_t body = data.find("end_header\n") + 11;
  ASSERT_EQ(data.size(), body + 9 * 4 + 1 + 3 * 4);
  // 1.0f big-endian is 3F 80 00 00.
  EXPECT_EQ(static_cast<unsigned char>(data[body]), 0x3F);
  EXPECT_EQ(static_cast<unsigned char>(data[body + 1]), 0x80);
  // The face: count 3, then int32 0, 1, 2 big-endian.
  const std::size_t face = body + 36;
  EXPECT_EQ(data[face], 3);
  EXPECT_EQ(data.substr(face + 1, 12),
            std::string("\0\0\0\0\0\0\0\1\0\0\0\2", 12));
  EXPECT_NE(data.find("format binary_big_endian 1.0\n"), std::string::npos);
  EXPECT_NE(data.find("property list uchar int vertex_indices\n"),
            std::string::npos);
}

TEST(PlyRead, AsciiWithExtraPropertiesElementsAndListTypes) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "extra.ply";
  WriteBytes(path,
             "ply\r\n"
             "format ascii 1.0\r\n"
             "comment made by hand\r\n"
             "obj_info nothing\r\n"
             "element vertex 4\r\n"
             "property uchar red\r\n"
             "property double z\r\n"
             "property float nx\r\n"
             "property int y\r\n"
             "property float32 x\r\n"
             "element face 2\r\n"
             "property list uint8 float texcoord\r\n"
             "property list ushort uint32 vertex_index\r\n"
             "property int flags\r\n"
             "element edge 1\r\n"
             "property int vertex1\r\n"
             "property int vertex2\r\n"
             "end_header\r\n"
             "255 0.5 1 10 -1.25\r\n"
             "0 1 0 20 2\r\n"
             "7 2 0 30 3\r\n"
             "9 3 0 40 4\r\n"
             "2 0.1 0.2 3 0 1 2 7\r\n"
             "0 4 0 1 2 3 8\r\n"
             "0 1\r\n");
  const Mesh mesh = ReadPly(path);
  ASSERT_EQ(mesh.num_vertices(), 4);
  Vertices expected(4, 3);
  expected << -1.25, 10, 0.5, 2, 20, 1, 3, 30, 2, 4, 40, 3;
  EXPECT_TRUE(MatrixNear(mesh.positions, expected, 0.0));
  const std::vector<std::vector<int>> faces = {{0, 1, 2}, {0, 1, 2, 3}};
  EXPECT_EQ(Polygons(mesh.topology), faces);
}

// Big-endian bytes of a value, built independently of the reader.
template <typename T>
std::string BigEndian(T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  std::string s;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    // The test host is little-endian (x86/ARM64 Debian); reverse for BE.
    s += static_cast<char>(b[sizeof(T) - 1 - i]);
  }
  return s;
}

TEST(PlyRead, BinaryBigEndianWithMixedTypes) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "mixed.ply";
  std::string data =
      "ply\nformat binary_big_endian 1.0\n"
      "element vertex 3\n"
      "property short x\nproperty double y\nproperty uchar flag\n"
      "property float z\n"
      "element face 1\n"
      "property list int ushort vertex_indices\n"
      "property float quality\n"
      "end_header\n";
  const std::int16_t xs[3] = {-3, 7, 300};
  const double ys[3] = {0.125, -2.5, 1e10};
  const float zs[3] = {1.5f, 2.25f, -0.75f};
  for (int i = 0; i < 3; ++i) {
    data += BigEndian(xs[i]) + BigEndian(ys[i]) + '\x05' + BigEndian(zs[i]);
  }
  data += BigEndian(std::int32_t{3});
  data += BigEndian(std::uint16_t{2}) + BigEndian(std::uint16_t{0}) +
          BigEndian(std::uint16_t{1});
  data += BigEndian(0.5f);
  WriteBytes(path, data);
  const Mesh mesh = ReadPly(path);
  ASSERT_EQ(mesh.num_vertices(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(mesh.positions(i, 0), xs[i]);
    EXPECT_EQ(mesh.positions(i, 1), ys[i]);
    EXPECT_EQ(mesh.positions(i, 2), zs[i]);
  }
  const std::vector<std::vector<int>> faces = {{2, 0, 1}};
  EXPECT_EQ(Polygons(mesh.topology), faces);
}

TEST(PlyRead, TruncatedBinaryFileNamesFileAndOffset) {
  const fs::path dir = CreateTestDir();
  WritePly(dir / "good.ply", MixedMesh(), PlyFormat::kBinaryLittleEndian);
  const std::string good = ReadFileToString(dir / "good.ply");
  const fs::path path = dir / "cut.ply";
  // Cut inside the vertex data and inside the face data.
  const std::size_t body = good.find("end_header\n") + 11;
  for (const std::size_t keep : {body + 30, good.size() - 3}) {
    SCOPED_TRACE(keep);
    WriteBytes(path, good.substr(0, keep));
    ExpectIoError([&] { ReadPly(path); }, {path.string(), "truncated"});
  }
}

TEST(PlyRead, TruncatedAsciiFileNamesTheLine) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "cut.ply";
  WriteBytes(path,
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
             "property float y\nproperty float z\nelement face 1\n"
             "property list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n0 1 0\n3 0 1\n");
  ExpectIoError([&] { ReadPly(path); },
                {path.string() + ":13:", "element 'face' row 0", "truncated"});
}

TEST(PlyRead, MalformedFiles) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "bad.ply";
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  struct Case {
    std::string text;
    std::string line;  // ":<line>:" expected after the path, or ""
    std::string what;
  };
  const Case cases[] = {
      {"plx\n", ":1:", "not a PLY"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "",
       "end_header"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\n"
       "end_header\n",
       ":4:", "'flot'"},
      {"ply\nformat ascii 1.0\nbogus line\nend_header\n", ":3:", "'bogus'"},
      {"ply\nformat ebcdic 1.0\nend_header\n", ":2:", "'ebcdic'"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
       "property float y\nend_header\n0 0\n",
       ":3:", "x, y and z"},
      {header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
       ":13:", "vertex index 3 out of range"},
      {header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n", ":13:", "out of range"},
      {header + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", ":13:", "2 vertices"},
      {header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n", ":13:", "repeats"},
      {header + "0 0 0\n1 0 zz\n0 1 0\n3 0 1 2\n", ":11:", "'zz'"},
      {header + "0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n", ":11:", "'nan'"},
      {header + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", ":13:", "'1.5'"},
      // A lying count is refused from the header, before any allocation.
      {"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
       "property float x\nproperty float y\nproperty float z\nend_header\n",
       ":3:", "1000000000000 rows"},
      {"ply\nformat ascii 1.0\nelement vertex -1\nend_header\n",
       ":3:", "negative"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    WriteBytes(path, c.text);
    ExpectIoError([&] { ReadPly(path); }, {path.string() + c.line, c.what});
  }
}

TEST(PlyRead, ElementsWithoutPropertiesDoNotSpin) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "empty_rows.ply";
  WriteBytes(path,
             "ply\nformat binary_little_endian 1.0\n"
             "element nothing 1000000000000000000\n"
             "element vertex 0\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n");
  EXPECT_EQ(ReadPly(path).num_vertices(), 0);
}

TEST(PlyRead, BinaryListLongerThanTheFileIsRefused) {
  const fs::path dir = CreateTestDir();
  const fs::path path = dir / "list.ply";
  std::string data =
      "ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uint int vertex_indices\nend_header\n";
  const std::uint32_t huge = 0xFFFFFFF0u;
  data.append(reinterpret_cast<const char*>(&huge), 4);
  WriteBytes(path, data);
  ExpectIoError([&] { ReadPly(path); }, {path.string(), "past the end"});
}

// ---- robustness ----------------------------------------------------------

// Every truncation and many random byte changes of valid files must either
// read or throw IoError: no crash, no other exception, no huge allocation
// (the suite also runs under AddressSanitizer).
// `read(bytes)` is called on every `step`-th truncation of `good` and on
// `trials` random mutations of it.
template <typename Read>
void MutateAndRead(const std::string& good,
                   std::size_t step,
                   int trials,
                   Read read) {
  int failures = 0;
  auto attempt = [&](const std::string& bytes) {
    try {
      read(bytes);
    } catch (const IoError&) {
      ++failures;
    }
  };
  for (std::size_t n = 0; n < good.size(); n += step) {
    attempt(good.substr(0, n));
  }
  std::uint32_t state = 12345;  // fixed LCG: reproducible mutations
  auto next = [&state]() {
    state = state * 1664525u + 1013904223u;
    return state >> 8;
  };
  const char interesting[] = {'\0', '\n', ' ', '-', '/', '9', '\xff', 'e'};
  for (int trial = 0; trial < trials; ++trial) {
    std::string bytes = good;
    const int changes = 1 + static_cast<int>(next() % 3);
    for (int c = 0; c < changes; ++c) {
      const std::size_t at = next() % bytes.size();
      bytes[at] = next() % 2 ? interesting[next() % sizeof(interesting)]
                             : static_cast<char>(next() & 0xff);
    }
    attempt(bytes);
  }
  EXPECT_GT(failures, 0);  // the mutations did reach the error paths
}

TEST(IoRobustness, MutatedObjFiles) {
  const fs::path dir = CreateTestDir();
  WriteObj(dir / "good.obj", MixedMesh());
  const std::string good = "vt 0 0\nvn 0 0 1\n" +
                           ReadFileToString(dir / "good.obj") +
                           "f 1/1/1 2//1 -1/1 \\\n 3\n";
  // In memory (the stream reader shares the parser with the file reader).
  MutateAndRead(good, 1, 2000, [](const std::string& bytes) {
    std::istringstream in(bytes);
    ReadObj(in, "m.obj");
  });
  MutateAndRead(good, 10, 40, [&](const std::string& bytes) {
    WriteBytes(dir / "m.obj", bytes);
    ReadObjPositions(dir / "m.obj");
  });
}

TEST(IoRobustness, MutatedPlyFiles) {
  const fs::path dir = CreateTestDir();
  for (const PlyFormat format :
       {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian,
        PlyFormat::kBinaryBigEndian}) {
    WritePly(dir / "good.ply", MixedMesh(), format);
    MutateAndRead(ReadFileToString(dir / "good.ply"), 1, 700,
                  [](const std::string& bytes) {
                    std::istringstream in(bytes);
                    ReadPly(in, "m.ply");
                  });
  }
}

// ---- dispatch ----------------------------------------------------------

TEST(MeshIo, DispatchByExtensionIgnoresCase) {
  const fs::path dir = CreateTestDir();
  const Mesh mesh = MixedMesh();
  for (const char* name : {"a.obj", "b.OBJ", "c.ply", "d.Ply"}) {
    SCOPED_TRACE(name);
    WriteMesh(dir / name, mesh);
    const Mesh back = ReadMesh(dir / name);
    EXPECT_EQ(Polygons(back.topology), Polygons(mesh.topology));
    EXPECT_TRUE(MatrixNear(back.positions, mesh.positions,
                           1e-6 * mesh.positions.cwiseAbs().maxCoeff()));
  }
  // The PLY default is binary.
  EXPECT_NE(ReadFileToString(dir / "c.ply").find("binary_little_endian"),
            std::string::npos);
  ExpectIoError([&] { ReadMesh(dir / "x.stl"); }, {"x.stl", ".stl"});
  ExpectIoError([&] { WriteMesh(dir / "x.off", mesh); }, {"x.off"});
  EXPECT_FALSE(fs::exists(dir / "x.off"));
}

}  // namespace
}  // namespace exclone
