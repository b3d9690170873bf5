// C3D reader behaviour beyond the expected-values table: the six Eb015
// encodings, the special files, writer round trips, and malformed input.
#include "exclone/capture/c3d.h"

#include "exclone/capture/recording_io.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

#include <cmath>
#include <cstring>
#include <random>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::capture {
namespace {

namespace fs = std::filesystem;

fs::path Mocap(const std::string& relative) {
  return test::SharedData("mocap/" + relative);
}

C3dRecording Parse(const std::string& bytes,
                   const std::string& name = "mem",
                   const C3dReadOptions& options = {}) {
  return ParseC3d(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                  bytes.size(), name, options);
}

// NaN-free copy for comparisons (invalid samples are compared via masks).
MarkerSequence::PositionMatrix ZeroNaN(MarkerSequence::PositionMatrix p) {
  for (Eigen::Index i = 0; i < p.size(); ++i)
    if (std::isnan(p.data()[i])) p.data()[i] = 0;
  return p;
}

// Integer files store int × scale exactly (in double); float files store
// that product rounded to float32, i.e. off by up to half a float32 ulp:
// |x|·2^-24. The 1e-4 mm term is the tolerance of the reference values.
::testing::AssertionResult SameUpToFloat32(
    const MarkerSequence::PositionMatrix& a,
    const MarkerSequence::PositionMatrix& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << "shapes differ";
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double x = a(i, j), y = b(i, j);
      if (std::isnan(x) && std::isnan(y)) continue;
      if (!(std::abs(x - y) <= 1e-4 + std::abs(y) * 0x1p-24))
        return ::testing::AssertionFailure()
               << "(" << i << "," << j << "): " << x << " vs " << y;
    }
  return ::testing::AssertionSuccess();
}

TEST(C3dSample01, AllSixEncodingsGiveTheSameTrajectories) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const C3dRecording ref = ReadC3d(Mocap("c3d/c3dorg_sample01/Eb015pi.c3d"));
  const MarkerSequence& a = ref.sequence;
  ASSERT_EQ(a.num_frames(), 450);
  ASSERT_EQ(a.num_markers(), 26);
  for (const char* v : {"pr", "vi", "vr", "si", "sr"}) {
    SCOPED_TRACE(v);
    const C3dRecording rec =
        ReadC3d(Mocap(std::string("c3d/c3dorg_sample01/Eb015") + v + ".c3d"));
    const MarkerSequence& b = rec.sequence;
    ASSERT_EQ(b.num_frames(), a.num_frames());
    EXPECT_EQ(b.labels, a.labels);
    EXPECT_TRUE((b.valid.array() == a.valid.array()).all());
    EXPECT_TRUE(SameUpToFloat32(b.positions, a.positions));
    EXPECT_TRUE(test::MatrixNear(b.residuals, a.residuals, 1e-4));
    EXPECT_TRUE((b.camera_masks.array() == a.camera_masks.array()).all());
    EXPECT_TRUE(test::MatrixNear(b.analog.samples, a.analog.samples, 1e-3));
    ASSERT_EQ(b.events.size(), 3u);
    for (int e = 0; e < 3; ++e) {
      EXPECT_EQ(b.events[e].label, a.events[e].label);
      EXPECT_NEAR(b.events[e].time, a.events[e].time, 1e-5);
    }
  }
  // Word 4 of point 0, frame 0 is 0x3E10: cameras 2-6 (bits 1..5).
  EXPECT_EQ(a.camera_masks(0, 0), 0x3E);
}

TEST(C3dSpecialFiles, BadParameterSectionIsRejectedWithWhereAndWhat) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const fs::path path = Mocap("c3d/c3dorg_sample18/bad_parameter_section.c3d");
  try {
    ReadC3d(path);
    FAIL() << "accepted a corrupt parameter section";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path.string()), std::string::npos) << what;
    EXPECT_NE(what.find("byte offset"), std::string::npos) << what;
    EXPECT_NE(what.find("group EVENT"), std::string::npos) << what;
  }
  // Recovery mode keeps what precedes the corrupt record, with a warning.
  C3dReadOptions options;
  options.recover_parameters = true;
  const C3dRecording rec = ReadC3d(path, options);
  EXPECT_EQ(rec.sequence.num_markers(), 45);
  EXPECT_FALSE(rec.file.warnings.empty());
}

TEST(C3dSpecialFiles, TruncatedOptotrakYields29FramesAndAWarning) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const C3dRecording rec = ReadC3d(Mocap("c3d/ezc3d_testFiles/Optotrak.c3d"));
  EXPECT_EQ(rec.file.declared_frames, 1149);
  EXPECT_EQ(rec.sequence.num_frames(), 29);
  ASSERT_EQ(rec.file.warnings.size(), 1u);
  EXPECT_NE(rec.file.warnings[0].find("truncated"), std::string::npos);
  EXPECT_TRUE(rec.sequence.Check());
  // DESCRIPTIONS has dims [0, 54]: 54 empty strings.
  const C3dParameter* d = rec.file.parameters.Find("POINT", "DESCRIPTIONS");
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->dims, (std::vector<int>{0, 54}));
  EXPECT_EQ(d->Strings(), std::vector<std::string>(54));
}

TEST(C3dSpecialFiles, KistlerHasAnalogAndNoPoints) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const C3dRecording rec = ReadC3d(Mocap("c3d/ezc3d_testFiles/Kistler.c3d"));
  const MarkerSequence& s = rec.sequence;
  EXPECT_EQ(s.num_markers(), 0);
  EXPECT_EQ(rec.file.parameters.FindGroup("POINT"), nullptr);
  EXPECT_EQ(s.analog.num_channels(), 16);
  EXPECT_EQ(s.analog.rate, 600);
  EXPECT_EQ(s.analog.num_samples(), 3969 * 10);
  EXPECT_TRUE(s.analog.samples.allFinite());
  EXPECT_GT(s.analog.samples.cwiseAbs().maxCoeff(), 0.0);
}

TEST(C3dSpecialFiles, FacialSingHas38Labels3000FramesAt100Hz) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const C3dRecording rec =
      ReadC3d(Mocap("c3d/c3dorg_sample29/Facial-Sing.c3d"));
  const MarkerSequence& s = rec.sequence;
  EXPECT_EQ(s.num_markers(), 38);
  EXPECT_EQ(s.num_frames(), 3000);
  EXPECT_EQ(s.frame_rate, 100);
  for (int i = 1; i <= 6; ++i)
    EXPECT_TRUE(s.FindMarker("root-" + std::to_string(i))) << i;
  EXPECT_TRUE(s.FindMarker("Unlabeled1"));
  EXPECT_EQ(s.analog.num_channels(), 0);  // no ANALOG group at all
  EXPECT_EQ(s.metadata.at("storage"), "float");
  EXPECT_TRUE(s.Check());
}

TEST(C3dSpecialFiles, QualisysKeepsItsFirstFrameAndEvents) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const C3dRecording rec = ReadC3d(Mocap("c3d/ezc3d_testFiles/Qualisys.c3d"));
  EXPECT_EQ(rec.sequence.first_frame, 705);
  EXPECT_EQ(rec.sequence.metadata.at("manufacturer"), "Qualisys");
}

// ---- writer round trips ---------------------------------------------------

void ExpectSameRecording(const MarkerSequence& b,
                         const MarkerSequence& a,
                         double residual_tolerance) {
  ASSERT_EQ(b.num_frames(), a.num_frames());
  EXPECT_EQ(b.labels, a.labels);
  EXPECT_EQ(b.first_frame, a.first_frame);
  EXPECT_FLOAT_EQ(b.frame_rate, a.frame_rate);
  EXPECT_TRUE((b.valid.array() == a.valid.array()).all());
  // Positions are stored as float32: relative 2^-24.
  const double scale =
      std::max(1.0, ZeroNaN(a.positions).cwiseAbs().maxCoeff());
  EXPECT_TRUE(test::MatrixNear(ZeroNaN(b.positions), ZeroNaN(a.positions),
                               scale * 6e-8));
  EXPECT_TRUE(test::MatrixNear(b.residuals, a.residuals, residual_tolerance));
  // Cameras 1-7 are stored (bits 0-6); the inputs here use no more.
  EXPECT_TRUE((b.camera_masks.array() == a.camera_masks.array()).all());
  ASSERT_EQ(b.analog.num_channels(), a.analog.num_channels());
  EXPECT_EQ(b.analog.labels, a.analog.labels);
  if (a.analog.num_channels() > 0) {
    const double as = std::max(1.0, a.analog.samples.cwiseAbs().maxCoeff());
    EXPECT_TRUE(
        test::MatrixNear(b.analog.samples, a.analog.samples, as * 6e-8));
    EXPECT_FLOAT_EQ(b.analog.rate, a.analog.rate);
  }
  ASSERT_EQ(b.events.size(), a.events.size());
  for (std::size_t e = 0; e < a.events.size(); ++e) {
    EXPECT_EQ(b.events[e].label, a.events[e].label);
    EXPECT_EQ(b.events[e].context, a.events[e].context);
    EXPECT_NEAR(b.events[e].time, a.events[e].time,
                1e-6 * (1 + a.events[e].time));
  }
}

TEST(C3dWriter, RoundTripsViconWithAnalogAndQualisysEvents) {
  EXCLONE_REQUIRE_SHARED_DATA();
  for (const char* f :
       {"c3d/ezc3d_testFiles/Vicon.c3d", "c3d/ezc3d_testFiles/Qualisys.c3d",
        "c3d/c3dorg_sample01/Eb015vr.c3d"}) {
    SCOPED_TRACE(f);
    const MarkerSequence a = ReadC3d(Mocap(f)).sequence;
    const fs::path out = test::CreateTestDir() / "out.c3d";
    WriteC3d(out, a);
    const C3dRecording rec = ReadC3d(out);
    EXPECT_TRUE(rec.file.warnings.empty());
    EXPECT_EQ(rec.file.processor, C3dProcessor::kIntel);
    EXPECT_TRUE(rec.file.float_storage);
    // Residual bytes quantise to |scale|/2.
    ExpectSameRecording(rec.sequence, a,
                        std::abs(rec.file.point_scale) / 2 + 1e-6);
  }
}

MarkerSequence Synthetic(int markers, int frames, int channels, int apf) {
  MarkerSequence s;
  for (int k = 0; k < markers; ++k) s.labels.push_back("m" + std::to_string(k));
  s.frame_rate = 120;
  s.first_frame = 70000;
  s.Allocate(frames);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1000, 1000);
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < markers; ++k) {
      if ((f + k) % 7 == 3) continue;  // invalid
      s.SetPosition(f, MarkerId(k), Vec3(u(rng), u(rng), u(rng)));
      s.residuals(f, k) = static_cast<float>((f % 10) * 0.1);
      s.camera_masks(f, k) = static_cast<std::uint16_t>((f + k) % 128);
    }
  for (int c = 0; c < channels; ++c) {
    s.analog.labels.push_back("ch" + std::to_string(c));
    s.analog.units.push_back("V");
  }
  s.analog.rate = s.frame_rate * apf;
  s.analog.samples = Eigen::MatrixXd::Random(frames * apf, channels);
  s.events = {{"Foot Strike", "Left", 0.25}, {"Foot Off", "Right", 1.5}};
  return s;
}

TEST(C3dWriter, RoundTripsMoreThan255LabelsAndAnalogChannels) {
  const MarkerSequence a = Synthetic(300, 5, 260, 3);
  const C3dRecording rec = Parse(EncodeC3d(a));
  EXPECT_NE(rec.file.parameters.Find("POINT", "LABELS2"), nullptr);
  EXPECT_NE(rec.file.parameters.Find("ANALOG", "LABELS2"), nullptr);
  EXPECT_EQ(rec.file.first_frame, 70000);  // > 65535: TRIAL field hi word
  ExpectSameRecording(rec.sequence, a, 0.05 + 1e-6);
}

TEST(C3dWriter, RoundTripsMoreThan65535Frames) {
  const MarkerSequence a = Synthetic(1, 70001, 0, 0);
  const C3dRecording rec = Parse(EncodeC3d(a));
  EXPECT_EQ(rec.file.parameters.Find("POINT", "FRAMES")->Unsigned(), 65535);
  EXPECT_EQ(rec.file.declared_frames, 70001);
  ExpectSameRecording(rec.sequence, a, 0.05 + 1e-6);
}

TEST(C3dWriter, RoundTripsAnEmptySequence) {
  MarkerSequence a;
  a.frame_rate = 50;
  a.Allocate(0);
  const C3dRecording rec = Parse(EncodeC3d(a));
  EXPECT_EQ(rec.sequence.num_frames(), 0);
  EXPECT_EQ(rec.sequence.num_markers(), 0);
}

// Replaces the first occurrence of `from` in `bytes` (same length).
void Patch(std::string* bytes, const std::string& from, const std::string& to) {
  ASSERT_EQ(from.size(), to.size());
  const auto at = bytes->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  bytes->replace(at, from.size(), to);
}

TEST(C3dReader, ConvertsPointUnitsToMillimetres) {
  MarkerSequence a = Synthetic(2, 3, 0, 0);
  std::string bytes = EncodeC3d(a);
  // POINT:UNITS is written as the 2 characters "mm" after its header.
  const std::string head =
      std::string("UNITS") + '\x08' + '\x00' + '\xff' + '\x01' + '\x02';
  Patch(&bytes, head + "mm", head + "m ");
  const C3dRecording rec = Parse(bytes);
  EXPECT_EQ(rec.file.point_units, "m");
  EXPECT_EQ(rec.file.units_to_mm, 1000.0);
  const MarkerSequence& b = rec.sequence;
  for (int f = 0; f < 3; ++f)
    for (int k = 0; k < 2; ++k) {
      if (a.valid(f, k)) {
        EXPECT_NEAR(b.positions(f, 3 * k), 1000 * a.positions(f, 3 * k),
                    1000 * 1e-4);
      }
    }
  C3dReadOptions raw;
  raw.convert_units = false;
  EXPECT_NEAR(Parse(bytes, "mem", raw).sequence.positions(0, 0),
              a.positions(0, 0), 1e-4);
}

// ---- malformed input -------------------------------------------------------

std::string MinimalFile() { return EncodeC3d(Synthetic(3, 4, 2, 2)); }

void ExpectIoError(const std::string& bytes, const std::string& needle) {
  try {
    Parse(bytes, "bad.c3d");
    ADD_FAILURE() << "accepted";
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.c3d"), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

TEST(C3dMalformed, HeadersThatLieGiveErrorsNotCrashes) {
  ExpectIoError("", "shorter than the 512-byte header");
  ExpectIoError(std::string(511, '\0'), "shorter than the 512-byte header");
  std::string s = MinimalFile();
  s[1] = 0x51;
  ExpectIoError(s, "byte 1");
  s = MinimalFile();
  s[0] = 100;  // parameter block past the end
  ExpectIoError(s, "past the end");
  s = MinimalFile();
  s[0] = 1;  // parameters inside the header
  ExpectIoError(s, "block 1");
  s = MinimalFile();
  s[512 + 3] = 99;  // processor
  ExpectIoError(s, "processor type 99");
  s = MinimalFile();
  s[16] = 0, s[17] = 0;  // DATA_START 0
  ExpectIoError(s, "data section at block 0");
}

TEST(C3dMalformed, ParameterRecordsThatLieGiveErrors) {
  // First record is the POINT group: name length 5 at byte 516.
  std::string s = MinimalFile();
  s[516 + 2] = '\x01';  // non-text name
  ExpectIoError(s, "non-text name");
  // A parameter claiming 255×255×255 elements (dims of POINT:LABELS).
  s = MinimalFile();
  const auto at = s.find("LABELS");
  ASSERT_NE(at, std::string::npos);
  // name, offset (2), type (1), ndims (1) then dims.
  s[at + 6 + 3] = 3;
  s[at + 6 + 4] = '\xff', s[at + 6 + 5] = '\xff', s[at + 6 + 6] = '\xff';
  ExpectIoError(s, "runs past the end");
  s = MinimalFile();
  s[at + 6 + 2] = 3;  // type 3
  ExpectIoError(s, "type 3");
}

TEST(C3dMalformed, CountsLargerThanTheFileAreClampedNotAllocated) {
  MarkerSequence a = Synthetic(3, 4, 0, 0);
  std::string s = EncodeC3d(a);
  // POINT:FRAMES (int16 scalar): claim 65000 frames.
  const auto at = s.find("FRAMES");
  ASSERT_NE(at, std::string::npos);
  s[at + 6 + 4] = '\xe8', s[at + 6 + 5] = '\xfd';
  const C3dRecording rec = Parse(s);
  EXPECT_EQ(rec.file.declared_frames, 65000);
  // The writer pads to a block: whatever fits in that block is read.
  EXPECT_LT(rec.sequence.num_frames(), 20);
  EXPECT_FALSE(rec.file.warnings.empty());
  // POINT:USED = 65535 on a 4-frame file: zero frames fit.
  s = EncodeC3d(a);
  const auto used = s.find("USED");
  s[used + 4 + 4] = '\xff', s[used + 4 + 5] = '\xff';
  const C3dRecording rec2 = Parse(s);
  EXPECT_EQ(rec2.file.num_points, 65535);
  EXPECT_EQ(rec2.sequence.num_frames(), 0);
}

TEST(C3dMalformed, EveryTruncationAndRandomCorruptionIsHandled) {
  const std::string good = MinimalFile();
  for (std::size_t n = 0; n <= good.size(); n += 7) {
    try {
      const C3dRecording rec = Parse(good.substr(0, n));
      EXPECT_TRUE(rec.sequence.Check());
    } catch (const IoError&) {
    }
  }
  std::mt19937 rng(1);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string s = good;
    const int flips = 1 + trial % 8;
    for (int k = 0; k < flips; ++k) s[rng() % 1536] = static_cast<char>(rng());
    try {
      const C3dRecording rec = Parse(s);
      std::string why;
      EXPECT_TRUE(rec.sequence.Check(&why)) << why;
    } catch (const IoError&) {
    }
  }
}

TEST(RecordingIo, DispatchesOnExtension) {
  const MarkerSequence a = Synthetic(2, 5, 0, 0);
  const fs::path dir = test::CreateTestDir();
  for (const char* ext : {".c3d", ".TRC", ".csv"}) {
    const fs::path p = dir / (std::string("x") + ext);
    WriteRecording(p, a);
    const RecordingReadResult r = ReadRecording(p);
    EXPECT_EQ(r.sequence.num_frames(), 5);
    EXPECT_EQ(r.sequence.labels, a.labels);
    EXPECT_EQ(r.c3d.has_value(), std::string(ext) == ".c3d");
  }
  EXPECT_THROW(ReadRecording(dir / "x.obj"), IoError);
  EXPECT_THROW(WriteRecording(dir / "x.txt", a), IoError);
  EXPECT_THROW(ReadRecording(dir / "missing.c3d"), IoError);
}

}  // namespace
}  // namespace exclone::capture
