// TRC and CSV readers and writers.
#include "exclone/capture/csv.h"
#include "exclone/capture/trc.h"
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

// Random positions with awkward doubles (not representable in few digits).
MarkerSequence RandomSequence(std::vector<std::string> labels,
                              int frames,
                              double rate) {
  MarkerSequence s;
  s.labels = std::move(labels);
  s.frame_rate = rate;
  s.first_frame = 12;
  s.Allocate(frames);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-2000, 2000);
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < s.num_markers(); ++k) {
      if ((3 * f + k) % 5 == 1) continue;
      s.SetPosition(f, MarkerId(k), Vec3(u(rng), u(rng) * 1e-7, u(rng) * 1e9));
      s.residuals(f, k) = 0.0f;
    }
  return s;
}

// Bitwise equality of positions where valid, and equal masks.
void ExpectExactlyEqual(const MarkerSequence& b, const MarkerSequence& a) {
  ASSERT_EQ(b.num_frames(), a.num_frames());
  ASSERT_EQ(b.labels, a.labels);
  EXPECT_EQ(b.first_frame, a.first_frame);
  EXPECT_EQ(b.frame_rate, a.frame_rate);
  EXPECT_TRUE((b.valid.array() == a.valid.array()).all());
  for (int f = 0; f < a.num_frames(); ++f)
    for (int k = 0; k < a.num_markers(); ++k)
      if (a.valid(f, k)) {
        for (int c = 0; c < 3; ++c)
          ASSERT_EQ(b.positions(f, 3 * k + c), a.positions(f, 3 * k + c))
              << f << " " << k << " " << c;
      }
  std::string why;
  EXPECT_TRUE(b.Check(&why)) << why;
}

TEST(Trc, ReadsMotekTPose) {
  EXCLONE_REQUIRE_SHARED_DATA();
  std::vector<std::string> warnings;
  const MarkerSequence s =
      ReadTrc(test::SharedData("mocap/trc/btk_MOTEK_T.trc"), {}, &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(s.num_markers(), 41);
  EXPECT_EQ(s.num_frames(), 89);
  EXPECT_EQ(s.frame_rate, 30);
  EXPECT_EQ(s.first_frame, 1);
  EXPECT_EQ(s.labels[0], "RFHD");
  EXPECT_EQ(s.labels[40], "LFHD");
  // Row 1 of the file: RFHD = -336.42437 1639.63722 -22.06800.
  EXPECT_EQ(s.positions(0, 0), -336.42437);
  EXPECT_EQ(s.positions(0, 2), -22.06800);
}

TEST(Trc, RoundTripsExactly) {
  const MarkerSequence a = RandomSequence({"A", "B b", "c:d"}, 40, 59.94);
  ExpectExactlyEqual(ParseTrc(EncodeTrc(a), "mem"), a);
  const fs::path p = test::CreateTestDir() / "a.trc";
  WriteTrc(p, a);
  ExpectExactlyEqual(ReadTrc(p), a);
}

TEST(Trc, ConvertsUnitsAndReportsLies) {
  const std::string text =
      "PathFileType\t4\t(X/Y/Z)\tx.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "50\t50\t3\t2\tm\n"
      "Frame#\tTime\tP\t\t\tQ\t\t\n"
      "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
      "\n"
      "5\t0\t1\t2\t3\t\t\t\n"
      "6\t0.02\t0.5\t0.25\t0.125\t1\t1\t1\n";
  std::vector<std::string> warnings;
  const MarkerSequence s = ParseTrc(text, "x.trc", {}, &warnings);
  EXPECT_EQ(s.num_frames(), 2);
  EXPECT_EQ(s.first_frame, 5);
  EXPECT_EQ(s.frame_rate, 50);
  EXPECT_EQ(s.positions(0, 0), 1000);
  EXPECT_EQ(s.positions(1, 2), 125);
  EXPECT_FALSE(s.IsValid(0, MarkerId(1)));
  EXPECT_TRUE(s.IsValid(1, MarkerId(1)));
  ASSERT_EQ(warnings.size(), 1u);  // NumFrames 3 vs 2 rows
  EXPECT_NE(warnings[0].find("NumFrames"), std::string::npos);
}

TEST(Trc, MalformedInputGivesErrorsWithLine) {
  EXPECT_THROW(ParseTrc("", "x.trc"), IoError);
  EXPECT_THROW(ParseTrc("hello\n", "x.trc"), IoError);
  const std::string head =
      "PathFileType\t4\n"
      "DataRate\n50\n"
      "Frame#\tTime\tP\n"
      "\t\tX1\tY1\tZ1\n";
  try {
    ParseTrc(head + "1\t0\tabc\t2\t3\n", "x.trc");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("x.trc:6"), std::string::npos)
        << e.what();
  }
  // A label row claiming a million markers over few rows is bounded.
  std::string huge = "PathFileType\t4\nDataRate\n50\nFrame#\tTime";
  for (int i = 0; i < 100000; ++i) huge += "\tm" + std::to_string(i);
  huge += "\n\n";
  for (int i = 0; i < 100; ++i) huge += "1\n";
  EXPECT_THROW(ParseTrc(huge, "x.trc"), IoError);
}

TEST(Csv, ReadsBlenderFaceWithSemicolonsAndNA) {
  EXCLONE_REQUIRE_SHARED_DATA();
  CsvReadOptions options;
  // mm = BU × 8 / glue-dot diameter (subject 1: 0.04328 BU).
  options.scale_to_mm = 8.0 / 0.04328;
  options.frame_rate = 25;
  std::vector<std::string> warnings;
  const fs::path path =
      test::SharedData("mocap/csv/blenderFace_Subject_01.csv");
  const MarkerSequence s = ReadCsv(path, options, &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(s.num_markers(), 16);
  EXPECT_EQ(s.num_frames(), 1714);
  EXPECT_EQ(s.labels[0], "CL7");
  EXPECT_EQ(s.labels[15], "BR2");
  EXPECT_EQ(s.frame_rate, 25);
  EXPECT_FALSE(s.IsValid(0, MarkerId(0)));  // row 1 is all NA
  // Independent count: rows whose CL7_x cell (2nd field) is not NA.
  const std::string text = ReadFileToString(path);
  int not_na = 0;
  for (std::size_t i = text.find('\n');
       i != std::string::npos && i + 1 < text.size();
       i = text.find('\n', i + 1)) {
    const std::size_t c = text.find(';', i + 1);
    if (text.compare(c + 1, 2, "NA") != 0) ++not_na;
  }
  EXPECT_EQ(s.ValidCount(MarkerId(0)), not_na);
  EXPECT_GT(not_na, 0);
  // Compare one cell with the text of the file, independently parsed.
  std::size_t line_start = 0;
  int row = -1;
  const MarkerId m0(0);
  int f = 0;
  while (f < s.num_frames() && !s.IsValid(f, m0)) ++f;
  for (std::size_t i = 0; i < text.size() && row < f; ++i)
    if (text[i] == '\n') line_start = i + 1, ++row;
  const std::string line =
      text.substr(line_start, text.find('\n', line_start) - line_start);
  const std::size_t c1 = line.find(';');
  const double x = std::stod(line.substr(c1 + 1));
  EXPECT_NEAR(s.positions(f, 0), x * 8.0 / 0.04328, 1e-9);
  // Without a rate, the reader warns.
  warnings.clear();
  const MarkerSequence t = ReadCsv(path, {}, &warnings);
  EXPECT_EQ(t.frame_rate, 0);
  EXPECT_EQ(warnings.size(), 1u);
}

TEST(Csv, ReadsViconTwoRowHeaderWithUnits) {
  const std::string text =
      "Trajectories\n"
      "100\n"
      ",,Sub:LFHD,,,Sub:RFHD,,\n"
      "Frame,Sub Frame,X,Y,Z,X,Y,Z\n"
      ",,m,m,m,m,m,m\n"
      "1,0,0.1,0.2,0.3,,,\n"
      "2,0,0.4,0.5,0.6,1,2,3\n";
  const MarkerSequence s = ParseCsv(text, "v.csv");
  ASSERT_EQ(s.labels, (std::vector<std::string>{"Sub:LFHD", "Sub:RFHD"}));
  EXPECT_EQ(s.frame_rate, 100);
  EXPECT_EQ(s.num_frames(), 2);
  EXPECT_NEAR(s.positions(0, 1), 200, 1e-12);
  EXPECT_FALSE(s.IsValid(0, MarkerId(1)));
  EXPECT_NEAR(s.positions(1, 5), 3000, 1e-12);
}

// ParseCsv(text, name) throws an IoError whose message names the file and
// holds `needle`.
void ExpectParseError(const std::string& text, const std::string& name,
                      const std::string& needle) {
  try {
    ParseCsv(text, name);
    ADD_FAILURE() << "no error for " << needle;
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(name), std::string::npos) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
  }
}

// A Nexus export with a Devices section (analog) before the trajectories
// and a Model Outputs section after them: only the trajectories are read.
TEST(Csv, ReadsViconNexusTrajectoriesBetweenOtherSections) {
  const std::string text =
      "Devices\n"
      "1000\n"
      ",,Imported AMTI 1 - Force,,\n"
      "Frame,Sub Frame,Fx,Fy,Fz\n"
      ",,N,N,N\n"
      "1,0,0.1,0.2,0.3\n"
      "1,1,0.1,0.2,0.3\n"
      "\n"
      "Trajectories\n"
      "100\n"
      ",,Sub:LFHD,,\n"
      "Frame,Sub Frame,X,Y,Z\n"
      ",,mm,mm,mm\n"
      "1,0,1,2,3\n"
      "2,0,4,5,6\n"
      "\n"
      "Model Outputs\n"
      "100\n"
      ",,Sub:LAnkleAngles,,\n"
      "Frame,Sub Frame,X,Y,Z\n"
      ",,deg,deg,deg\n"
      "1,0,10,20,30\n";
  const MarkerSequence s = ParseCsv(text, "nexus.csv");
  ASSERT_EQ(s.labels, (std::vector<std::string>{"Sub:LFHD"}));
  EXPECT_EQ(s.frame_rate, 100);
  ASSERT_EQ(s.num_frames(), 2);
  EXPECT_EQ(s.positions(1, 2), 6);
  ExpectParseError("Devices\n1000\n,,Force,,\nFrame,Sub Frame,Fx,Fy,Fz\n1,0,1,2,3\n",
                   "devices_only.csv", "no Trajectories section");
}

// OptiTrack Motive 1.23: unnamed header rows (Type, Name, ID, component),
// a rigid body (its rotation, pivot and error columns are not markers), two
// labelled markers and the rigid body's solved marker under a marker's name
// (left out: it repeats the measured one), centimetres, export rate 100 of
// a 120 Hz capture, an empty cell.
TEST(Csv, ReadsOptiTrackMotiveExport) {
  const std::string text =
      "Format Version,1.23,Take Name,Take 1,Take Notes,,Capture Frame Rate,120.000000,"
      "Export Frame Rate,100.000000,Capture Start Time,2024-05-01 10.00.00.000 AM,"
      "Total Frames in Take,3,Total Exported Frames,3,Rotation Type,Quaternion,"
      "Length Units,Centimeters,Coordinate Space,Global\n"
      "\n"
      ",,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
      "Rigid Body,Marker,Marker,Marker,Marker,Marker,Marker,Rigid Body Marker,"
      "Rigid Body Marker,Rigid Body Marker\n"
      ",,Head,Head,Head,Head,Head,Head,Head,Head,Face:Chin,Face:Chin,Face:Chin,"
      "Face:Brow,Face:Brow,Face:Brow,Face:Brow,Face:Brow,Face:Brow\n"
      ",,1,1,1,1,1,1,1,1,A1,A1,A1,A2,A2,A2,1,1,1\n"
      ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,"
      "Mean Marker Error,Position,Position,Position,Position,Position,Position,"
      "Position,Position,Position\n"
      "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z,X,Y,Z,X,Y,Z\n"
      "0,0.000000,0,0,0,1,10,20,30,0.01,1.5,2.5,3.5,4.5,5.5,6.5,9,9,9\n"
      "1,0.010000,0,0,0,1,10,20,30,0.01,1.6,2.6,3.6,,,,9,9,9\n"
      "2,0.020000,0,0,0,1,10,20,30,0.01,1.7,2.7,3.7,4.7,5.7,6.7,9,9,9\n";
  std::vector<std::string> warnings;
  const MarkerSequence s = ParseCsv(text, "motive.csv", {}, &warnings);
  ASSERT_EQ(s.labels, (std::vector<std::string>{"Face:Chin", "Face:Brow"}));
  EXPECT_EQ(s.frame_rate, 100);
  EXPECT_EQ(s.num_frames(), 3);
  EXPECT_EQ(s.first_frame, 0);
  EXPECT_EQ(s.metadata.at("csv_layout"), "optitrack-motive 1.23");
  EXPECT_NEAR(s.positions(0, 0), 15, 1e-12);  // 1.5 cm
  EXPECT_NEAR(s.positions(2, 5), 67, 1e-12);
  EXPECT_FALSE(s.IsValid(1, MarkerId(1)));
  EXPECT_TRUE(s.IsValid(1, MarkerId(0)));
  EXPECT_TRUE(warnings.empty()) << warnings.front();
}

// Motive 1.25: rows named in column 1 (Type, Name, ID, Parent), a TimeCode
// column, a bone named in its first column only, an unlabelled marker;
// files with only rigid-body markers use those; files with no marker
// position at all, or without the axis row, are errors naming the file.
TEST(Csv, ReadsMotiveVariantsAndRefusesFilesWithoutMarkers) {
  const std::string text =
      "Format Version,1.25,Take Name,t,Capture Frame Rate,60.000000,Length Units,Meters\n"
      "\n"
      ",Type,,Bone,,,Marker,Marker,Marker,Marker,Marker,Marker\n"
      ",Name,,Actor:Head,,,Actor:Nose,Actor:Nose,Actor:Nose,Unlabeled 1189,Unlabeled 1189,"
      "Unlabeled 1189\n"
      ",ID,,1,1,1,2,2,2,3,3,3\n"
      ",Parent,,,,,,,,,,\n"
      ",,,Position,Position,Position,Position,Position,Position,Position,Position,Position\n"
      "Frame,Time (Seconds),TimeCode,X,Y,Z,X,Y,Z,X,Y,Z\n"
      "0,0.000000,15:26:46:12.02,7,7,7,0.001,0.002,0.003,,,\n"
      "1,0.016667,15:26:46:13.02,7,7,7,0.004,0.005,0.006,1,2,3\n";
  const MarkerSequence s = ParseCsv(text, "m125.csv");
  ASSERT_EQ(s.labels, (std::vector<std::string>{"Actor:Nose", "Unlabeled 1189"}));
  EXPECT_EQ(s.frame_rate, 60);  // the capture rate: no export rate given
  EXPECT_NEAR(s.positions(1, 2), 6, 1e-12);  // 0.006 m
  EXPECT_FALSE(s.IsValid(0, MarkerId(1)));
  EXPECT_NEAR(s.positions(1, 3), 1000, 1e-12);

  const std::string rigid_markers_only =
      "Format Version,1.24,Export Frame Rate,120,Length Units,Millimeters\n"
      ",Type,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker\n"
      ",Name,Head:Marker1,Head:Marker1,Head:Marker1\n"
      ",ID,1,1,1\n"
      ",,Position,Position,Position\n"
      "Frame,Time (Seconds),X,Y,Z\n"
      "0,0,1,2,3\n";
  const MarkerSequence r = ParseCsv(rigid_markers_only, "rbm.csv");
  ASSERT_EQ(r.labels, (std::vector<std::string>{"Head:Marker1"}));
  EXPECT_EQ(r.positions(0, 2), 3);

  const std::string rigid_body_only =
      "Format Version,1.23,Export Frame Rate,120\n"
      ",,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n"
      ",,Box,Box,Box,Box,Box,Box,Box\n"
      ",,1,1,1,1,1,1,1\n"
      ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position\n"
      "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z\n"
      "0,0,0,0,0,1,100,200,750\n";
  for (const auto& [bad, needle] :
       {std::pair{rigid_body_only, std::string("no marker position columns")},
        std::pair{std::string("Format Version,1.23\n,,Marker,Marker,Marker\n1,2,3\n"),
                  std::string("axis row")}}) {
    ExpectParseError(bad, "bad.csv", needle);
  }
}

TEST(Csv, OptionsSeparatorUnitsAndMissingTokens) {
  const std::string text =
      "time|a.X|a.Y|a.Z\n"
      "0|1|2|3\n"
      "0.5|missing|2|3\n"
      "1|4|5|6\n";
  CsvReadOptions options;
  options.separator = '|';
  options.units = "cm";
  options.missing_tokens = {"missing"};
  const MarkerSequence s = ParseCsv(text, "o.csv", options);
  EXPECT_EQ(s.frame_rate, 2);  // from the time column
  EXPECT_EQ(s.positions(0, 0), 10);
  EXPECT_FALSE(s.IsValid(1, MarkerId(0)));
  EXPECT_EQ(s.positions(2, 2), 60);
  CsvReadOptions bad;
  bad.units = "furlong";
  EXPECT_FALSE(bad.Check());
  EXPECT_THROW(ParseCsv(text, "o.csv", bad), InvalidInputError);
}

TEST(Csv, OurLayoutRoundTripsExactly) {
  // Labels holding the other separators are quoted too: the reader detects
  // the separator from the header (found by the fuzzer: a label
  // "A;NA;…" made the written header look semicolon-separated: 30 semicolons
  // against 25 commas here).
  const MarkerSequence a = RandomSequence(
      {"root-1", "with,comma", "q\"uote", "L.Sac.Wand", "x_x", "A;NA;NA;NA;NA;NA;NA;NA;NA;NA;NA",
       "tab\there"}, 50, 100);
  const std::string text = EncodeCsv(a);
  EXPECT_EQ(text.substr(0, 30), "frame,time,root-1_x,root-1_y,r");
  ExpectExactlyEqual(ParseCsv(text, "mem"), a);
  const fs::path p = test::CreateTestDir() / "a.csv";
  WriteCsv(p, a);
  ExpectExactlyEqual(ReadCsv(p), a);
  // Rates that are not short decimals come back within an ulp or two.
  const MarkerSequence b = RandomSequence({"m"}, 30, 30000.0 / 1001.0);
  EXPECT_NEAR(ParseCsv(EncodeCsv(b), "mem").frame_rate, b.frame_rate, 1e-12);
}

TEST(Csv, MalformedInputGivesErrorsWithLineAndColumn) {
  EXPECT_THROW(ParseCsv("", "e.csv"), IoError);
  EXPECT_THROW(ParseCsv("a,b,c\n1,2,3\n", "e.csv"), IoError);  // no markers
  try {
    ParseCsv("frame,p_x,p_y,p_z\n1,2,3,4\n2,2,oops,4\n", "e.csv");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("e.csv:3: column 3"),
              std::string::npos)
        << e.what();
  }
  std::mt19937 rng(5);
  const std::string good = EncodeCsv(RandomSequence({"a", "b"}, 10, 50));
  for (int trial = 0; trial < 500; ++trial) {
    std::string s = good;
    for (int k = 0; k < 4; ++k) s[rng() % s.size()] = "0,;\n\"x-.e"[rng() % 10];
    try {
      std::string why;
      EXPECT_TRUE(ParseCsv(s, "r.csv").Check(&why)) << why;
    } catch (const IoError&) {
    }
  }
}

}  // namespace
}  // namespace exclone::capture
