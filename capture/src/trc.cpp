// TRC reader and writer (Motion Analysis marker tables, PathFileType 4).
#include "exclone/capture/trc.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "text_util.h"

namespace exclone::capture {
namespace {

using internal::FormatNumber;
using internal::Lower;
using internal::ParseNumber;
using internal::Trim;

[[noreturn]] void Fail(const std::string& name,
                       std::size_t line,
                       const std::string& what) {
  throw IoError(name + ":" + std::to_string(line) + ": " + what);
}

// Tab-separated when the line has tabs, blank-separated otherwise.
std::vector<std::string> Fields(std::string_view line) {
  if (line.find('\t') != std::string_view::npos)
    return internal::SplitFields(line, '\t', false);
  return internal::SplitBlanks(line);
}

}  // namespace

bool TrcReadOptions::Check(std::string* why) const {
  if (!(frame_rate >= 0) || !std::isfinite(frame_rate)) {
    if (why) *why = "frame_rate must be >= 0";
    return false;
  }
  return true;
}

MarkerSequence ParseTrc(std::string_view text,
                        const std::string& name,
                        const TrcReadOptions& options,
                        std::vector<std::string>* warnings) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("TRC options: " + why);
  std::vector<std::string> local_warnings;
  auto warn = [&](const std::string& w) {
    local_warnings.push_back(name + ": " + w);
  };
  const std::vector<std::string_view> lines = internal::SplitLines(text);
  if (lines.empty() || Lower(Trim(lines[0])).rfind("pathfiletype", 0) != 0)
    Fail(name, 1, "not a TRC file (line 1 does not start with PathFileType)");
  if (lines.size() < 5)
    Fail(
        name, lines.size(),
        "TRC preamble needs 5 lines, file has " + std::to_string(lines.size()));
  // Lines 2 and 3: keys and their values.
  const std::vector<std::string> keys = Fields(lines[1]);
  const std::vector<std::string> values = Fields(lines[2]);
  std::map<std::string, std::string> header;
  for (std::size_t k = 0; k < keys.size() && k < values.size(); ++k)
    header[Lower(Trim(keys[k]))] = Trim(values[k]);
  auto number = [&](const char* key) -> std::optional<double> {
    auto it = header.find(key);
    if (it == header.end()) return std::nullopt;
    return ParseNumber(it->second);
  };

  // Line 4: Frame#, Time, then one label per marker (over its X column).
  std::vector<std::string> label_fields = Fields(lines[3]);
  std::vector<std::string> labels;
  for (std::size_t k = 2; k < label_fields.size(); ++k) {
    std::string l = Trim(label_fields[k]);
    if (!l.empty()) labels.push_back(l);
  }
  const auto num_markers_decl = number("nummarkers");
  if (num_markers_decl && *num_markers_decl != labels.size()) {
    warn("NumMarkers = " + header["nummarkers"] + " but line 4 has " +
         std::to_string(labels.size()) + " labels");
  }
  if (labels.empty()) Fail(name, 4, "no marker labels on line 4");
  if (internal::MakeUnique(&labels)) warn("duplicate labels renamed");

  double to_mm = 1.0;
  std::string units = header.count("units") ? header["units"] : "mm";
  if (auto f = internal::UnitToMm(units)) {
    to_mm = *f;
  } else {
    warn("unknown Units '" + units + "'; positions left as stored");
  }

  // Data rows from line 6 on (line 5 holds X1 Y1 Z1...), blank lines
  // skipped.
  std::vector<std::size_t> rows;
  for (std::size_t i = 5; i < lines.size(); ++i) {
    if (!Trim(lines[i]).empty()) rows.push_back(i);
  }
  MarkerSequence seq;
  seq.labels = labels;
  const int m = static_cast<int>(labels.size());
  // Each stored sample takes at least three separators, so a table larger
  // than this is a lie of the label row; refuse before allocating.
  if (static_cast<double>(rows.size()) * m >
      std::max(double(1 << 20), 2.0 * text.size())) {
    Fail(name, 4,
         std::to_string(m) + " labels × " + std::to_string(rows.size()) +
             " rows is more than the file can hold");
  }
  seq.Allocate(static_cast<int>(rows.size()));
  std::vector<double> times;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t line_no = rows[r] + 1;
    const std::vector<std::string> f = Fields(lines[rows[r]]);
    auto frame = ParseNumber(f[0]);
    if (!frame) Fail(name, line_no, "Frame# '" + f[0] + "' is not a number");
    if (r == 0)
      seq.first_frame = static_cast<std::int64_t>(std::llround(*frame));
    if (f.size() > 1) {
      if (auto t = ParseNumber(f[1])) times.push_back(*t);
    }
    for (int k = 0; k < m; ++k) {
      double xyz[3] = {0, 0, 0};
      bool ok = true;
      for (int c = 0; c < 3; ++c) {
        const std::size_t col = 2 + 3 * static_cast<std::size_t>(k) + c;
        if (col >= f.size() || Trim(f[col]).empty()) {
          ok = false;
          continue;
        }
        auto v = ParseNumber(f[col]);
        if (!v) {
          Fail(name, line_no,
               "column " + std::to_string(col + 1) + " ('" + f[col] +
                   "') is not a number");
        }
        xyz[c] = *v * to_mm;
        if (!std::isfinite(xyz[c])) ok = false;
      }
      if (ok)
        seq.SetPosition(static_cast<int>(r), MarkerId(k),
                        Vec3(xyz[0], xyz[1], xyz[2]));
    }
    // Residuals are unknown in TRC; valid samples get 0.
    for (int k = 0; k < m; ++k)
      if (seq.valid(r, k)) seq.residuals(r, k) = 0.0f;
  }
  const auto num_frames_decl = number("numframes");
  if (num_frames_decl && *num_frames_decl != rows.size()) {
    warn("NumFrames = " + header["numframes"] + " but the table has " +
         std::to_string(rows.size()) + " rows");
  }
  if (options.frame_rate > 0) {
    seq.frame_rate = options.frame_rate;
  } else if (auto rate = number("datarate"); rate && *rate > 0) {
    seq.frame_rate = *rate;
  } else if (times.size() >= 2 && times.back() > times.front()) {
    seq.frame_rate = (times.size() - 1) / (times.back() - times.front());
  } else {
    warn("no frame rate (DataRate missing)");
  }
  seq.metadata["format"] = "trc";
  seq.metadata["units"] = units;
  for (const std::string& w : local_warnings) LogWarning(w);
  if (warnings)
    warnings->insert(warnings->end(), local_warnings.begin(),
                     local_warnings.end());
  return seq;
}

MarkerSequence ReadTrc(const std::filesystem::path& path,
                       const TrcReadOptions& options,
                       std::vector<std::string>* warnings) {
  const std::string text = ReadFileToString(path);
  return ParseTrc(text, path.string(), options, warnings);
}

std::string EncodeTrc(const MarkerSequence& seq, const std::string& file_name) {
  std::string why;
  if (!seq.Check(&why))
    throw InvalidInputError("cannot write TRC: invalid marker sequence: " +
                            why);
  const int m = seq.num_markers();
  const int n = seq.num_frames();
  for (const std::string& l : seq.labels) {
    if (l.find_first_of("\t\r\n") != std::string::npos || Trim(l) != l ||
        l.empty())
      throw InvalidInputError("cannot write TRC: label '" + l +
                              "' is empty or holds tabs, line breaks or "
                              "surrounding blanks");
  }
  std::string out;
  const std::string rate = FormatNumber(seq.frame_rate);
  out += "PathFileType\t4\t(X/Y/Z)\t" + file_name + "\n";
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
      "OrigDataStartFrame\tOrigNumFrames\n";
  out += rate + "\t" + rate + "\t" + std::to_string(n) + "\t" +
         std::to_string(m) + "\tmm\t" + rate + "\t" +
         std::to_string(seq.first_frame) + "\t" + std::to_string(n) + "\n";
  out += "Frame#\tTime";
  for (const std::string& l : seq.labels) out += "\t" + l + "\t\t";
  out += "\n\t";
  for (int k = 1; k <= m; ++k) {
    const std::string i = std::to_string(k);
    out += "\tX" + i + "\tY" + i + "\tZ" + i;
  }
  out += "\n\n";
  internal::AppendMarkerRows(seq, '\t', &out);
  return out;
}

void WriteTrc(const std::filesystem::path& path, const MarkerSequence& seq) {
  const std::string text = EncodeTrc(seq, path.filename().string());
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; });
}

}  // namespace exclone::capture
