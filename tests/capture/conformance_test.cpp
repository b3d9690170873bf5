// Data-driven conformance: every row of
// ../shared/data/mocap/expected_values.tsv (values asserted by other
// readers' test suites and by an independent check reader) becomes an
// assertion with the row's own tolerance. A row whose quantity this test
// does not know fails, so new rows cannot be skipped silently. Rows marked
// DIVERGENCE state a peer library's convention; for them the file's truth
// given in the note is asserted instead.
#include "exclone/capture/c3d.h"
#include "exclone/capture/trc.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <regex>
#include <sstream>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::capture {
namespace {

namespace fs = std::filesystem;

struct Row {
  int line = 0;
  std::string file, quantity, expected, tolerance, note;
};

std::vector<std::string> SplitTabs(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == '\t') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// "a/b/Eb015{pi,pr}.c3d" → {"a/b/Eb015pi.c3d", "a/b/Eb015pr.c3d"}.
std::vector<std::string> ExpandBraces(const std::string& file) {
  const auto open = file.find('{');
  const auto close = file.find('}');
  if (open == std::string::npos || close == std::string::npos) return {file};
  std::vector<std::string> out;
  std::stringstream alts(file.substr(open + 1, close - open - 1));
  std::string alt;
  while (std::getline(alts, alt, ','))
    out.push_back(file.substr(0, open) + alt + file.substr(close + 1));
  return out;
}

// Splits an expected/tolerance cell on " / ", " ; " and ", ".
std::vector<std::string> SplitValues(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const bool slash = s.compare(i, 3, " / ") == 0;
    const bool semi = s.compare(i, 3, " ; ") == 0;
    const bool comma = s.compare(i, 2, ", ") == 0;
    if (slash || semi || comma) {
      out.push_back(s.substr(start, i - start));
      i += comma ? 1 : 2;
      start = i + 1;
    }
  }
  out.push_back(s.substr(start));
  return out;
}

std::optional<double> Number(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  return v;
}

struct Tolerance {
  enum Kind { kExact, kFloat32, kAbsolute, kRelative } kind = kExact;
  double value = 0;
};

Tolerance ParseTolerance(const std::string& t) {
  Tolerance tol;
  if (t == "exact" || t == "n/a" || t.empty()) return tol;
  if (t == "float32") {
    tol.kind = Tolerance::kFloat32;
    return tol;
  }
  std::istringstream is(t);
  double v = 0;
  if (is >> v) {
    tol.value = v;
    std::string rest;
    is >> rest;
    tol.kind =
        rest.rfind("rel", 0) == 0 ? Tolerance::kRelative : Tolerance::kAbsolute;
  }
  return tol;
}

bool NumbersMatch(double actual, double expected, const Tolerance& tol) {
  switch (tol.kind) {
    case Tolerance::kExact:
      return actual == expected;
    case Tolerance::kFloat32:
      // The expected value is a float printed to 8-10 digits.
      return std::abs(actual - expected) <=
             2.4e-7 * std::max(std::abs(actual), std::abs(expected));
    case Tolerance::kAbsolute:
      return std::abs(actual - expected) <= tol.value;
    case Tolerance::kRelative:
      return std::abs(actual - expected) <= tol.value * std::abs(expected);
  }
  return false;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(c));
  return s;
}

// Compares one expected token with one actual token: numbers with the
// tolerance, "84 (INTEL)" word by word, "(INTEL)" case-insensitively.
::testing::AssertionResult TokenMatches(const std::string& actual,
                                        const std::string& expected,
                                        const Tolerance& tol) {
  if (auto e = Number(expected)) {
    auto a = Number(actual);
    if (a && NumbersMatch(*a, *e, tol)) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure()
           << "actual " << actual << " vs expected " << expected;
  }
  std::istringstream ea(expected), aa(actual);
  std::vector<std::string> ew, aw;
  for (std::string w; ea >> w;) ew.push_back(w);
  for (std::string w; aa >> w;) aw.push_back(w);
  if (ew.size() > 1 && ew.size() == aw.size()) {
    for (std::size_t i = 0; i < ew.size(); ++i) {
      auto r = TokenMatches(aw[i], ew[i], tol);
      if (!r) return r << " in '" << actual << "'";
    }
    return ::testing::AssertionSuccess();
  }
  if (actual == expected ||
      (expected.front() == '(' && Lower(actual) == Lower(expected)))
    return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "actual '" << actual << "' vs expected '" << expected << "'";
}

std::string Fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// A loaded shared file with the reader's answers.
struct Loaded {
  std::string bytes;
  std::optional<C3dRecording> rec;  // C3D files
  std::optional<MarkerSequence> trc;
  std::string error;  // what the reader threw, if it did
};

const Loaded& Load(const std::string& relative) {
  static std::map<std::string, std::unique_ptr<Loaded>> cache;
  auto& slot = cache[relative];
  if (slot) return *slot;
  slot = std::make_unique<Loaded>();
  const fs::path path = test::SharedData("mocap/" + relative);
  slot->bytes = ReadFileToString(path);
  try {
    if (path.extension() == ".trc") {
      slot->trc = ParseTrc(slot->bytes, path.string());
    } else {
      C3dReadOptions options;
      // The independent rows state facts of bad_parameter_section.c3d that
      // lie before its corrupt record; they are read in recovery mode (the
      // default mode rejects the file, asserted by the "read result" row).
      options.recover_parameters =
          relative.find("bad_parameter") != std::string::npos;
      slot->rec =
          ParseC3d(reinterpret_cast<const std::uint8_t*>(slot->bytes.data()),
                   slot->bytes.size(), path.string(), options);
    }
  } catch (const std::exception& e) {
    slot->error = e.what();
  }
  return *slot;
}

using Tokens = std::vector<std::string>;
// Returns the actual tokens for a row, or performs its own assertions and
// returns nullopt.
using Handler = std::function<std::optional<Tokens>(
    const Loaded&, const Row&, const std::string& file)>;

const C3dParameter& Param(const Loaded& l, const char* g, const char* p) {
  const C3dParameter* q = l.rec->file.parameters.Find(g, p);
  if (!q) throw std::runtime_error(std::string("missing ") + g + ":" + p);
  return *q;
}
std::string N(const C3dParameter& p) { return std::to_string(p.NumElements()); }
std::string Strings(const C3dParameter& p) {
  return std::to_string(p.Strings().size());
}
std::string Array(const C3dParameter& p) {
  std::string s = "[";
  for (double v : p.Numbers()) s += (s.size() > 1 ? "," : "") + Fmt(v);
  return s + "]";
}
std::string Str(const C3dParameter& p) {
  auto s = p.Strings();
  return s.empty() ? "" : s[0];
}
std::string Num(const C3dParameter& p, std::size_t i = 0) {
  return Fmt(p.Number(i).value());
}

double SumValid(const MarkerSequence& s) {
  double sum = 0;
  for (int f = 0; f < s.num_frames(); ++f)
    for (int k = 0; k < s.num_markers(); ++k)
      if (s.valid(f, k))
        sum += s.positions(f, 3 * k) + s.positions(f, 3 * k + 1) +
               s.positions(f, 3 * k + 2);
  return sum;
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

std::string StorageName(const C3dFile& f) {
  return f.float_storage ? "float" : "int16";
}

std::map<std::string, Handler> Handlers() {
  std::map<std::string, Handler> h;
  auto simple = [&h](const std::string& q,
                     std::function<Tokens(const Loaded&)> f) {
    h[q] = [f](const Loaded& l, const Row&, const std::string&) {
      return std::optional<Tokens>(f(l));
    };
  };
  auto hdr = [](const Loaded& l) -> const C3dHeader& {
    return l.rec->file.header;
  };
  simple("header.byte2 (data format key)",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).key)}; });
  for (const char* q :
       {"header.word150 (4-char event label key)", "header.word150 key"})
    simple(q, [=](const Loaded& l) { return Tokens{Fmt(hdr(l).words[149])}; });
  for (const char* q : {"header.word2 points", "points"})
    simple(q, [=](const Loaded& l) {
      return Tokens{Fmt(std::string(q) == "points"
                            ? l.rec->sequence.num_markers()
                            : hdr(l).num_points)};
    });
  simple("header.max_interp_gap", [=](const Loaded& l) {
    return Tokens{Fmt(hdr(l).max_interpolation_gap)};
  });
  simple("header.scale",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).scale)}; });
  simple("header.frame_rate",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).frame_rate)}; });
  simple("header.word3 analog values per 3D frame",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).words[2])}; });
  simple("header.word10 analog samples per frame per channel",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).words[9])}; });
  simple("analog channels", [](const Loaded& l) {
    return Tokens{Fmt(l.rec->sequence.analog.num_channels())};
  });
  simple("header.nevents",
         [=](const Loaded& l) { return Tokens{Fmt(hdr(l).num_events)}; });
  for (const char* q : {"header first/last frame (stored, 1-based)",
                        "header first/last frame (stored)"})
    simple(q, [=](const Loaded& l) {
      return Tokens{Fmt(hdr(l).words[3]), Fmt(hdr(l).words[4])};
    });
  for (const char* q : {"frames", "frames actually present in file"})
    simple(q, [](const Loaded& l) {
      return Tokens{Fmt(l.rec->sequence.num_frames())};
    });
  for (const char* q : {"number of group records", "group records"})
    simple(q, [](const Loaded& l) {
      return Tokens{Fmt(l.rec->file.parameters.num_group_records)};
    });
  simple("POINT:SCALE", [](const Loaded& l) {
    return Tokens{Num(Param(l, "POINT", "SCALE"))};
  });
  simple("POINT:RATE / ANALOG:RATE", [](const Loaded& l) {
    return Tokens{Num(Param(l, "POINT", "RATE")),
                  Num(Param(l, "ANALOG", "RATE"))};
  });
  for (const char* q : {"POINT:LABELS count / DESCRIPTIONS count / UNITS count",
                        "POINT:LABELS n / DESCRIPTIONS n / UNITS n"})
    simple(q, [](const Loaded& l) {
      return Tokens{Strings(Param(l, "POINT", "LABELS")),
                    Strings(Param(l, "POINT", "DESCRIPTIONS")),
                    Strings(Param(l, "POINT", "UNITS"))};
    });
  simple("ANALOG:GEN_SCALE, SCALE count, OFFSET count", [](const Loaded& l) {
    return Tokens{Num(Param(l, "ANALOG", "GEN_SCALE")),
                  N(Param(l, "ANALOG", "SCALE")),
                  N(Param(l, "ANALOG", "OFFSET"))};
  });
  simple("FORCE_PLATFORM:USED / ZERO", [](const Loaded& l) {
    return Tokens{Num(Param(l, "FORCE_PLATFORM", "USED")),
                  Array(Param(l, "FORCE_PLATFORM", "ZERO"))};
  });
  simple("MANUFACTURER COMPANY/SOFTWARE/VERSION_LABEL", [](const Loaded& l) {
    return Tokens{Str(Param(l, "MANUFACTURER", "COMPANY")),
                  Str(Param(l, "MANUFACTURER", "SOFTWARE")),
                  Str(Param(l, "MANUFACTURER", "VERSION_LABEL"))};
  });
  simple("MANUFACTURER COMPANY / SOFTWARE / VERSION", [](const Loaded& l) {
    return Tokens{Str(Param(l, "MANUFACTURER", "COMPANY")),
                  Str(Param(l, "MANUFACTURER", "SOFTWARE")),
                  Array(Param(l, "MANUFACTURER", "VERSION"))};
  });
  simple("frame0 point0 x", [](const Loaded& l) {
    return Tokens{Fmt(l.rec->sequence.positions(0, 0))};
  });
  simple("last frame point50 z", [](const Loaded& l) {
    const MarkerSequence& s = l.rec->sequence;
    return Tokens{Fmt(s.positions(s.num_frames() - 1, 3 * 50 + 2))};
  });
  for (const char* q : {"sum of x+y+z over valid points (residual>=0)",
                        "sum x+y+z over valid point-frames"})
    simple(q, [](const Loaded& l) {
      return Tokens{Fmt(SumValid(l.rec->sequence))};
    });
  for (const char* q : {"invalid point-frames (residual word < 0)",
                        "invalid point-frames (word4 < 0)"})
    simple(q, [](const Loaded& l) {
      return Tokens{
          Fmt(static_cast<double>(l.rec->sequence.InvalidSampleCount()))};
    });
  simple(
      "nanmean / nanmedian of [x,y,z,1] array (4x51x580, invalid "
      "xyz=NaN, 4th row=1)",
      [](const Loaded& l) {
        // ezc3d's 4×points×frames array: xyz (NaN when invalid) and 1.
        const MarkerSequence& s = l.rec->sequence;
        std::vector<double> v;
        for (int f = 0; f < s.num_frames(); ++f)
          for (int k = 0; k < s.num_markers(); ++k) {
            if (s.valid(f, k))
              for (int c = 0; c < 3; ++c)
                v.push_back(s.positions(f, 3 * k + c));
            v.push_back(1.0);
          }
        double sum = 0;
        for (double x : v) sum += x;
        std::sort(v.begin(), v.end());
        const std::size_t n = v.size();
        const double median =
            n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
        return Tokens{Fmt(sum / n), Fmt(median)};
      });
  simple("header.max_interp_gap / scale / rate", [=](const Loaded& l) {
    return Tokens{Fmt(hdr(l).max_interpolation_gap), Fmt(hdr(l).scale),
                  Fmt(hdr(l).frame_rate)};
  });
  for (const char* q : {"header.word3 / word10 / channels"})
    simple(q, [=](const Loaded& l) {
      return Tokens{Fmt(hdr(l).words[2]), Fmt(hdr(l).words[9]),
                    Fmt(l.rec->sequence.analog.num_channels())};
    });
  h["header event status words (9 x uint16)"] = [=](const Loaded& l,
                                                    const Row& row,
                                                    const std::string&) {
    // "257 each": words 189..197.
    const std::string value = row.expected.substr(0, row.expected.find(' '));
    for (int w = 188; w < 197; ++w)
      EXPECT_EQ(Fmt(hdr(l).words[w]), value) << "word " << w + 1;
    return std::optional<Tokens>();
  };
  simple("POINT:SCALE / RATE / FRAMES / LABELS n", [](const Loaded& l) {
    return Tokens{Num(Param(l, "POINT", "SCALE")),
                  Num(Param(l, "POINT", "RATE")),
                  Fmt(*Param(l, "POINT", "FRAMES").Unsigned()),
                  Strings(Param(l, "POINT", "LABELS"))};
  });
  simple("ANALOG:USED / RATE", [](const Loaded& l) {
    return Tokens{Num(Param(l, "ANALOG", "USED")),
                  Num(Param(l, "ANALOG", "RATE"))};
  });
  auto force_platform = [](const Loaded& l) {
    return Tokens{Num(Param(l, "FORCE_PLATFORM", "USED")),
                  N(Param(l, "FORCE_PLATFORM", "TYPE")),
                  N(Param(l, "FORCE_PLATFORM", "CORNERS")),
                  N(Param(l, "FORCE_PLATFORM", "ORIGIN")),
                  N(Param(l, "FORCE_PLATFORM", "CHANNEL"))};
  };
  simple("FORCE_PLATFORM USED / TYPE n / CORNERS n / ORIGIN n / CHANNEL n",
         force_platform);
  simple(
      "ANALOG:USED / RATE ; FORCE_PLATFORM:USED / TYPE n / CORNERS n / "
      "ORIGIN n / CHANNEL n",
      [=](const Loaded& l) {
        Tokens t{Num(Param(l, "ANALOG", "USED")),
                 Num(Param(l, "ANALOG", "RATE"))};
        for (auto& x : force_platform(l)) t.push_back(x);
        return t;
      });
  simple("header.word150 key / points / gap", [=](const Loaded& l) {
    return Tokens{Fmt(hdr(l).words[149]), Fmt(hdr(l).num_points),
                  Fmt(hdr(l).max_interpolation_gap)};
  });
  simple("header.scale / rate", [=](const Loaded& l) {
    return Tokens{Fmt(hdr(l).scale), Fmt(hdr(l).frame_rate)};
  });
  simple("header.word150 key / points / gap / scale / rate",
         [=](const Loaded& l) {
           return Tokens{Fmt(hdr(l).words[149]), Fmt(hdr(l).num_points),
                         Fmt(hdr(l).max_interpolation_gap), Fmt(hdr(l).scale),
                         Fmt(hdr(l).frame_rate)};
         });
  simple("ANALOG:USED / ANALOG:RATE / ANALOG:SCALE[0]", [](const Loaded& l) {
    return Tokens{Num(Param(l, "ANALOG", "USED")),
                  Num(Param(l, "ANALOG", "RATE")),
                  Num(Param(l, "ANALOG", "SCALE"))};
  });
  h["ezc3d header normalisation: frameRate / nbAnalogByFrame / word3"] =
      [](const Loaded& l, const Row& row, const std::string&) {
        // DIVERGENCE: the file stores rate 60, 10 samples/frame, 160 values
        // per frame, and holds 39690 analog samples (note of the row).
        EXPECT_NE(row.note.find("DIVERGENCE"), std::string::npos);
        const C3dFile& f = l.rec->file;
        EXPECT_EQ(f.header.frame_rate, 60.0f);
        EXPECT_EQ(f.header.words[9], 10);
        EXPECT_EQ(f.header.words[2], 160);
        EXPECT_EQ(l.rec->sequence.analog.num_samples(), 39690);
        EXPECT_EQ(f.file_size, 1536u + 39690u * 16u * 2u);
        return std::optional<Tokens>();
      };
  h["ezc3d nbGroups"] = [](const Loaded& l, const Row& row,
                           const std::string&) {
    // DIVERGENCE: 6 group records, TDF has id 20.
    EXPECT_NE(row.note.find("DIVERGENCE"), std::string::npos);
    const C3dParameters& p = l.rec->file.parameters;
    EXPECT_EQ(p.num_group_records, 6);
    std::vector<std::string> names;
    for (const C3dGroup& g : p.groups) names.push_back(g.name);
    std::sort(names.begin(), names.end());
    EXPECT_EQ(names,
              (std::vector<std::string>{"ANALOG", "FORCE_PLATFORM", "POINT",
                                        "SEG", "TDF", "TRIAL"}));
    const C3dGroup* tdf = p.FindGroup("TDF");
    EXPECT_TRUE(tdf && tdf->id == 20);
    return std::optional<Tokens>();
  };
  simple("POINT:UNITS count", [](const Loaded& l) {
    return Tokens{Strings(Param(l, "POINT", "UNITS"))};
  });
  h["processor byte"] = [](const Loaded& l, const Row& row,
                           const std::string& file) {
    // "pi/pr 84 (Intel), vi/vr 85 (DEC), si/sr 86 (MIPS/SGI)"
    const std::string variant = file.substr(file.size() - 6, 2);
    const std::regex re("(\\w\\w)/(\\w\\w) (\\d+)");
    int expected = -1;
    for (std::sregex_iterator it(row.expected.begin(), row.expected.end(), re),
         end;
         it != end; ++it) {
      if ((*it)[1] == variant || (*it)[2] == variant)
        expected = std::stoi((*it)[3]);
    }
    EXPECT_EQ(static_cast<int>(l.rec->file.processor), expected) << file;
    return std::optional<Tokens>();
  };
  simple("max interp gap / POINT:RATE / points / ANALOG:RATE / channels",
         [=](const Loaded& l) {
           return Tokens{Fmt(hdr(l).max_interpolation_gap),
                         Fmt(l.rec->sequence.frame_rate),
                         Fmt(l.rec->sequence.num_markers()),
                         Fmt(l.rec->sequence.analog.rate),
                         Fmt(l.rec->sequence.analog.num_channels())};
         });
  simple(
      "point0 label / point9 description / analog15 label / analog2 "
      "description",
      [](const Loaded& l) {
        const MarkerSequence& s = l.rec->sequence;
        return Tokens{s.labels[0], s.descriptions[9], s.analog.labels[15],
                      Param(l, "ANALOG", "DESCRIPTIONS").Strings()[2]};
      });
  simple("point0 frame index 8 x", [](const Loaded& l) {
    return Tokens{Fmt(l.rec->sequence.positions(8, 0))};
  });
  simple("point17 frame index 16 xyz", [](const Loaded& l) {
    const auto& p = l.rec->sequence.positions;
    return Tokens{Fmt(p(16, 51)), Fmt(p(16, 52)), Fmt(p(16, 53))};
  });
  simple("residual point0 frame0 ; residual point14 frame20",
         [](const Loaded& l) {
           const auto& r = l.rec->sequence.residuals;
           return Tokens{Fmt(r(0, 0)), Fmt(r(20, 14))};
         });
  simple("analog0 sample0 ; analog0 sample1 (scaled)", [](const Loaded& l) {
    const auto& a = l.rec->sequence.analog.samples;
    return Tokens{Fmt(a(0, 0)), Fmt(a(1, 0))};
  });
  simple("header events (label, time s)", [](const Loaded& l) {
    Tokens t;
    for (const MarkerEvent& e : l.rec->sequence.events)
      t.push_back(e.label + " " + Fmt(e.time));
    return t;
  });
  simple("point_used / point_rate", [](const Loaded& l) {
    return Tokens{Fmt(*Param(l, "POINT", "USED").Unsigned()),
                  Num(Param(l, "POINT", "RATE"))};
  });
  h["data equality across formats"] = [](const Loaded& l, const Row&,
                                         const std::string& file) {
    // Same header words (apart from the float words 7-8, 11-12 and the
    // event times, stored in each processor's float format) and same data.
    const Loaded& ref = Load("c3d/c3dorg_sample01/Eb015pi.c3d");
    const MarkerSequence& a = l.rec->sequence;
    const MarkerSequence& b = ref.rec->sequence;
    EXPECT_EQ(l.rec->file.header.num_points, ref.rec->file.header.num_points);
    // The sign of the scale is the storage type, its magnitude the same.
    EXPECT_EQ(std::abs(l.rec->file.header.scale),
              std::abs(ref.rec->file.header.scale));
    EXPECT_EQ(l.rec->file.header.frame_rate, ref.rec->file.header.frame_rate);
    EXPECT_EQ(l.rec->file.header.first_frame, ref.rec->file.header.first_frame);
    EXPECT_EQ(l.rec->file.header.last_frame, ref.rec->file.header.last_frame);
    EXPECT_TRUE((a.valid.array() == b.valid.array()).all()) << file;
    EXPECT_TRUE(SameUpToFloat32(a.positions, b.positions)) << file;
    EXPECT_TRUE(test::MatrixNear(a.analog.samples, b.analog.samples, 1e-3))
        << file;
    return std::optional<Tokens>();
  };
  simple("processor byte / storage / POINT:SCALE", [](const Loaded& l) {
    const C3dFile& f = l.rec->file;
    return Tokens{
        Fmt(static_cast<int>(f.processor)) + " (" + ToString(f.processor) + ")",
        StorageName(f), Fmt(f.point_scale)};
  });
  simple("points / frames with data / point rate", [](const Loaded& l) {
    const C3dFile& f = l.rec->file;
    return Tokens{Fmt(f.num_points), Fmt(static_cast<double>(f.frames)),
                  Fmt(f.point_rate)};
  });
  simple("analog channels / samples per frame", [](const Loaded& l) {
    const C3dFile& f = l.rec->file;
    return Tokens{Fmt(f.analog_channels), Fmt(f.analog_samples_per_frame)};
  });
  simple("frame0 point0 x,y,z,word4", [](const Loaded& l) {
    const C3dPointRecord p = ReadC3dPointRecord(
        reinterpret_cast<const std::uint8_t*>(l.bytes.data()), l.bytes.size(),
        l.rec->file, 0, 0);
    return Tokens{Fmt(p.x), Fmt(p.y), Fmt(p.z), Fmt(p.word4)};
  });
  h["read result"] = [](const Loaded&, const Row& row,
                        const std::string& file) {
    // The default reader must reject the file with a clear IoError.
    EXPECT_EQ(row.expected.rfind("error", 0), 0u);
    const fs::path path = test::SharedData("mocap/" + file);
    try {
      ReadC3d(path);
      ADD_FAILURE() << file << " was accepted";
    } catch (const IoError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << what;
      EXPECT_NE(what.find("byte offset"), std::string::npos) << what;
      EXPECT_NE(what.find("parameter section"), std::string::npos) << what;
    }
    return std::optional<Tokens>();
  };
  // TRC rows.
  simple("first frame / rate / markers / frames / analog / units",
         [](const Loaded& l) {
           const MarkerSequence& s = *l.trc;
           return Tokens{Fmt(static_cast<double>(s.first_frame)),
                         Fmt(s.frame_rate),
                         Fmt(s.num_markers()),
                         Fmt(s.num_frames()),
                         Fmt(s.analog.num_channels()),
                         s.metadata.at("units")};
         });
  simple("marker1 label ; marker1 frame-index3 x", [](const Loaded& l) {
    const MarkerSequence& s = *l.trc;
    return Tokens{s.labels[1], Fmt(s.positions(3, 3))};
  });
  return h;
}

std::vector<Row> ReadRows() {
  std::vector<Row> rows;
  std::ifstream in(test::SharedData("mocap/expected_values.tsv"));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1 || line.empty()) continue;  // header
    const std::vector<std::string> f = SplitTabs(line);
    Row r;
    r.line = n;
    r.file = f.size() > 0 ? f[0] : "";
    r.quantity = f.size() > 1 ? f[1] : "";
    r.expected = f.size() > 2 ? f[2] : "";
    r.tolerance = f.size() > 3 ? f[3] : "";
    r.note = f.size() > 6 ? f[6] : "";
    rows.push_back(r);
  }
  return rows;
}

TEST(CaptureConformance, EveryExpectedValueRowHolds) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const std::vector<Row> rows = ReadRows();
  ASSERT_GT(rows.size(), 100u) << "expected_values.tsv looks truncated";
  const auto handlers = Handlers();
  int checked = 0;
  for (const Row& row : rows) {
    SCOPED_TRACE("expected_values.tsv line " + std::to_string(row.line) + ": " +
                 row.file + " | " + row.quantity);
    auto it = handlers.find(row.quantity);
    if (it == handlers.end()) {
      ADD_FAILURE() << "no assertion for quantity '" << row.quantity << "'";
      continue;
    }
    for (const std::string& file : ExpandBraces(row.file)) {
      SCOPED_TRACE(file);
      const Loaded& l = Load(file);
      if (row.quantity != "read result") {
        ASSERT_TRUE(l.error.empty()) << l.error;
      }
      std::optional<Tokens> actual;
      try {
        actual = it->second(l, row, file);
      } catch (const std::exception& e) {
        ADD_FAILURE() << "handler threw: " << e.what();
        continue;
      }
      ++checked;
      if (!actual) continue;
      const Tokens expected = SplitValues(row.expected);
      const Tokens tol_cells = SplitValues(row.tolerance);
      ASSERT_EQ(actual->size(), expected.size())
          << "expected '" << row.expected << "'";
      for (std::size_t i = 0; i < expected.size(); ++i) {
        const Tolerance tol = ParseTolerance(
            tol_cells.size() == expected.size() ? tol_cells[i] : row.tolerance);
        EXPECT_TRUE(TokenMatches((*actual)[i], expected[i], tol))
            << "value " << i << " of '" << row.expected << "'";
      }
    }
  }
  EXPECT_GT(checked, 150);
}

}  // namespace
}  // namespace exclone::capture
