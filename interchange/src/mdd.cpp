// MDD point caches: big-endian int32 F, int32 P, float32 time[F],
// float32 xyz[F][P][3] (see mdd.h).
#include "exclone/interchange/mdd.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>

namespace exclone::interchange {
namespace {

uint32_t LoadBe32(const unsigned char* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) |
         (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

float LoadBeFloat(const unsigned char* p) {
  const uint32_t u = LoadBe32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void StoreBe32(uint32_t u, std::ostream& out) {
  const char b[4] = {char(u >> 24), char(u >> 16), char(u >> 8), char(u)};
  out.write(b, 4);
}

void StoreBeFloat(float f, std::ostream& out) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  StoreBe32(u, out);
}

}  // namespace

Animation ReadMdd(const std::filesystem::path& path, double frame_rate) {
  const std::string bytes = ReadFileToString(path);
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::string name = path.string();
  if (bytes.size() < 8) {
    throw IoError(name + ": MDD file shorter than its 8-byte header");
  }
  const int32_t frames = static_cast<int32_t>(LoadBe32(data));
  const int32_t points = static_cast<int32_t>(LoadBe32(data + 4));
  if (frames < 0 || points < 0) {
    std::ostringstream os;
    os << name << ": MDD header has negative counts (" << frames << " frames, "
       << points << " points)";
    throw IoError(os.str());
  }
  // Sizes in 64 bits, checked before anything is allocated.
  const uint64_t frame_bytes = 12ull * uint64_t(points);
  const uint64_t expected = 8 + 4ull * frames + frame_bytes * frames;
  int64_t skip_frames = 0;
  if (bytes.size() != expected) {
    if (bytes.size() == expected + frame_bytes && points > 0) {
      skip_frames = 1;
      LogWarning(name, ": MDD holds one frame more than its header (", frames,
                 "); dropping the leading rest frame as Blender's "
                 "exporter writes it");
    } else {
      std::ostringstream os;
      os << name << ": MDD size " << bytes.size() << " bytes does not match "
         << frames << " frames of " << points << " points (" << expected
         << " bytes expected)";
      throw IoError(os.str());
    }
  }
  std::vector<double> times(frames);
  for (int f = 0; f < frames; ++f) {
    times[f] = LoadBeFloat(data + 8 + 4 * f);
    if (!std::isfinite(times[f])) {
      std::ostringstream os;
      os << name << ": non-finite time at byte " << 8 + 4 * f;
      throw IoError(os.str());
    }
  }
  Animation a;
  a.frame_rate = frame_rate;
  if (frames >= 2 && times[1] > times[0])
    a.frame_rate = 1.0 / (times[1] - times[0]);
  if (frames >= 1) {
    a.start_frame = std::round(times[0] * a.frame_rate * 1e6) / 1e6;
  }
  a.Resize(frames, points);
  const uint64_t body = 8 + 4ull * frames + frame_bytes * skip_frames;
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < 3 * points; ++c) {
      const uint64_t at = body + frame_bytes * f + 4ull * c;
      const float v = LoadBeFloat(data + at);
      if (!std::isfinite(v)) {
        std::ostringstream os;
        os << name << ": non-finite coordinate at byte " << at;
        throw IoError(os.str());
      }
      a.frames(f, c) = v;
    }
  }
  return a;
}

void WriteMdd(const std::filesystem::path& path, const Animation& animation) {
  if (!(animation.frame_rate > 0) || !std::isfinite(animation.frame_rate)) {
    throw InvalidInputError(path.string() +
                            ": MDD needs a positive frame rate");
  }
  if (!animation.frames.allFinite()) {
    throw InvalidInputError(path.string() + ": non-finite coordinate");
  }
  if (animation.frames.cols() % 3 != 0) {
    throw InvalidInputError(path.string() +
                            ": animation columns are not a multiple of 3");
  }
  WriteFileAtomically(path, [&](std::ostream& out) {
    StoreBe32(uint32_t(animation.num_frames()), out);
    StoreBe32(uint32_t(animation.num_vertices()), out);
    for (int f = 0; f < animation.num_frames(); ++f) {
      StoreBeFloat(float((animation.start_frame + f) / animation.frame_rate),
                   out);
    }
    for (int f = 0; f < animation.num_frames(); ++f) {
      for (Eigen::Index c = 0; c < animation.frames.cols(); ++c) {
        StoreBeFloat(animation.frames(f, c), out);
      }
    }
  });
}

}  // namespace exclone::interchange
