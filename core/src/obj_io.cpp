// Wavefront OBJ reader and writer.
//
// The reader works on the whole file in memory: lines are found with memchr
// and numbers parsed with std::from_chars, so the 1 MB ICT neutral parses in
// a few milliseconds (benchmarks/mesh_io_benchmark.cpp). Vertex identity is
// kept: the i-th `v` line is vertex i; `vt`/`vn` are only counted so the
// corner indices that refer to them can be checked.
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <cstring>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "io_util.h"

namespace exclone {
namespace {

using io_detail::IsBlank;
using io_detail::ParseDouble;
using io_detail::ParseInt;
using io_detail::Quote;

// Splits off the next whitespace-separated token of `*rest`.
std::string_view NextToken(std::string_view* rest) {
  std::size_t i = 0;
  while (i < rest->size() && IsBlank((*rest)[i])) ++i;
  std::size_t j = i;
  while (j < rest->size() && !IsBlank((*rest)[j])) ++j;
  const std::string_view token = rest->substr(i, j - i);
  rest->remove_prefix(j);
  return token;
}

// One kind of element a face corner can refer to (v, vt or vn), with the
// bookkeeping for indices that point past the elements seen so far: OBJ
// allows positive indices to refer forward, so they are checked at the end.
struct IndexSpace {
  const char* what;
  long long count = 0;
  long long max_forward = 0;  // largest 1-based index beyond count at use
  int max_forward_line = 0;
};

class ObjParser {
 public:
  ObjParser(std::string_view data, std::string name, bool positions_only)
      : data_(data), name_(std::move(name)), positions_only_(positions_only) {}

  void Run();

  Vertices positions;  // #V×3 (rows counted before parsing)
  std::vector<int> offsets{0};
  std::vector<int> indices;

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    throw IoError(name_ + ":" + std::to_string(line_) + ": " + what);
  }
  void Statement(std::string_view line);
  void ParseVertex(std::string_view rest);
  void ParseFace(std::string_view rest);
  // Resolves a 1-based (or negative, relative) index token into 0-based.
  long long Resolve(std::string_view token, IndexSpace* space);
  void CheckForwardReferences(const IndexSpace& space) const;

  std::string_view data_;
  std::string name_;
  bool positions_only_;
  int line_ = 0;  // line where the current statement starts
  IndexSpace v_{"vertex"};
  IndexSpace vt_{"texture coordinate"};
  IndexSpace vn_{"normal"};
  std::vector<int> corners_;
};

// Counts `v` and `f` statements so the outputs are allocated once at their
// final size: fresh allocations, not parsing, dominate the read time on
// machines where page faults are slow (virtual machines).
void CountStatements(std::string_view data,
                     Eigen::Index* num_v,
                     std::size_t* num_f) {
  *num_v = 0;
  *num_f = 0;
  const char* p = data.data();
  const char* const end = p + data.size();
  while (p < end) {
    while (p < end && (*p == ' ' || *p == '\t')) ++p;
    if (end - p >= 2 && IsBlank(p[1])) {
      *num_v += p[0] == 'v';
      *num_f += p[0] == 'f';
    }
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
    p = nl ? static_cast<const char*>(nl) + 1 : end;
  }
}

void ObjParser::Run() {
  Eigen::Index num_v;
  std::size_t num_f;
  CountStatements(data_, &num_v, &num_f);
  positions.resize(num_v, 3);
  if (!positions_only_) {
    offsets.reserve(num_f + 1);
    indices.reserve(4 * num_f);  // exact for quad meshes
  }
  const char* p = data_.data();
  const char* const end = p + data_.size();
  int line_no = 0;
  std::string joined;  // a statement continued over several lines
  // Reads the next physical line without its '\n' / "\r\n".
  auto next_line = [&]() {
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
    const char* line_end = nl ? static_cast<const char*>(nl) : end;
    std::string_view line(p, static_cast<std::size_t>(line_end - p));
    p = nl ? line_end + 1 : end;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  };
  while (p < end) {
    std::string_view line = next_line();
    line_ = line_no;
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string_view::npos || line[first] == '#') continue;
    if (line.back() == '\\') {
      // A trailing backslash joins the next line (the OBJ spec's line
      // continuation); errors still name the line the statement starts on.
      joined.assign(line.data(), line.size() - 1);
      while (p < end) {
        const std::string_view more = next_line();
        joined += ' ';
        if (!more.empty() && more.back() == '\\') {
          joined.append(more.data(), more.size() - 1);
        } else {
          joined.append(more.data(), more.size());
          break;
        }
      }
      line = joined;
    }
    Statement(line);
  }
  // The count is off only if a continuation line starts with "v ".
  positions.conservativeResize(v_.count, 3);
  CheckForwardReferences(v_);
  CheckForwardReferences(vt_);
  CheckForwardReferences(vn_);
}

void ObjParser::Statement(std::string_view line) {
  std::string_view rest = line;
  const std::string_view keyword = NextToken(&rest);
  if (keyword == "v") {
    ParseVertex(rest);
  } else if (positions_only_) {
    return;  // blendshape files: only `v` lines matter
  } else if (keyword == "f") {
    ParseFace(rest);
  } else if (keyword == "vt") {
    ++vt_.count;
  } else if (keyword == "vn") {
    ++vn_.count;
  }
  // o, g, s, usemtl, mtllib, l, p and unknown statements are ignored.
}

void ObjParser::ParseVertex(std::string_view rest) {
  if (v_.count >= positions.rows()) {
    positions.conservativeResize(2 * v_.count + 1, 3);
  }
  for (int k = 0; k < 3; ++k) {
    const std::string_view token = NextToken(&rest);
    if (token.empty()) {
      Fail("'v' needs 3 coordinates, found " + std::to_string(k));
    }
    double value;
    if (!ParseDouble(token, &value)) {
      Fail("bad coordinate " + Quote(token) + " (not a finite number)");
    }
    positions(v_.count, k) = value;
  }
  // An optional w and vertex colours may follow; they are not used.
  ++v_.count;
}

long long ObjParser::Resolve(std::string_view token, IndexSpace* space) {
  long long index;
  if (!ParseInt(token, &index)) {
    Fail("bad " + std::string(space->what) + " index " + Quote(token));
  }
  if (index == 0) {
    Fail(std::string(space->what) + " index 0 (OBJ indices start at 1)");
  }
  if (index < 0) {
    const long long resolved = space->count + index;
    if (resolved < 0) {
      Fail("relative " + std::string(space->what) + " index " +
           std::to_string(index) + " reaches before the first one (" +
           std::to_string(space->count) + " so far)");
    }
    return resolved;
  }
  if (index > space->count && index > space->max_forward) {
    space->max_forward = index;
    space->max_forward_line = line_;
  }
  return index - 1;
}

void ObjParser::CheckForwardReferences(const IndexSpace& space) const {
  if (space.max_forward > space.count) {
    throw IoError(name_ + ":" + std::to_string(space.max_forward_line) + ": " +
                  space.what + " index " + std::to_string(space.max_forward) +
                  " out of range (the file has " + std::to_string(space.count) +
                  ")");
  }
}

void ObjParser::ParseFace(std::string_view rest) {
  corners_.clear();
  while (true) {
    const std::string_view token = NextToken(&rest);
    if (token.empty()) break;
    // v, v/vt, v//vn or v/vt/vn.
    const std::size_t s1 = token.find('/');
    const std::string_view v_part = token.substr(0, s1);
    if (s1 != std::string_view::npos) {
      const std::string_view after = token.substr(s1 + 1);
      const std::size_t s2 = after.find('/');
      const std::string_view vt_part = after.substr(0, s2);
      if (!vt_part.empty()) Resolve(vt_part, &vt_);
      if (s2 != std::string_view::npos) {
        const std::string_view vn_part = after.substr(s2 + 1);
        if (vn_part.find('/') != std::string_view::npos) {
          Fail("bad face corner " + Quote(token));
        }
        if (!vn_part.empty()) Resolve(vn_part, &vn_);
      }
    }
    if (v_part.empty()) Fail("face corner " + Quote(token) + " has no vertex");
    const long long v = Resolve(v_part, &v_);
    if (v > 2147483646) Fail("vertex index " + Quote(v_part) + " too large");
    corners_.push_back(static_cast<int>(v));
  }
  if (corners_.size() < 3) {
    Fail("face with " + std::to_string(corners_.size()) +
         " corners (at least 3 needed)");
  }
  // MeshTopology rejects polygons that repeat a vertex; catching it here
  // lets the message name the line.
  if (io_detail::HasRepeat(corners_.data(),
                           corners_.data() + corners_.size())) {
    Fail("face repeats a vertex");
  }
  indices.insert(indices.end(), corners_.begin(), corners_.end());
  offsets.push_back(static_cast<int>(indices.size()));
}

Mesh ParseObjBuffer(std::string_view data, const std::string& name) {
  ObjParser parser(data, name, /*positions_only=*/false);
  parser.Run();
  Mesh mesh;
  mesh.positions = std::move(parser.positions);
  const int n = static_cast<int>(mesh.positions.rows());
  try {
    mesh.topology =
        MeshTopology(n, std::move(parser.offsets), std::move(parser.indices));
  } catch (const InvalidInputError& e) {
    throw IoError(name + ": " + e.what());
  }
  return mesh;
}

}  // namespace

Mesh ReadObj(const std::filesystem::path& path) {
  const std::string data = ReadFileToString(path);
  return ParseObjBuffer(data, path.string());
}

Mesh ReadObj(std::istream& in, const std::string& name) {
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw IoError(name + ": read error");
  return ParseObjBuffer(buffer.str(), name);
}

Vertices ReadObjPositions(const std::filesystem::path& path,
                          int expected_vertices) {
  const std::string data = ReadFileToString(path);
  ObjParser parser(data, path.string(), /*positions_only=*/true);
  parser.Run();
  const long long n = parser.positions.rows();
  if (expected_vertices >= 0 && n != expected_vertices) {
    throw IoError(path.string() + ": has " + std::to_string(n) +
                  " vertices, expected " + std::to_string(expected_vertices));
  }
  return std::move(parser.positions);
}

void WriteObj(const std::filesystem::path& path,
              const MeshTopology& topology,
              const Vertices& positions,
              const ObjWriteOptions& options) {
  const bool faces = options.write_faces && !topology.empty();
  if (faces && positions.rows() != topology.num_vertices()) {
    throw InvalidInputError(
        path.string() + ": " + std::to_string(positions.rows()) +
        " positions for a topology of " +
        std::to_string(topology.num_vertices()) + " vertices");
  }
  WriteFileAtomically(
      path,
      [&](std::ostream& out) {
        // Text is built in a buffer and flushed in large chunks; non-finite
        // positions are found while writing (the atomic write then leaves
        // no file behind) rather than in a separate pass.
        constexpr std::size_t kFlushBytes = 1 << 20;
        std::string buf;
        buf.reserve(kFlushBytes + 256);
        auto flush_if_full = [&]() {
          if (buf.size() >= kFlushBytes) {
            out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
            buf.clear();
          }
        };
        std::istringstream header(options.header);
        for (std::string line; std::getline(header, line);) {
          buf += "# ";
          buf += line;
          buf += '\n';
        }
        for (Eigen::Index i = 0; i < positions.rows(); ++i) {
          buf += 'v';
          for (int k = 0; k < 3; ++k) {
            const double x = positions(i, k);
            if (!std::isfinite(x)) {
              throw InvalidInputError(path.string() + ": vertex " +
                                      std::to_string(i) +
                                      " has a non-finite coordinate");
            }
            buf += ' ';
            io_detail::AppendNumber(&buf, x, options.precision);
          }
          buf += '\n';
          flush_if_full();
        }
        if (faces) {
          for (int f = 0; f < topology.num_faces(); ++f) {
            buf += 'f';
            for (const int v : topology.FaceVertices(FaceId(f))) {
              buf += ' ';
              io_detail::AppendInt(&buf, v + 1LL);
            }
            buf += '\n';
            flush_if_full();
          }
        }
        out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
      },
      /*binary=*/true);
}

}  // namespace exclone
