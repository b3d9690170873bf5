// Animations (PC2 point caches, OBJ sequences) and blendshape sets.
#include "exclone/core/animation.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <system_error>

#include "io_util.h"

namespace exclone {
namespace fs = std::filesystem;

namespace {

constexpr char kPc2Signature[12] = {'P', 'O', 'I', 'N', 'T', 'C',
                                    'A', 'C', 'H', 'E', '2', '\0'};
constexpr std::size_t kPc2HeaderBytes = 32;

// PC2 is little-endian; these read/write its header fields on any host.
template <typename T>
T LoadLittle(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  if (!io_detail::HostIsLittleEndian()) io_detail::SwapBytes(&v, sizeof(T));
  return v;
}
template <typename T>
void StoreLittle(char* p, T v) {
  if (!io_detail::HostIsLittleEndian()) io_detail::SwapBytes(&v, sizeof(T));
  std::memcpy(p, &v, sizeof(T));
}

void SwapFloatsIfBigEndianHost(float* data, std::size_t n) {
  if (io_detail::HostIsLittleEndian()) return;
  for (std::size_t i = 0; i < n; ++i) io_detail::SwapBytes(data + i, 4);
}

}  // namespace

void Animation::Resize(int num_frames, int num_vertices) {
  if (num_frames < 0 || num_vertices < 0) {
    throw InvalidInputError("Animation::Resize: negative size " +
                            std::to_string(num_frames) + "x" +
                            std::to_string(num_vertices));
  }
  frames.setZero(num_frames, 3 * static_cast<Eigen::Index>(num_vertices));
}

Vertices Animation::Frame(int f) const {
  if (f < 0 || f >= num_frames()) {
    throw InvalidInputError("Animation::Frame: frame " + std::to_string(f) +
                            " outside [0, " + std::to_string(num_frames()) +
                            ")");
  }
  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
  return Eigen::Map<const FloatRows>(frames.row(f).data(), num_vertices(), 3)
      .cast<double>();
}

void Animation::SetFrame(int f, const Vertices& positions) {
  if (f < 0 || f >= num_frames()) {
    throw InvalidInputError("Animation::SetFrame: frame " + std::to_string(f) +
                            " outside [0, " + std::to_string(num_frames()) +
                            ")");
  }
  if (positions.rows() != num_vertices()) {
    throw InvalidInputError(
        "Animation::SetFrame: " + std::to_string(positions.rows()) +
        " positions for " + std::to_string(num_vertices()) + " vertices");
  }
  using FloatRows = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
  Eigen::Map<FloatRows>(frames.row(f).data(), num_vertices(), 3) =
      positions.cast<float>();
}

Pc2Reader::Pc2Reader(const fs::path& path, double frame_rate)
    : name_(path.string()) {
  if (!(std::isfinite(frame_rate) && frame_rate > 0)) {
    throw InvalidInputError(name_ + ": frame rate must be positive");
  }
  const std::string& name = name_;
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) throw IoError(name + ": cannot open file: " + ec.message());
  in_.open(path, std::ios::binary);
  if (!in_) throw IoError(name + ": cannot open file for reading");
  if (file_size < kPc2HeaderBytes) {
    throw IoError(name + ": " + std::to_string(file_size) +
                  " bytes, too short for the 32-byte PC2 header");
  }
  char header[kPc2HeaderBytes];
  if (!in_.read(header, kPc2HeaderBytes)) {
    throw IoError(name + ": cannot read the PC2 header");
  }
  if (std::memcmp(header, kPc2Signature, sizeof(kPc2Signature)) != 0) {
    throw IoError(name + ": byte 0: not a PC2 file (no POINTCACHE2 signature)");
  }
  const auto version = LoadLittle<std::int32_t>(header + 12);
  const auto num_points = LoadLittle<std::int32_t>(header + 16);
  const auto start_frame = LoadLittle<float>(header + 20);
  const auto sample_rate = LoadLittle<float>(header + 24);
  const auto num_samples = LoadLittle<std::int32_t>(header + 28);
  if (version != 1) {
    throw IoError(name + ": byte 12: unsupported PC2 version " +
                  std::to_string(version) + " (expected 1)");
  }
  if (num_points < 0 || num_samples < 0) {
    throw IoError(name + ": negative count in the header (" +
                  std::to_string(num_points) + " points, " +
                  std::to_string(num_samples) + " samples)");
  }
  if (!std::isfinite(start_frame)) {
    throw IoError(name + ": byte 20: start frame is not finite");
  }
  if (!(std::isfinite(sample_rate) && sample_rate > 0)) {
    throw IoError(name + ": byte 24: sample rate " +
                  std::to_string(sample_rate) + " is not a positive number");
  }
  // The counts must describe exactly the bytes that follow; comparing
  // before allocating keeps a lying header from allocating anything.
  const std::uintmax_t data_bytes = file_size - kPc2HeaderBytes;
  const std::uintmax_t frame_bytes = 12u * std::uintmax_t(num_points);
  const bool fits =
      num_points == 0 || num_samples == 0
          ? data_bytes == 0
          : data_bytes % frame_bytes == 0 &&
                data_bytes / frame_bytes == std::uintmax_t(num_samples);
  if (!fits) {
    // In floating point: 12 * 2^31 * 2^31 does not fit in 64 bits.
    const double needed = 12.0 * num_points * double(num_samples);
    char needed_text[32];
    std::snprintf(needed_text, sizeof(needed_text), "%.0f", needed);
    throw IoError(
        name + ": header says " + std::to_string(num_points) + " points x " +
        std::to_string(num_samples) + " samples, which needs " + needed_text +
        " bytes of point data, but the file has " + std::to_string(data_bytes));
  }
  num_frames_ = num_samples;
  num_vertices_ = num_points;
  // PC2's "sample rate" is the number of scene frames between samples.
  frame_rate_ = frame_rate / sample_rate;
  start_frame_ = start_frame;
}

void Pc2Reader::Read(int count, float* out) {
  if (count < 0 || count > num_frames_ - next_frame_) {
    throw InvalidInputError(name_ + ": cannot read " + std::to_string(count) +
                            " frames from frame " +
                            std::to_string(next_frame_) + " of " +
                            std::to_string(num_frames_));
  }
  const std::size_t per_frame = 3u * static_cast<std::size_t>(num_vertices_);
  const std::size_t n = per_frame * static_cast<std::size_t>(count);
  if (n > 0 && !in_.read(reinterpret_cast<char*>(out),
                         static_cast<std::streamsize>(n * sizeof(float)))) {
    throw IoError(name_ + ": short read of the point data");
  }
  SwapFloatsIfBigEndianHost(out, n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(out[i])) {
      const std::size_t f = i / per_frame, c = i % per_frame;
      const std::uintmax_t offset =
          kPc2HeaderBytes +
          4u * (std::uintmax_t(next_frame_) * per_frame + i);
      throw IoError(name_ + ": byte " + std::to_string(offset) +
                    ": non-finite coordinate (sample " +
                    std::to_string(next_frame_ + f) + ", point " +
                    std::to_string(c / 3) + ")");
    }
  }
  next_frame_ += count;
}

Animation ReadPc2(const fs::path& path, double frame_rate) {
  Pc2Reader reader(path, frame_rate);
  Animation animation;
  animation.frame_rate = reader.frame_rate();
  animation.start_frame = reader.start_frame();
  animation.frames.resize(reader.num_frames(), 3 * Eigen::Index(reader.num_vertices()));
  reader.Read(reader.num_frames(), animation.frames.data());
  return animation;
}

Pc2Writer::Pc2Writer(const fs::path& path, int num_vertices, int num_frames,
                     double start_frame)
    : path_(path), num_vertices_(num_vertices), num_frames_(num_frames) {
  if (num_vertices < 0 || num_frames < 0) {
    throw InvalidInputError(path.string() + ": negative PC2 size (" +
                            std::to_string(num_vertices) + " points, " +
                            std::to_string(num_frames) + " frames)");
  }
  const float start = static_cast<float>(start_frame);
  if (!std::isfinite(start)) {
    throw InvalidInputError(path.string() + ": start frame is not finite");
  }
  char header[kPc2HeaderBytes];
  std::memcpy(header, kPc2Signature, sizeof(kPc2Signature));
  StoreLittle<std::int32_t>(header + 12, 1);
  StoreLittle<std::int32_t>(header + 16, num_vertices);
  StoreLittle<float>(header + 20, start);
  StoreLittle<float>(header + 24, 1.0f);
  StoreLittle<std::int32_t>(header + 28, num_frames);
  file_ = std::make_unique<AtomicFileWriter>(path_);
  file_->stream().write(header, kPc2HeaderBytes);
}

void Pc2Writer::Write(int count, const float* frames) {
  if (!file_) throw InvalidInputError(path_.string() + ": already committed");
  if (count < 0 || count > num_frames_ - written_) {
    throw InvalidInputError(path_.string() + ": cannot write " +
                            std::to_string(count) + " frames after " +
                            std::to_string(written_) + " of " +
                            std::to_string(num_frames_));
  }
  const std::size_t per_frame = 3u * static_cast<std::size_t>(num_vertices_);
  const std::size_t n = per_frame * static_cast<std::size_t>(count);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(frames[i])) {
      throw InvalidInputError(
          path_.string() + ": animation has a non-finite coordinate (frame " +
          std::to_string(written_ + i / per_frame) + ", point " +
          std::to_string((i % per_frame) / 3) + ")");
    }
  }
  std::ostream& out = file_->stream();
  if (io_detail::HostIsLittleEndian()) {
    out.write(reinterpret_cast<const char*>(frames),
              static_cast<std::streamsize>(n * sizeof(float)));
  } else {
    std::vector<float> copy(frames, frames + n);
    for (float& v : copy) io_detail::SwapBytes(&v, 4);
    out.write(reinterpret_cast<const char*>(copy.data()),
              static_cast<std::streamsize>(n * sizeof(float)));
  }
  if (!out) throw IoError(path_.string() + ": write failed (disk full?)");
  written_ += count;
}

void Pc2Writer::Commit() {
  if (!file_) throw InvalidInputError(path_.string() + ": already committed");
  if (written_ != num_frames_) {
    throw InvalidInputError(path_.string() + ": " + std::to_string(written_) +
                            " of " + std::to_string(num_frames_) +
                            " frames written");
  }
  file_->Commit();
  file_.reset();
}

void WritePc2(const fs::path& path, const Animation& animation) {
  const Animation::FrameMatrix& frames = animation.frames;
  if (frames.cols() % 3 != 0) {
    throw InvalidInputError(path.string() + ": animation has " +
                            std::to_string(frames.cols()) +
                            " columns, not a multiple of 3");
  }
  if (frames.rows() > std::numeric_limits<std::int32_t>::max() ||
      frames.cols() / 3 > std::numeric_limits<std::int32_t>::max()) {
    throw InvalidInputError(path.string() + ": animation too large for PC2");
  }
  // Pc2Writer::Write refuses a non-finite value (naming its frame and
  // point) before writing anything, and the unfinished file is removed.
  Pc2Writer writer(path, static_cast<int>(frames.cols() / 3),
                   static_cast<int>(frames.rows()), animation.start_frame);
  writer.Write(static_cast<int>(frames.rows()), frames.data());
  writer.Commit();
}

void WriteObjSequence(const fs::path& folder,
                      const std::string& prefix,
                      const MeshTopology& topology,
                      const Animation& animation) {
  if (!topology.empty() &&
      topology.num_vertices() != animation.num_vertices()) {
    throw InvalidInputError(folder.string() + ": animation has " +
                            std::to_string(animation.num_vertices()) +
                            " vertices but the topology " +
                            std::to_string(topology.num_vertices()));
  }
  ObjWriteOptions options;
  options.precision = 9;  // enough digits to read back the same float
  for (int f = 0; f < animation.num_frames(); ++f) {
    char number[16];
    std::snprintf(number, sizeof(number), "%04d", f);
    options.header = "frame " + std::to_string(f) + " of " +
                     std::to_string(animation.num_frames());
    WriteObj(folder / (prefix + number + ".obj"), topology, animation.Frame(f),
             options);
  }
}

int BlendshapeSet::Find(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

Vertices BlendshapeSet::Combine(const Vertices& neutral,
                                const std::vector<double>& weights) const {
  if (static_cast<int>(weights.size()) != size() ||
      deltas.size() != names.size()) {
    throw InvalidInputError(
        "BlendshapeSet::Combine: " + std::to_string(weights.size()) +
        " weights for " + std::to_string(size()) + " shapes");
  }
  Vertices result = neutral;
  for (int i = 0; i < size(); ++i) {
    if (!std::isfinite(weights[i])) {
      throw InvalidInputError("BlendshapeSet::Combine: weight of '" + names[i] +
                              "' is not finite");
    }
    if (deltas[i].rows() != neutral.rows()) {
      throw InvalidInputError("BlendshapeSet::Combine: shape '" + names[i] +
                              "' has " + std::to_string(deltas[i].rows()) +
                              " vertices, the neutral " +
                              std::to_string(neutral.rows()));
    }
    if (weights[i] != 0.0) result += weights[i] * deltas[i];
  }
  return result;
}

BlendshapeSet ReadBlendshapeFolder(const fs::path& folder,
                                   const Vertices& neutral) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw IoError(folder.string() + ": not a folder");
  }
  std::vector<fs::path> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    const fs::path& p = it->path();
    if (io_detail::ToLower(p.extension().string()) != ".obj") continue;
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    files.push_back(p);
  }
  if (ec) throw IoError(folder.string() + ": cannot list: " + ec.message());
  if (files.empty()) {
    throw InvalidInputError(folder.string() + ": no .obj files in the folder");
  }
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) {
              return a.filename().string() < b.filename().string();
            });
  BlendshapeSet set;
  set.names.reserve(files.size());
  set.deltas.reserve(files.size());
  for (const fs::path& file : files) {
    Vertices shape = ReadObjPositions(file, static_cast<int>(neutral.rows()));
    shape -= neutral;
    set.names.push_back(file.stem().string());
    set.deltas.push_back(std::move(shape));
  }
  return set;
}

void WriteBlendshapeFolder(const fs::path& folder,
                           const MeshTopology& topology,
                           const Vertices& neutral,
                           const BlendshapeSet& shapes) {
  if (shapes.deltas.size() != shapes.names.size()) {
    throw InvalidInputError(
        folder.string() + ": " + std::to_string(shapes.names.size()) +
        " names for " + std::to_string(shapes.deltas.size()) + " shapes");
  }
  std::vector<std::string> sorted = shapes.names;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    const std::string& n = sorted[i];
    if (n.empty() || n == "." || n == ".." ||
        n.find_first_of("/\\") != std::string::npos) {
      throw InvalidInputError(folder.string() + ": shape name '" + n +
                              "' cannot be a file name");
    }
    if (i > 0 && sorted[i - 1] == n) {
      throw InvalidInputError(folder.string() + ": shape name '" + n +
                              "' appears twice");
    }
  }
  for (int i = 0; i < shapes.size(); ++i) {
    if (shapes.deltas[i].rows() != neutral.rows()) {
      throw InvalidInputError(
          folder.string() + ": shape '" + shapes.names[i] + "' has " +
          std::to_string(shapes.deltas[i].rows()) + " vertices, the neutral " +
          std::to_string(neutral.rows()));
    }
  }
  ObjWriteOptions options;
  options.precision = 0;  // shortest exact text: deltas survive a re-read
  for (int i = 0; i < shapes.size(); ++i) {
    options.header = "blendshape '" + shapes.names[i] +
                     "' (full positions, neutral's vertex order)";
    const Vertices positions = neutral + shapes.deltas[i];
    WriteObj(folder / (shapes.names[i] + ".obj"), topology, positions, options);
  }
}

}  // namespace exclone
