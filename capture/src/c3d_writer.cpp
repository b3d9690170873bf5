// C3D writer: Intel byte order, float storage (negative POINT:SCALE), the
// minimal groups a reader needs (POINT, ANALOG, TRIAL, EVENT, MANUFACTURER).
#include "exclone/capture/c3d.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace exclone::capture {
namespace {

constexpr std::size_t kBlockSize = 512;
constexpr std::size_t kMaxPerParam = 255;  // one dimension is one byte

void PutU16(std::string* out, std::size_t at, std::uint16_t v) {
  (*out)[at] = static_cast<char>(v & 0xFF);
  (*out)[at + 1] = static_cast<char>(v >> 8);
}
void AppendU16(std::string* out, std::uint16_t v) {
  out->push_back(static_cast<char>(v & 0xFF));
  out->push_back(static_cast<char>(v >> 8));
}
void AppendF32(std::string* out, float f) {
  char b[4];
  std::memcpy(b, &f, 4);
  out->append(b, 4);
}

class ParameterWriter {
 public:
  void Group(int id, const std::string& name, const std::string& desc = "") {
    std::string body;
    body.push_back(static_cast<char>(std::min<std::size_t>(desc.size(), 255)));
    body.append(desc.substr(0, 255));
    Record(name, -id, body);
  }
  void Ints(int group,
            const std::string& name,
            const std::vector<std::int32_t>& v,
            bool scalar = false) {
    std::string body;
    body.push_back(2);
    Dims(&body, scalar ? std::vector<int>{} : std::vector<int>{int(v.size())});
    for (std::int32_t x : v) AppendU16(&body, static_cast<std::uint16_t>(x));
    body.push_back(0);
    Record(name, group, body);
  }
  void Floats(int group,
              const std::string& name,
              const std::vector<float>& v,
              std::vector<int> dims) {
    std::string body;
    body.push_back(4);
    Dims(&body, dims);
    for (float x : v) AppendF32(&body, x);
    body.push_back(0);
    Record(name, group, body);
  }
  void Strings(int group,
               const std::string& name,
               const std::vector<std::string>& v) {
    std::size_t len = 0;
    for (const std::string& s : v) len = std::max(len, s.size());
    len = std::min<std::size_t>(len, 255);
    std::string body;
    body.push_back(-1);
    Dims(&body, {int(len), int(v.size())});
    for (const std::string& s : v) {
      std::string t = s.substr(0, len);
      t.resize(len, ' ');
      body.append(t);
    }
    body.push_back(0);
    Record(name, group, body);
  }
  void String(int group, const std::string& name, const std::string& s) {
    std::string body;
    body.push_back(-1);
    const std::string t = s.substr(0, 255);
    Dims(&body, {int(t.size())});
    body.append(t);
    body.push_back(0);
    Record(name, group, body);
  }
  /// Writes GROUP:NAME, NAME2, ... in chunks of 255 (labels beyond 255).
  void StringSeries(int group,
                    const std::string& name,
                    const std::vector<std::string>& v) {
    std::size_t k = 0;
    int index = 1;
    do {
      const std::size_t n = std::min(kMaxPerParam, v.size() - k);
      Strings(group, index == 1 ? name : name + std::to_string(index),
              std::vector<std::string>(v.begin() + k, v.begin() + k + n));
      k += n;
      ++index;
    } while (k < v.size());
  }
  void FloatSeries(int group,
                   const std::string& name,
                   const std::vector<float>& v) {
    std::size_t k = 0;
    int index = 1;
    do {
      const std::size_t n = std::min(kMaxPerParam, v.size() - k);
      Floats(group, index == 1 ? name : name + std::to_string(index),
             std::vector<float>(v.begin() + k, v.begin() + k + n), {int(n)});
      k += n;
      ++index;
    } while (k < v.size());
  }
  void IntSeries(int group,
                 const std::string& name,
                 const std::vector<std::int32_t>& v) {
    std::size_t k = 0;
    int index = 1;
    do {
      const std::size_t n = std::min(kMaxPerParam, v.size() - k);
      Ints(group, index == 1 ? name : name + std::to_string(index),
           std::vector<std::int32_t>(v.begin() + k, v.begin() + k + n));
      k += n;
      ++index;
    } while (k < v.size());
  }
  /// Byte offset (inside the section) of the last record's data.
  std::size_t LastDataOffset() const { return last_data_; }
  std::string& bytes() { return bytes_; }

 private:
  static void Dims(std::string* body, const std::vector<int>& dims) {
    body->push_back(static_cast<char>(dims.size()));
    for (int d : dims) body->push_back(static_cast<char>(d));
  }
  void Record(const std::string& name, int id, const std::string& body) {
    bytes_.push_back(static_cast<char>(name.size()));
    bytes_.push_back(static_cast<char>(id));
    bytes_.append(name);
    // Offset counts from the offset word itself to the next record.
    AppendU16(&bytes_, static_cast<std::uint16_t>(2 + body.size()));
    last_data_ = bytes_.size() + (id > 0 ? 2 + body[1] : 0);
    bytes_.append(body);
  }
  std::string bytes_;
  std::size_t last_data_ = 0;
};

enum GroupId { kPoint = 1, kAnalog = 2, kTrial = 3, kEvent = 4, kMaker = 5 };

}  // namespace

std::string EncodeC3d(const MarkerSequence& seq,
                      const C3dWriteOptions& options) {
  std::string why;
  if (!seq.Check(&why)) {
    throw InvalidInputError("cannot write C3D: invalid marker sequence: " +
                            why);
  }
  if (!options.Check(&why)) throw InvalidInputError("C3D options: " + why);
  const int m = seq.num_markers();
  const std::int64_t frames = seq.num_frames();
  if (m > 65535)
    throw InvalidInputError("cannot write C3D: more than 65535 markers");
  const int nc = seq.analog.num_channels();
  int apf = 0;
  if (nc > 0) {
    if (frames == 0 || seq.analog.num_samples() % frames != 0) {
      throw InvalidInputError(
          "cannot write C3D: " + std::to_string(seq.analog.num_samples()) +
          " analog samples are not a whole number per frame (" +
          std::to_string(frames) + " frames)");
    }
    apf = static_cast<int>(seq.analog.num_samples() / frames);
    if (static_cast<std::int64_t>(nc) * apf > 65535)
      throw InvalidInputError(
          "cannot write C3D: more than 65535 analog "
          "values per frame");
  }
  for (const std::string& l : seq.labels) {
    if (l.size() > 255)
      LogWarning("C3D: label '", l.substr(0, 20),
                 "...' truncated to 255 characters");
  }

  // |POINT:SCALE| sets the residual resolution: the byte holds
  // residual/|scale| ≤ 255.
  float max_res = 0.0f;
  for (Eigen::Index i = 0; i < seq.residuals.size(); ++i)
    max_res = std::max(max_res, seq.residuals.data()[i]);
  const float abs_scale = max_res > 25.5f ? max_res / 255.0f : 0.1f;
  const float scale = -abs_scale;

  const std::int64_t first =
      std::clamp<std::int64_t>(seq.first_frame, 1, 0x7FFFFFFF);
  const std::int64_t last = first + std::max<std::int64_t>(frames, 1) - 1;
  const bool long_frames = frames > 65535;

  ParameterWriter pw;
  pw.Group(kPoint, "POINT", "3-D point parameters");
  pw.Ints(kPoint, "USED", {m}, true);
  pw.Floats(kPoint, "SCALE", {scale}, {});
  pw.Floats(kPoint, "RATE", {static_cast<float>(seq.frame_rate)}, {});
  pw.Ints(kPoint, "DATA_START", {0}, true);
  const std::size_t data_start_at = pw.LastDataOffset();
  pw.Ints(kPoint, "FRAMES",
          {static_cast<std::int32_t>(long_frames ? 65535 : frames)}, true);
  if (long_frames)
    pw.Floats(kPoint, "LONG_FRAMES", {static_cast<float>(frames)}, {});
  pw.StringSeries(kPoint, "LABELS", seq.labels);
  std::vector<std::string> desc = seq.descriptions;
  desc.resize(m);
  pw.StringSeries(kPoint, "DESCRIPTIONS", desc);
  pw.String(kPoint, "UNITS", "mm");

  pw.Group(kAnalog, "ANALOG", "Analog data parameters");
  pw.Ints(kAnalog, "USED", {nc}, true);
  if (nc > 0) {
    pw.StringSeries(kAnalog, "LABELS", seq.analog.labels);
    std::vector<std::string> units = seq.analog.units;
    units.resize(nc);
    pw.StringSeries(kAnalog, "UNITS", units);
    pw.FloatSeries(kAnalog, "SCALE", std::vector<float>(nc, 1.0f));
    pw.IntSeries(kAnalog, "OFFSET", std::vector<std::int32_t>(nc, 0));
  }
  pw.Floats(kAnalog, "GEN_SCALE", {1.0f}, {});
  const double arate =
      seq.analog.rate > 0 ? seq.analog.rate : seq.frame_rate * apf;
  pw.Floats(kAnalog, "RATE", {static_cast<float>(arate)}, {});

  pw.Group(kTrial, "TRIAL", "Trial parameters");
  pw.Ints(kTrial, "ACTUAL_START_FIELD",
          {static_cast<std::int32_t>(first & 0xFFFF),
           static_cast<std::int32_t>((first >> 16) & 0xFFFF)});
  pw.Ints(kTrial, "ACTUAL_END_FIELD",
          {static_cast<std::int32_t>(last & 0xFFFF),
           static_cast<std::int32_t>((last >> 16) & 0xFFFF)});

  if (!seq.events.empty()) {
    const std::size_t ne = std::min<std::size_t>(seq.events.size(), 255);
    if (ne < seq.events.size())
      LogWarning("C3D: only the first 255 events are written");
    pw.Group(kEvent, "EVENT", "Event parameters");
    pw.Ints(kEvent, "USED", {static_cast<std::int32_t>(ne)}, true);
    std::vector<std::string> labels, contexts;
    std::vector<float> times;
    for (std::size_t e = 0; e < ne; ++e) {
      labels.push_back(seq.events[e].label);
      contexts.push_back(seq.events[e].context);
      times.push_back(0.0f);
      times.push_back(static_cast<float>(seq.events[e].time));
    }
    pw.Strings(kEvent, "LABELS", labels);
    pw.Strings(kEvent, "CONTEXTS", contexts);
    pw.Floats(kEvent, "TIMES", times, {2, static_cast<int>(ne)});
  }
  pw.Group(kMaker, "MANUFACTURER", "Software that wrote the file");
  pw.String(kMaker, "COMPANY", "exclone");
  pw.String(kMaker, "SOFTWARE", options.software);
  // The last record ends with offset 0; padding zeros then end the walk.

  std::string& params = pw.bytes();
  const std::size_t param_bytes = 4 + params.size();
  const std::size_t param_blocks = (param_bytes + kBlockSize - 1) / kBlockSize;
  const std::size_t data_start = 2 + param_blocks;
  if (data_start > 65535)
    throw InvalidInputError("cannot write C3D: parameter section too large");
  PutU16(&params, data_start_at, static_cast<std::uint16_t>(data_start));

  const std::size_t frame_values =
      static_cast<std::size_t>(m) * 4 + static_cast<std::size_t>(nc) * apf;
  std::string out;
  out.reserve((data_start - 1) * kBlockSize + frames * frame_values * 4 +
              kBlockSize);
  out.resize(kBlockSize, '\0');
  // Header (block 1).
  out[0] = 2;
  out[1] = 0x50;
  PutU16(&out, 2, static_cast<std::uint16_t>(m));
  PutU16(&out, 4, static_cast<std::uint16_t>(nc * apf));
  PutU16(&out, 6,
         static_cast<std::uint16_t>(std::min<std::int64_t>(first, 65535)));
  PutU16(&out, 8,
         static_cast<std::uint16_t>(std::min<std::int64_t>(last, 65535)));
  PutU16(&out, 10, 0);
  std::memcpy(&out[12], &scale, 4);
  PutU16(&out, 16, static_cast<std::uint16_t>(data_start));
  PutU16(&out, 18, static_cast<std::uint16_t>(apf));
  const float rate = static_cast<float>(seq.frame_rate);
  std::memcpy(&out[20], &rate, 4);
  PutU16(&out, 298, 12345);
  // Parameter section.
  std::string section;
  section.push_back(0x01);
  section.push_back(0x50);
  section.push_back(
      static_cast<char>(std::min<std::size_t>(param_blocks, 255)));
  section.push_back(84);
  section += params;
  section.resize(param_blocks * kBlockSize, '\0');
  out += section;
  // Data.
  for (std::int64_t f = 0; f < frames; ++f) {
    for (int k = 0; k < m; ++k) {
      float xyzw[4] = {0, 0, 0, -1.0f};
      if (seq.valid(f, k)) {
        for (int c = 0; c < 3; ++c)
          xyzw[c] = static_cast<float>(seq.positions(f, 3 * k + c));
        const float r = std::max(0.0f, seq.residuals(f, k));
        const int rb =
            std::min(255, static_cast<int>(std::lround(r / abs_scale)));
        const int cam = seq.camera_masks(f, k) & 0x7F;
        xyzw[3] = static_cast<float>(cam << 8 | rb);
      }
      out.append(reinterpret_cast<const char*>(xyzw), 16);
    }
    for (int s = 0; s < apf; ++s) {
      const Eigen::Index row = f * apf + s;
      for (int c = 0; c < nc; ++c)
        AppendF32(&out, static_cast<float>(seq.analog.samples(row, c)));
    }
  }
  out.resize((out.size() + kBlockSize - 1) / kBlockSize * kBlockSize, '\0');
  return out;
}

void WriteC3d(const std::filesystem::path& path,
              const MarkerSequence& seq,
              const C3dWriteOptions& options) {
  const std::string bytes = EncodeC3d(seq, options);
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace exclone::capture
