// CSV marker tables: header-driven reader (one-row `<label>_x` headers,
// Vicon-style two-row headers, OptiTrack Motive exports) and our own writer.
#include "exclone/capture/csv.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <algorithm>
#include <cmath>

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

struct MarkerColumns {
  std::string label;
  std::size_t x = 0;  // column of x; y and z follow
};

// "<base>_x" / ".x" / " x" / ":x" (any case) → base and axis 0..2.
bool SplitAxis(const std::string& name, std::string* base, int* axis) {
  if (name.size() < 3) return false;
  const char a =
      static_cast<char>(std::tolower(static_cast<unsigned char>(name.back())));
  const char sep = name[name.size() - 2];
  if (a < 'x' || a > 'z') return false;
  if (sep != '_' && sep != '.' && sep != ' ' && sep != ':') return false;
  *base = Trim(name.substr(0, name.size() - 2));
  *axis = a - 'x';
  return !base->empty();
}

std::vector<MarkerColumns> OneRowMarkers(const std::vector<std::string>& h) {
  std::vector<MarkerColumns> out;
  for (std::size_t j = 0; j + 2 < h.size(); ++j) {
    std::string b0, b1, b2;
    int a0, a1, a2;
    if (SplitAxis(h[j], &b0, &a0) && a0 == 0 && SplitAxis(h[j + 1], &b1, &a1) &&
        a1 == 1 && SplitAxis(h[j + 2], &b2, &a2) && a2 == 2 && b0 == b1 &&
        b1 == b2) {
      out.push_back({b0, j});
      j += 2;
    }
  }
  return out;
}

std::vector<MarkerColumns> TwoRowMarkers(const std::vector<std::string>& h,
                                         const std::vector<std::string>& c) {
  std::vector<MarkerColumns> out;
  std::string current;
  for (std::size_t j = 0; j < c.size(); ++j) {
    if (j < h.size() && !h[j].empty()) current = h[j];
    if (j + 2 < c.size() && Lower(c[j]) == "x" && Lower(c[j + 1]) == "y" &&
        Lower(c[j + 2]) == "z") {
      std::string label = j < h.size() && !h[j].empty() ? h[j] : current;
      if (label.empty()) label = "marker" + std::to_string(out.size() + 1);
      out.push_back({label, j});
      j += 2;
    }
  }
  return out;
}

bool IsFrameName(const std::string& s) {
  const std::string l = Lower(s);
  return l == "frame" || l == "frame#" || l == "frames" ||
         l == "frame number" || l == "frame_number";
}
bool IsTimeName(const std::string& s) {
  const std::string l = Lower(s);
  return l == "time" || l == "time (s)" || l == "time(s)" || l == "t" ||
         l == "seconds" || l == "time_s" || l == "time (seconds)";
}

// The most frequent of ',', ';' and tab outside double quotes (a quoted
// label may hold the others).
char DetectSeparator(std::string_view line) {
  std::size_t commas = 0, semis = 0, tabs = 0;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    commas += c == ',';
    semis += c == ';';
    tabs += c == '\t';
  }
  if (semis > commas && semis >= tabs) return ';';
  if (tabs > commas && tabs > semis) return '\t';
  return ',';
}

std::vector<std::string> TrimmedFields(std::string_view line, char sep) {
  std::vector<std::string> f = internal::SplitFields(line, sep, true);
  for (std::string& s : f) s = Trim(s);
  return f;
}

// Snaps a rate derived from a time column to 6 decimals when it is that
// close, so 100 Hz written as times k/100 reads back as exactly 100.
double SnapRate(double r) {
  const double s = std::round(r * 1e6) / 1e6;
  return std::abs(s - r) <= 1e-9 * std::abs(r) ? s : r;
}

// OptiTrack Motive's CSV export (format versions 1.1x–1.25):
//   Format Version,1.23,Take Name,…,Export Frame Rate,120.000000,…,Length Units,Millimeters,…
//   <blank>
//   [,]Type,…,Marker,Marker,Marker,Rigid Body,…     (the row names "Type",
//   [,]Name,…,Face:Chin,Face:Chin,Face:Chin,…        "Name", "ID", "Parent"
//   [,]ID,…                                           in column 0 or 1, or
//   [[,]Parent,…]                                     no names: this order)
//   ,,Position,Position,Position,Rotation,…
//   Frame,Time (Seconds)[,TimeCode],X,Y,Z,X,Y,Z,W,…
// Every cell lines up with the axis row. Markers are the X,Y,Z triples under
// "Position" of type "Marker" (labelled and "Unlabeled N"); rigid-body and
// bone pivots are not markers, and "Rigid Body Marker" / "Bone Marker"
// columns (the solved positions of the same physical markers, often under
// the same names) are used only when the file has no "Marker" column.
struct MotiveHeader {
  std::vector<MarkerColumns> markers;
  std::vector<std::string> names;  // the axis row: Frame, Time (Seconds), X…
  std::size_t data_begin = 0;
  std::string units;  // "Millimeters", …
  double rate = 0;
  std::string version;
};

// Lines from `i` (the "Format Version" line) on; false when this is not a
// Motive file. Throws IoError for a Motive file without its axis row.
bool ReadMotiveHeader(const std::vector<std::string_view>& lines, std::size_t i,
                      char sep, const std::string& name, MotiveHeader* out) {
  const std::vector<std::string> meta = TrimmedFields(lines[i], sep);
  if (meta.size() < 2 || Lower(meta[0]) != "format version") return false;
  out->version = meta[1];
  double capture_rate = 0, export_rate = 0;
  for (std::size_t k = 0; k + 1 < meta.size(); k += 2) {
    const std::string key = Lower(meta[k]);
    if (key == "length units") out->units = meta[k + 1];
    if (key == "capture frame rate") capture_rate = ParseNumber(meta[k + 1]).value_or(0);
    if (key == "export frame rate") export_rate = ParseNumber(meta[k + 1]).value_or(0);
  }
  out->rate = export_rate > 0 ? export_rate : capture_rate;
  // The header rows up to the axis row ("Frame" in column 0).
  std::vector<std::vector<std::string>> rows;
  std::size_t axis_line = std::string::npos;
  for (std::size_t r = i + 1; r < lines.size() && rows.size() < 8; ++r) {
    if (Trim(lines[r]).empty()) continue;
    std::vector<std::string> f = TrimmedFields(lines[r], sep);
    if (!f.empty() && IsFrameName(f[0])) {
      axis_line = r;
      out->names = std::move(f);
      break;
    }
    rows.push_back(std::move(f));
  }
  if (axis_line == std::string::npos || rows.empty()) {
    Fail(name, i + 1,
         "OptiTrack Motive CSV (format version " + out->version +
             ") without its 'Frame,Time,X,Y,Z…' axis row within 8 rows of the header");
  }
  out->data_begin = axis_line + 1;
  // Which row is which: by the name in column 0 or 1, else by order.
  const std::vector<std::string>* type = nullptr;
  const std::vector<std::string>* label = nullptr;
  const std::vector<std::string>& component = rows.back();
  auto row_name = [](const std::vector<std::string>& f) {
    for (std::size_t c = 0; c < 2 && c < f.size(); ++c) {
      const std::string l = Lower(f[c]);
      if (l == "type" || l == "name" || l == "id" || l == "parent") return l;
    }
    return std::string();
  };
  bool named = false;
  for (const auto& f : rows) {
    const std::string n = row_name(f);
    if (n == "type") type = &f;
    if (n == "name") label = &f;
    named = named || !n.empty();
  }
  if (!named && rows.size() >= 3) {
    type = &rows[0];
    label = &rows[1];
  }
  auto carried = [](const std::vector<std::string>* f, std::size_t j) {
    // Some exports name a triple in its first column only.
    if (!f || f->empty()) return std::string();
    for (std::size_t c = std::min(j, f->size() - 1) + 1; c-- > 0;) {
      if (!(*f)[c].empty()) return (*f)[c];
    }
    return std::string();
  };
  const std::vector<std::string>& axes = out->names;
  for (int pass = 0; pass < 2 && out->markers.empty(); ++pass) {
    for (std::size_t j = 2; j + 2 < axes.size(); ++j) {
      if (!(Lower(axes[j]) == "x" && Lower(axes[j + 1]) == "y" && Lower(axes[j + 2]) == "z"))
        continue;
      if (j >= component.size() || Lower(component[j]) != "position") continue;
      const std::string t = Lower(carried(type, j));
      const bool marker = !type || t == "marker";
      const bool solved_marker = t == "rigid body marker" || t == "bone marker";
      if (pass == 0 ? marker : solved_marker) {
        std::string l = carried(label, j);
        if (l.empty()) l = "marker" + std::to_string(out->markers.size() + 1);
        out->markers.push_back({l, j});
        j += 2;
      }
    }
  }
  if (out->markers.empty()) {
    Fail(name, axis_line + 1,
         "OptiTrack Motive CSV (format version " + out->version +
             ") with no marker position columns (only rigid bodies, bones or "
             "rotations); export it with markers");
  }
  return true;
}

}  // namespace

bool CsvReadOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (separator == '"' || separator == '\n' || separator == '\r')
    return fail("separator cannot be a quote or a line break");
  if (!units.empty() && !internal::UnitToMm(units))
    return fail("unknown units '" + units + "' (mm, cm, dm, m, in, ft)");
  if (!(scale_to_mm >= 0) || !std::isfinite(scale_to_mm))
    return fail("scale_to_mm must be >= 0");
  if (!(frame_rate >= 0) || !std::isfinite(frame_rate))
    return fail("frame_rate must be >= 0");
  return true;
}

MarkerSequence ParseCsv(std::string_view text,
                        const std::string& name,
                        const CsvReadOptions& options,
                        std::vector<std::string>* warnings) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("CSV options: " + why);
  std::vector<std::string> local_warnings;
  auto warn = [&](const std::string& w) {
    local_warnings.push_back(name + ": " + w);
  };
  const std::vector<std::string_view> lines = internal::SplitLines(text);
  std::size_t i = 0;
  auto skip_blank = [&] {
    while (i < lines.size() && Trim(lines[i]).empty()) ++i;
  };
  skip_blank();
  if (i >= lines.size()) Fail(name, 1, "empty file");
  // Vicon Nexus export: "Trajectories", then the frame rate; a "Devices"
  // section (analog data) may come first, and "Model Outputs", "Segments"
  // or "Joints" sections after it, each ended by a blank line.
  double file_rate = 0.0;
  bool nexus_sections = false;
  {
    const char sep0 =
        options.separator ? options.separator : DetectSeparator(lines[i]);
    std::vector<std::string> f = TrimmedFields(lines[i], sep0);
    if (!f.empty() && Lower(f[0]) == "devices") {
      const std::size_t devices_line = i;
      while (i < lines.size()) {
        f = TrimmedFields(lines[i], sep0);
        if (!f.empty() && Lower(f[0]) == "trajectories") break;
        ++i;
      }
      if (i >= lines.size()) {
        Fail(name, devices_line + 1,
             "Vicon Nexus export with a Devices section but no Trajectories "
             "section (no marker data)");
      }
    }
    if (!f.empty() && Lower(f[0]) == "trajectories") {
      nexus_sections = true;
      ++i;
      skip_blank();
      if (i < lines.size()) {
        const std::vector<std::string> r = TrimmedFields(lines[i], sep0);
        if (!r.empty()) {
          if (auto v = ParseNumber(r[0])) {
            file_rate = *v;
            ++i;
            skip_blank();
          }
        }
      }
    }
  }
  if (i >= lines.size()) Fail(name, i, "no header row");
  const char sep =
      options.separator ? options.separator : DetectSeparator(lines[i]);
  const std::size_t header_line = i;
  const std::vector<std::string> header = TrimmedFields(lines[i], sep);
  std::vector<MarkerColumns> markers = OneRowMarkers(header);
  std::vector<std::string> names = header;  // for frame/time columns
  std::size_t data_begin = i + 1;
  std::string file_units;
  std::string layout;
  MotiveHeader motive;
  if (markers.empty() && ReadMotiveHeader(lines, i, sep, name, &motive)) {
    markers = motive.markers;
    names = motive.names;
    data_begin = motive.data_begin;
    file_units = motive.units;
    file_rate = motive.rate;
    layout = "optitrack-motive " + motive.version;
  }
  if (markers.empty() && i + 1 < lines.size()) {
    const std::vector<std::string> comp = TrimmedFields(lines[i + 1], sep);
    markers = TwoRowMarkers(header, comp);
    if (!markers.empty()) {
      // Frame/Time names may sit on either header row.
      names.resize(std::max(names.size(), comp.size()));
      for (std::size_t j = 0; j < comp.size(); ++j)
        if (names[j].empty() || IsFrameName(comp[j]) || IsTimeName(comp[j]))
          names[j] = comp[j];
      data_begin = i + 2;
      // Optional units row ("mm" under each coordinate).
      std::size_t u = data_begin;
      while (u < lines.size() && Trim(lines[u]).empty()) ++u;
      if (u < lines.size()) {
        const std::vector<std::string> row = TrimmedFields(lines[u], sep);
        const std::size_t x = markers[0].x;
        if (x < row.size() && !row[x].empty() && !ParseNumber(row[x])) {
          file_units = row[x];
          data_begin = u + 1;
        }
      }
    }
  }
  if (markers.empty()) {
    Fail(name, header_line + 1,
         "no marker columns (expected <label>_x,<label>_y,<label>_z or a "
         "two-row label / X,Y,Z header)");
  }
  std::vector<std::string> labels;
  for (const MarkerColumns& mc : markers) labels.push_back(mc.label);
  if (internal::MakeUnique(&labels)) warn("duplicate labels renamed");

  std::size_t frame_col = std::string::npos, time_col = std::string::npos;
  for (std::size_t j = 0; j < names.size(); ++j) {
    if (frame_col == std::string::npos && IsFrameName(names[j])) frame_col = j;
    if (time_col == std::string::npos && IsTimeName(names[j])) time_col = j;
  }

  double to_mm = 1.0;
  std::string units = "mm";
  if (options.scale_to_mm > 0) {
    to_mm = options.scale_to_mm;
    units = "scale " + FormatNumber(options.scale_to_mm);
  } else if (!options.units.empty()) {
    to_mm = *internal::UnitToMm(options.units);
    units = options.units;
  } else if (!file_units.empty()) {
    if (auto f = internal::UnitToMm(file_units)) {
      to_mm = *f;
      units = file_units;
    } else {
      warn("unknown units '" + file_units + "'; values left as stored");
      units = file_units;
    }
  }

  std::vector<std::size_t> rows;
  for (std::size_t r = data_begin; r < lines.size(); ++r) {
    if (!Trim(lines[r]).empty()) {
      rows.push_back(r);
    } else if (nexus_sections && !rows.empty()) {
      break;  // the next section (Model Outputs, Segments, …) is not markers
    }
  }
  const int m = static_cast<int>(labels.size());
  if (static_cast<double>(rows.size()) * m >
      std::max(double(1 << 20), 2.0 * text.size())) {
    Fail(name, header_line + 1,
         std::to_string(m) + " markers × " + std::to_string(rows.size()) +
             " rows is more than the file can hold");
  }
  std::vector<std::string> missing;
  for (const std::string& t : options.missing_tokens)
    missing.push_back(Lower(Trim(t)));
  auto is_missing = [&](const std::string& cell) {
    if (cell.empty()) return true;
    const std::string l = Lower(cell);
    return std::find(missing.begin(), missing.end(), l) != missing.end();
  };

  MarkerSequence seq;
  seq.labels = labels;
  seq.Allocate(static_cast<int>(rows.size()));
  double t_first = 0, t_last = 0;
  std::int64_t f_first = 0, f_last = 0;
  bool have_times = time_col != std::string::npos && !rows.empty();
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t line_no = rows[r] + 1;
    const std::vector<std::string> f = TrimmedFields(lines[rows[r]], sep);
    auto cell_number = [&](std::size_t col) -> std::optional<double> {
      auto v = ParseNumber(f[col]);
      if (!v) {
        Fail(name, line_no,
             "column " + std::to_string(col + 1) + ": '" + f[col] +
                 "' is neither a number nor a missing value");
      }
      return v;
    };
    if (frame_col < f.size() && !f[frame_col].empty()) {
      const double fr = *cell_number(frame_col);
      const std::int64_t fi =
          std::isfinite(fr) && std::abs(fr) < 9e15 ? std::llround(fr) : 0;
      if (r == 0) f_first = fi;
      f_last = fi;
    }
    if (have_times) {
      if (time_col < f.size() && !f[time_col].empty()) {
        const double t = *cell_number(time_col);
        if (r == 0) t_first = t;
        t_last = t;
      } else {
        have_times = false;
      }
    }
    for (int k = 0; k < m; ++k) {
      double xyz[3] = {0, 0, 0};
      bool ok = true;
      for (int c = 0; c < 3; ++c) {
        const std::size_t col = markers[k].x + c;
        if (col >= f.size() || is_missing(f[col])) {
          ok = false;
          continue;
        }
        xyz[c] = *cell_number(col) * to_mm;
        if (!std::isfinite(xyz[c])) ok = false;
      }
      if (ok) {
        seq.SetPosition(static_cast<int>(r), MarkerId(k),
                        Vec3(xyz[0], xyz[1], xyz[2]));
        seq.residuals(r, k) = 0.0f;
      }
    }
  }
  seq.first_frame =
      frame_col != std::string::npos && !rows.empty() ? f_first : 1;
  if (frame_col != std::string::npos && rows.size() > 1 &&
      f_last - f_first + 1 != static_cast<std::int64_t>(rows.size())) {
    warn("frame numbers " + std::to_string(f_first) + ".." +
         std::to_string(f_last) + " do not match the " +
         std::to_string(rows.size()) +
         " rows; rows are taken as "
         "consecutive frames");
  }
  if (options.frame_rate > 0) {
    seq.frame_rate = options.frame_rate;
  } else if (file_rate > 0 && std::isfinite(file_rate)) {
    seq.frame_rate = file_rate;
  } else if (have_times && rows.size() > 1 && t_last > t_first &&
             std::isfinite(t_last - t_first)) {
    seq.frame_rate = SnapRate((rows.size() - 1) / (t_last - t_first));
  } else {
    warn(
        "frame rate unknown (no rate line or time column); set "
        "CsvReadOptions::frame_rate");
  }
  seq.metadata["format"] = "csv";
  if (!layout.empty()) seq.metadata["csv_layout"] = layout;
  seq.metadata["units"] = units;
  for (const std::string& w : local_warnings) LogWarning(w);
  if (warnings)
    warnings->insert(warnings->end(), local_warnings.begin(),
                     local_warnings.end());
  return seq;
}

MarkerSequence ReadCsv(const std::filesystem::path& path,
                       const CsvReadOptions& options,
                       std::vector<std::string>* warnings) {
  const std::string text = ReadFileToString(path);
  return ParseCsv(text, path.string(), options, warnings);
}

namespace {
std::string QuoteIfNeeded(const std::string& s) {
  // ';' and tab too: the reader detects the separator from the header.
  if (s.find_first_of(",;\t\"\r\n") == std::string::npos && Trim(s) == s) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}
}  // namespace

std::string EncodeCsv(const MarkerSequence& seq) {
  std::string why;
  if (!seq.Check(&why))
    throw InvalidInputError("cannot write CSV: invalid marker sequence: " +
                            why);
  for (const std::string& l : seq.labels) {
    if (l.find_first_of("\r\n") != std::string::npos || Trim(l) != l ||
        l.empty())
      throw InvalidInputError("cannot write CSV: label '" + l +
                              "' is empty, holds line breaks or surrounding "
                              "blanks");
  }
  std::string out = "frame,time";
  for (const std::string& l : seq.labels) {
    for (const char* axis : {"_x", "_y", "_z"})
      out += "," + QuoteIfNeeded(l + axis);
  }
  out += '\n';
  internal::AppendMarkerRows(seq, ',', &out);
  return out;
}

void WriteCsv(const std::filesystem::path& path, const MarkerSequence& seq) {
  const std::string text = EncodeCsv(seq);
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; });
}

}  // namespace exclone::capture
