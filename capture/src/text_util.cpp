#include "text_util.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <set>

namespace exclone::capture::internal {

std::vector<std::string_view> SplitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (end == text.size() && line.empty()) break;
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

std::vector<std::string> SplitFields(std::string_view line,
                                     char sep,
                                     bool quotes) {
  std::vector<std::string> out;
  std::string cur;
  bool in_quotes = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quotes && in_quotes) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur.push_back('"');
          ++i;
        } else {
          in_quotes = false;
        }
      } else {
        cur.push_back(c);
      }
    } else if (quotes && c == '"') {
      in_quotes = true;
    } else if (c == sep) {
      out.push_back(std::move(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  out.push_back(std::move(cur));
  return out;
}

std::vector<std::string> SplitBlanks(std::string_view line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.emplace_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string Trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::optional<double> ParseNumber(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  if (b < e && s[b] == '+') ++b;
  if (b == e) return std::nullopt;
  double v = 0;
  const auto r = std::from_chars(s.data() + b, s.data() + e, v);
  if (r.ec != std::errc() || r.ptr != s.data() + e) return std::nullopt;
  return v;
}

std::string FormatNumber(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::optional<double> UnitToMm(std::string_view unit) {
  const std::string u = Lower(Trim(unit));
  if (u == "mm" || u == "millimeters" || u == "millimetres") return 1.0;
  if (u == "cm" || u == "centimeters" || u == "centimetres") return 10.0;
  if (u == "dm") return 100.0;
  if (u == "m" || u == "meters" || u == "metres") return 1000.0;
  if (u == "in" || u == "inch" || u == "inches") return 25.4;
  if (u == "ft" || u == "feet") return 304.8;
  return std::nullopt;
}

bool MakeUnique(std::vector<std::string>* labels) {
  // Fast path without allocating a node per label (files may declare 65535
  // points): sort indices and look for equal neighbours.
  std::vector<std::uint32_t> order(labels->size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = static_cast<std::uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return (*labels)[a] < (*labels)[b];
  });
  bool duplicates = false;
  for (std::size_t i = 1; i < order.size() && !duplicates; ++i)
    duplicates = (*labels)[order[i]] == (*labels)[order[i - 1]];
  if (!duplicates) return false;
  std::set<std::string> seen;
  for (std::string& l : *labels) {
    std::string name = l;
    for (int k = 2; seen.count(name); ++k) name = l + "_" + std::to_string(k);
    seen.insert(name);
    l = name;
  }
  return true;
}

void AppendMarkerRows(const MarkerSequence& seq, char sep, std::string* out) {
  const int m = seq.num_markers();
  for (int f = 0; f < seq.num_frames(); ++f) {
    *out += std::to_string(seq.first_frame + f);
    *out += sep;
    *out += FormatNumber(seq.Time(f));
    for (int k = 0; k < m; ++k) {
      for (int c = 0; c < 3; ++c) {
        *out += sep;
        if (seq.valid(f, k)) *out += FormatNumber(seq.positions(f, 3 * k + c));
      }
    }
    *out += '\n';
  }
}

}  // namespace exclone::capture::internal
