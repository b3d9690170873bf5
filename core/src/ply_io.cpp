// Stanford PLY reader and writer (ascii, binary little and big endian).
//
// The reader parses the header, then walks every element in file order:
// `vertex` gives x, y, z (any numeric type), `face` gives the
// vertex_indices / vertex_index list (any count and index types); every
// other property and element is read past. Counts from the header are
// checked against the bytes left before anything is allocated, so a lying
// header cannot make us allocate more than the file justifies.
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <cstdint>
#include <cstring>
#include <limits>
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

enum class PlyType {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

bool ParsePlyType(std::string_view s, PlyType* t) {
  struct Name {
    const char* name;
    PlyType type;
  };
  static const Name kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},
      {"uchar", PlyType::kUint8},    {"uint8", PlyType::kUint8},
      {"short", PlyType::kInt16},    {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},
      {"int", PlyType::kInt32},      {"int32", PlyType::kInt32},
      {"uint", PlyType::kUint32},    {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32},
      {"double", PlyType::kFloat64}, {"float64", PlyType::kFloat64}};
  for (const Name& n : kNames) {
    if (s == n.name) {
      *t = n.type;
      return true;
    }
  }
  return false;
}

std::size_t SizeOf(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool IsInteger(PlyType t) {
  return t != PlyType::kFloat32 && t != PlyType::kFloat64;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
  int header_line = 0;
};

std::vector<std::string_view> SplitBlank(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !IsBlank(line[j])) ++j;
    if (j > i) tokens.push_back(line.substr(i, j - i));
    i = j;
  }
  return tokens;
}

class PlyReader {
 public:
  PlyReader(std::string_view data, std::string name)
      : data_(data), name_(std::move(name)) {}

  Mesh Read();

 private:
  [[noreturn]] void HeaderFail(int line, const std::string& what) const {
    throw IoError(name_ + ":" + std::to_string(line) + ": " + what);
  }
  // Where the body reader is: a line for ascii, a byte offset for binary.
  std::string Where() const {
    if (format_ == PlyFormat::kAscii) {
      return name_ + ":" + std::to_string(line_);
    }
    return name_ + ": byte " + std::to_string(pos_);
  }
  [[noreturn]] void BodyFail(const std::string& what) const {
    throw IoError(Where() + ": " + what);
  }
  std::string RowName(const PlyElement& e, long long row) const {
    return "element '" + e.name + "' row " + std::to_string(row);
  }

  void ParseHeader();
  void CheckCountFits(const PlyElement& e);
  void ReadElement(const PlyElement& e);
  double ReadScalar(PlyType type, const PlyElement& e, long long row);
  long long ReadInteger(PlyType type, const PlyElement& e, long long row);
  std::string_view NextAsciiToken(const PlyElement& e, long long row);

  std::string_view data_;
  std::string name_;
  PlyFormat format_ = PlyFormat::kAscii;
  bool swap_ = false;
  std::vector<PlyElement> elements_;
  std::size_t pos_ = 0;  // body read position in data_
  int line_ = 0;         // current line (ascii)
  int last_token_line_ = 0;
  long long num_vertices_ = -1;  // known once the vertex element is read

  Vertices positions_;
  std::vector<int> offsets_{0};
  std::vector<int> indices_;
  bool have_vertices_ = false;
};

void PlyReader::ParseHeader() {
  std::size_t p = 0;
  int line_no = 0;
  bool saw_format = false;
  while (true) {
    if (p >= data_.size()) {
      HeaderFail(line_no, "header ends without 'end_header'");
    }
    const std::size_t nl = data_.find('\n', p);
    if (nl == std::string_view::npos) {
      HeaderFail(line_no + 1, "header ends without 'end_header'");
    }
    std::string_view line = data_.substr(p, nl - p);
    p = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> t = SplitBlank(line);
    if (line_no == 1) {
      if (t.size() != 1 || t[0] != "ply") {
        HeaderFail(1, "not a PLY file (first line is not 'ply')");
      }
      continue;
    }
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") break;
    if (t[0] == "format") {
      if (t.size() != 3) HeaderFail(line_no, "bad format line");
      if (t[1] == "ascii") {
        format_ = PlyFormat::kAscii;
      } else if (t[1] == "binary_little_endian") {
        format_ = PlyFormat::kBinaryLittleEndian;
      } else if (t[1] == "binary_big_endian") {
        format_ = PlyFormat::kBinaryBigEndian;
      } else {
        HeaderFail(line_no, "unknown format " + Quote(t[1]));
      }
      if (t[2].substr(0, 1) != "1") {
        HeaderFail(line_no, "unsupported PLY version " + Quote(t[2]));
      }
      saw_format = true;
    } else if (t[0] == "element") {
      long long count;
      if (t.size() != 3 || !ParseInt(t[2], &count)) {
        HeaderFail(line_no, "bad element line");
      }
      if (count < 0) {
        HeaderFail(line_no, "negative count for element " + Quote(t[1]));
      }
      PlyElement e;
      e.name = std::string(t[1]);
      e.count = count;
      e.header_line = line_no;
      elements_.push_back(std::move(e));
    } else if (t[0] == "property") {
      if (elements_.empty()) {
        HeaderFail(line_no, "property before any element");
      }
      PlyProperty prop;
      if (t.size() == 5 && t[1] == "list") {
        prop.is_list = true;
        if (!ParsePlyType(t[2], &prop.count_type) ||
            !ParsePlyType(t[3], &prop.type)) {
          HeaderFail(line_no, "unknown list type in " + Quote(line));
        }
        if (!IsInteger(prop.count_type)) {
          HeaderFail(line_no, "list count type must be an integer type");
        }
        prop.name = std::string(t[4]);
      } else if (t.size() == 3) {
        if (!ParsePlyType(t[1], &prop.type)) {
          HeaderFail(line_no, "unknown property type " + Quote(t[1]));
        }
        prop.name = std::string(t[2]);
      } else {
        HeaderFail(line_no, "bad property line " + Quote(line));
      }
      elements_.back().properties.push_back(std::move(prop));
    } else {
      HeaderFail(line_no, "unknown header keyword " + Quote(t[0]));
    }
  }
  if (!saw_format) HeaderFail(line_no, "no 'format' line in the header");
  pos_ = p;
  line_ = line_no + 1;
  last_token_line_ = line_no;
  swap_ = format_ != PlyFormat::kAscii &&
          (format_ == PlyFormat::kBinaryLittleEndian) !=
              io_detail::HostIsLittleEndian();
}

// A row takes at least one byte per scalar (ascii: a digit; each separator
// adds more) or its fixed binary size; a list at least its count. Refusing
// counts that cannot fit in the rest of the file bounds every allocation by
// the file size.
void PlyReader::CheckCountFits(const PlyElement& e) {
  std::size_t min_row = 0;
  for (const PlyProperty& prop : e.properties) {
    if (format_ == PlyFormat::kAscii) {
      min_row += 1;
    } else {
      min_row += SizeOf(prop.is_list ? prop.count_type : prop.type);
    }
  }
  const std::size_t left = data_.size() - pos_;
  if (min_row > 0 &&
      static_cast<unsigned long long>(e.count) > left / min_row) {
    throw IoError(name_ + ":" + std::to_string(e.header_line) + ": element '" +
                  e.name + "' declares " + std::to_string(e.count) +
                  " rows but only " + std::to_string(left) +
                  " bytes follow the header (truncated file?)");
  }
}

std::string_view PlyReader::NextAsciiToken(const PlyElement& e, long long row) {
  while (pos_ < data_.size() && (IsBlank(data_[pos_]) || data_[pos_] == '\n')) {
    if (data_[pos_] == '\n') ++line_;
    ++pos_;
  }
  const std::size_t start = pos_;
  while (pos_ < data_.size() && !IsBlank(data_[pos_]) && data_[pos_] != '\n') {
    ++pos_;
  }
  if (start == pos_) {
    line_ = last_token_line_;  // name the line the data stops on
    BodyFail("file ends inside " + RowName(e, row) + " (truncated file?)");
  }
  last_token_line_ = line_;
  return data_.substr(start, pos_ - start);
}

double PlyReader::ReadScalar(PlyType type, const PlyElement& e, long long row) {
  if (format_ == PlyFormat::kAscii) {
    const std::string_view token = NextAsciiToken(e, row);
    if (IsInteger(type)) {
      long long v;
      if (!ParseInt(token, &v)) {
        BodyFail("bad integer " + Quote(token) + " in " + RowName(e, row));
      }
      return static_cast<double>(v);
    }
    double v;
    if (!ParseDouble(token, &v)) {
      BodyFail("bad number " + Quote(token) + " in " + RowName(e, row));
    }
    // A float property holds the float nearest the text, as in a binary file.
    if (type == PlyType::kFloat32) {
      const float f = static_cast<float>(v);
      if (!std::isfinite(f)) {
        BodyFail("number " + Quote(token) + " overflows float in " +
                 RowName(e, row));
      }
      return f;
    }
    return v;
  }
  const std::size_t size = SizeOf(type);
  if (data_.size() - pos_ < size) {
    BodyFail("file ends inside " + RowName(e, row) + " (truncated file?)");
  }
  unsigned char bytes[8];
  std::memcpy(bytes, data_.data() + pos_, size);
  pos_ += size;
  if (swap_) io_detail::SwapBytes(bytes, size);
  auto as = [&bytes](auto v) {
    std::memcpy(&v, bytes, sizeof(v));
    return static_cast<double>(v);
  };
  switch (type) {
    case PlyType::kInt8:
      return as(std::int8_t{});
    case PlyType::kUint8:
      return as(std::uint8_t{});
    case PlyType::kInt16:
      return as(std::int16_t{});
    case PlyType::kUint16:
      return as(std::uint16_t{});
    case PlyType::kInt32:
      return as(std::int32_t{});
    case PlyType::kUint32:
      return as(std::uint32_t{});
    case PlyType::kFloat32:
      return as(float{});
    case PlyType::kFloat64:
      return as(double{});
  }
  return 0.0;
}

long long PlyReader::ReadInteger(PlyType type,
                                 const PlyElement& e,
                                 long long row) {
  const double v = ReadScalar(type, e, row);
  // Float index types are allowed if they hold whole numbers.
  if (!(std::abs(v) < 9e18) ||
      v != static_cast<double>(static_cast<long long>(v))) {
    BodyFail("non-integer index/count " + std::to_string(v) + " in " +
             RowName(e, row));
  }
  return static_cast<long long>(v);
}

void PlyReader::ReadElement(const PlyElement& e) {
  CheckCountFits(e);
  const bool is_vertex = e.name == "vertex";
  const bool is_face = e.name == "face";
  int xyz[3] = {-1, -1, -1};
  int face_list = -1;
  for (int i = 0; i < static_cast<int>(e.properties.size()); ++i) {
    const PlyProperty& prop = e.properties[i];
    if (is_vertex && !prop.is_list) {
      for (int k = 0; k < 3; ++k) {
        if (prop.name == std::string(1, static_cast<char>('x' + k))) {
          xyz[k] = i;
        }
      }
    }
    if (is_face && prop.is_list &&
        (prop.name == "vertex_indices" || prop.name == "vertex_index")) {
      face_list = i;
    }
  }
  if (is_vertex) {
    if (have_vertices_) HeaderFail(e.header_line, "second 'vertex' element");
    if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) {
      HeaderFail(e.header_line, "'vertex' element lacks scalar x, y and z");
    }
    if (e.count > std::numeric_limits<int>::max()) {
      HeaderFail(e.header_line, "too many vertices");
    }
    positions_.resize(static_cast<Eigen::Index>(e.count), 3);
  }
  if (is_face) {
    if (face_list < 0) {
      HeaderFail(e.header_line,
                 "'face' element has no vertex_indices list property");
    }
    if (e.count >= std::numeric_limits<int>::max()) {
      HeaderFail(e.header_line, "too many faces");
    }
    offsets_.reserve(static_cast<std::size_t>(e.count) + 1);
  }
  // Rows without properties hold no data; don't spin over a huge count.
  const long long rows = e.properties.empty() ? 0 : e.count;
  for (long long row = 0; row < rows; ++row) {
    for (int i = 0; i < static_cast<int>(e.properties.size()); ++i) {
      const PlyProperty& prop = e.properties[i];
      if (!prop.is_list) {
        const double v = ReadScalar(prop.type, e, row);
        if (is_vertex) {
          for (int k = 0; k < 3; ++k) {
            if (i != xyz[k]) continue;
            if (!std::isfinite(v)) {
              BodyFail("non-finite coordinate in " + RowName(e, row));
            }
            positions_(static_cast<Eigen::Index>(row), k) = v;
          }
        }
        continue;
      }
      const long long n = ReadInteger(prop.count_type, e, row);
      if (n < 0) BodyFail("negative list length in " + RowName(e, row));
      const std::size_t left = data_.size() - pos_;
      const std::size_t min_item =
          format_ == PlyFormat::kAscii ? 1 : SizeOf(prop.type);
      if (static_cast<unsigned long long>(n) > left / min_item) {
        BodyFail("list of " + std::to_string(n) + " items in " +
                 RowName(e, row) +
                 " runs past the end of the file (truncated file?)");
      }
      if (i != face_list) {
        for (long long k = 0; k < n; ++k) ReadScalar(prop.type, e, row);
        continue;
      }
      if (n < 3) {
        BodyFail("face with " + std::to_string(n) + " vertices in " +
                 RowName(e, row) + " (at least 3 needed)");
      }
      const std::size_t first = indices_.size();
      for (long long k = 0; k < n; ++k) {
        const long long v = ReadInteger(prop.type, e, row);
        // Checked here when the vertices came first (the usual order), so
        // the message says where; otherwise after all elements are read.
        const long long limit = num_vertices_ >= 0
                                    ? num_vertices_
                                    : std::numeric_limits<int>::max();
        if (v < 0 || v >= limit) {
          BodyFail("vertex index " + std::to_string(v) + " out of range in " +
                   RowName(e, row) +
                   (num_vertices_ >= 0
                        ? " (" + std::to_string(num_vertices_) + " vertices)"
                        : std::string()));
        }
        indices_.push_back(static_cast<int>(v));
      }
      // MeshTopology rejects polygons that repeat a vertex; catching it
      // here lets the message say where.
      if (io_detail::HasRepeat(indices_.data() + first,
                               indices_.data() + indices_.size())) {
        BodyFail("face repeats a vertex in " + RowName(e, row));
      }
      offsets_.push_back(static_cast<int>(indices_.size()));
    }
  }
  if (is_vertex) {
    have_vertices_ = true;
    num_vertices_ = e.count;
  }
}

Mesh PlyReader::Read() {
  ParseHeader();
  for (const PlyElement& e : elements_) ReadElement(e);
  if (!have_vertices_) {
    throw IoError(name_ + ": no 'vertex' element in the header");
  }
  const int n = static_cast<int>(positions_.rows());
  for (std::size_t k = 0; k < indices_.size(); ++k) {
    if (indices_[k] >= n) {
      throw IoError(name_ + ": vertex index " + std::to_string(indices_[k]) +
                    " out of range (" + std::to_string(n) + " vertices)");
    }
  }
  Mesh mesh;
  mesh.positions = std::move(positions_);
  try {
    mesh.topology = MeshTopology(n, std::move(offsets_), std::move(indices_));
  } catch (const InvalidInputError& e) {
    throw IoError(name_ + ": " + e.what());
  }
  return mesh;
}

// Binary output helper: appends a value in the requested byte order.
template <typename T>
void AppendBinary(std::string* out, T v, bool swap) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  if (swap) io_detail::SwapBytes(bytes, sizeof(T));
  out->append(reinterpret_cast<const char*>(bytes), sizeof(T));
}

}  // namespace

Mesh ReadPly(const std::filesystem::path& path) {
  const std::string data = ReadFileToString(path);
  return PlyReader(data, path.string()).Read();
}

Mesh ReadPly(std::istream& in, const std::string& name) {
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw IoError(name + ": read error");
  return PlyReader(buffer.str(), name).Read();
}

void WritePly(const std::filesystem::path& path,
              const Mesh& mesh,
              PlyFormat format,
              bool double_precision) {
  const MeshTopology& topology = mesh.topology;
  const Vertices& positions = mesh.positions;
  if (!topology.empty() && positions.rows() != topology.num_vertices()) {
    throw InvalidInputError(
        path.string() + ": " + std::to_string(positions.rows()) +
        " positions for a topology of " +
        std::to_string(topology.num_vertices()) + " vertices");
  }
  const int num_faces = topology.empty() ? 0 : topology.num_faces();
  for (int f = 0; f < num_faces; ++f) {
    if (topology.FaceSize(FaceId(f)) > 255) {
      throw InvalidInputError(path.string() + ": face " + std::to_string(f) +
                              " has more than 255 vertices (PLY uchar list)");
    }
  }
  const bool ascii = format == PlyFormat::kAscii;
  const bool swap = !ascii && (format == PlyFormat::kBinaryLittleEndian) !=
                                  io_detail::HostIsLittleEndian();
  WriteFileAtomically(path, [&](std::ostream& out) {
    std::string buf;
    buf += "ply\nformat ";
    buf += ascii ? "ascii"
                 : (format == PlyFormat::kBinaryLittleEndian
                        ? "binary_little_endian"
                        : "binary_big_endian");
    buf += " 1.0\ncomment written by exclone\nelement vertex ";
    io_detail::AppendInt(&buf, positions.rows());
    const char* type = double_precision ? "double" : "float";
    for (const char* axis : {"x", "y", "z"}) {
      buf += std::string("\nproperty ") + type + " " + axis;
    }
    buf += "\nelement face ";
    io_detail::AppendInt(&buf, num_faces);
    buf += "\nproperty list uchar int vertex_indices\nend_header\n";

    constexpr std::size_t kFlushBytes = 1 << 20;
    auto flush_if_full = [&]() {
      if (buf.size() >= kFlushBytes) {
        out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
        buf.clear();
      }
    };
    for (Eigen::Index i = 0; i < positions.rows(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const double x = positions(i, k);
        const float xf = static_cast<float>(x);
        if (!std::isfinite(x) || (!double_precision && !std::isfinite(xf))) {
          throw InvalidInputError(path.string() + ": vertex " +
                                  std::to_string(i) +
                                  " has a coordinate that is not finite" +
                                  (double_precision ? "" : " as float"));
        }
        if (ascii) {
          if (k > 0) buf += ' ';
          // Shortest text that reads back to the same float/double.
          if (double_precision) {
            io_detail::AppendNumber(&buf, x, 0);
          } else {
            io_detail::AppendNumber(&buf, xf, 0);
          }
        } else if (double_precision) {
          AppendBinary(&buf, x, swap);
        } else {
          AppendBinary(&buf, xf, swap);
        }
      }
      if (ascii) buf += '\n';
      flush_if_full();
    }
    for (int f = 0; f < num_faces; ++f) {
      const IndexRange face = topology.FaceVertices(FaceId(f));
      if (ascii) {
        io_detail::AppendInt(&buf, static_cast<long long>(face.size()));
        for (const int v : face) {
          buf += ' ';
          io_detail::AppendInt(&buf, v);
        }
        buf += '\n';
      } else {
        AppendBinary(&buf, static_cast<std::uint8_t>(face.size()), swap);
        for (const int v : face) {
          AppendBinary(&buf, static_cast<std::int32_t>(v), swap);
        }
      }
      flush_if_full();
    }
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  });
}

}  // namespace exclone
