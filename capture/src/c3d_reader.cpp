// C3D data section (FORMAT_NOTES.md §5–§10): resolves the layout from the
// parameters (with the header as fallback), then decodes every frame in one
// tight loop per (processor, storage) pair, chosen once per file, so there
// is no per-sample branch on the format, virtual call or allocation.
#include "exclone/capture/c3d.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

#include "c3d_internal.h"
#include "text_util.h"

namespace exclone::capture {
namespace {

constexpr std::size_t kBlockSize = 512;

std::string Lower(std::string s) {
  for (char& c : s)
    c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && (std::isspace(static_cast<unsigned char>(s[e - 1])) ||
                   s[e - 1] == '\0'))
    --e;
  return s.substr(b, e - b);
}

// ---- sample codecs: one per (processor, storage) -----------------------
struct IntelFloat {
  static constexpr std::size_t kSize = 4;
  static float Get(const std::uint8_t* p) {
    float f;
    std::memcpy(&f, p, 4);
    return f;
  }
};
struct MipsFloat {
  static constexpr std::size_t kSize = 4;
  static float Get(const std::uint8_t* p) {
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    u = __builtin_bswap32(u);
    float f;
    std::memcpy(&f, &u, 4);
    return f;
  }
};
struct DecFloat {
  static constexpr std::size_t kSize = 4;
  static float Get(const std::uint8_t* p) {
    // Swap the 16-bit halves; the exponent bias differs by 2 (÷4). An
    // all-zero word decodes to 0 either way.
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    u = (u >> 16) | (u << 16);
    float f;
    std::memcpy(&f, &u, 4);
    return f * 0.25f;
  }
};
struct LittleInt {
  static constexpr std::size_t kSize = 2;
  static float Get(const std::uint8_t* p) {
    std::int16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  static float GetUnsigned(const std::uint8_t* p) {
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
};
struct BigInt {
  static constexpr std::size_t kSize = 2;
  static float Get(const std::uint8_t* p) {
    return static_cast<std::int16_t>(p[0] << 8 | p[1]);
  }
  static float GetUnsigned(const std::uint8_t* p) {
    return static_cast<std::uint16_t>(p[0] << 8 | p[1]);
  }
};

struct Layout {
  const std::uint8_t* data = nullptr;  // first byte of frame 0
  std::size_t frame_bytes = 0;
  std::size_t point_bytes = 0;
  std::int64_t frames = 0;
  int points = 0;
  int channels = 0;
  int samples_per_frame = 0;
  double coord_scale = 1.0;     // raw → mm
  double residual_scale = 1.0;  // residual byte → mm
  bool unsigned_analog = false;
};

template <typename Codec>
void DecodePoints(const Layout& l, MarkerSequence* seq) {
  constexpr std::size_t E = Codec::kSize;
  const int m = l.points;
  const double cs = l.coord_scale;
  const float rs = static_cast<float>(l.residual_scale);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::int64_t f = 0; f < l.frames; ++f) {
    const std::uint8_t* p = l.data + f * l.frame_bytes;
    double* pos = seq->positions.data() + f * 3 * m;
    std::uint8_t* val = seq->valid.data() + f * m;
    float* res = seq->residuals.data() + f * m;
    std::uint16_t* cam = seq->camera_masks.data() + f * m;
    for (int k = 0; k < m; ++k, p += 4 * E) {
      const float x = Codec::Get(p);
      const float y = Codec::Get(p + E);
      const float z = Codec::Get(p + 2 * E);
      const float w = Codec::Get(p + 3 * E);
      // Negative 4th word = invalid (§5); also refuse non-finite
      // coordinates so a valid sample is never NaN.
      if (w >= 0.0f && std::isfinite(x) && std::isfinite(y) &&
          std::isfinite(z)) {
        const int wi = w < 65535.0f ? static_cast<int>(w) : 65535;
        pos[3 * k] = x * cs;
        pos[3 * k + 1] = y * cs;
        pos[3 * k + 2] = z * cs;
        val[k] = 1;
        res[k] = static_cast<float>(wi & 0xFF) * rs;
        cam[k] = static_cast<std::uint16_t>((wi >> 8) & 0x7F);
      } else {
        pos[3 * k] = pos[3 * k + 1] = pos[3 * k + 2] = nan;
        val[k] = 0;
        res[k] = -1.0f;
        cam[k] = 0;
      }
    }
  }
}

template <typename Codec, bool kUnsigned>
void DecodeAnalog(const Layout& l,
                  const std::vector<double>& offset,
                  const std::vector<double>& gain,
                  Eigen::MatrixXd* out) {
  // The file is frame/sample/channel-major, the matrix column-major: write
  // column by column over blocks of frames that stay in cache (~32 KiB of
  // input), so the stores are contiguous runs instead of a scatter with a
  // stride of #samples.
  constexpr std::size_t E = Codec::kSize;
  const std::int64_t rows = out->rows();
  const int nc = l.channels;
  const int apf = l.samples_per_frame;
  const std::int64_t block = std::max<std::int64_t>(
      1, static_cast<std::int64_t>(32768 /
                                   std::max<std::size_t>(1, l.frame_bytes)));
  double* o = out->data();
  for (std::int64_t f0 = 0; f0 < l.frames; f0 += block) {
    const std::int64_t f1 = std::min(l.frames, f0 + block);
    for (int c = 0; c < nc; ++c) {
      const double off = offset[c], g = gain[c];
      double* col = o + c * rows + f0 * apf;
      for (std::int64_t f = f0; f < f1; ++f) {
        const std::uint8_t* a =
            l.data + f * l.frame_bytes + l.point_bytes + c * E;
        for (int s = 0; s < apf; ++s, a += nc * E) {
          double raw;
          if constexpr (kUnsigned) {
            raw = Codec::GetUnsigned(a);
          } else {
            raw = Codec::Get(a);
          }
          *col++ = (raw - off) * g;
        }
      }
    }
  }
}

template <typename Codec>
void DecodeAnalogDispatch(const Layout& l,
                          const std::vector<double>& offset,
                          const std::vector<double>& gain,
                          Eigen::MatrixXd* out) {
  if constexpr (Codec::kSize == 2) {
    if (l.unsigned_analog) {
      DecodeAnalog<Codec, true>(l, offset, gain, out);
      return;
    }
  }
  DecodeAnalog<Codec, false>(l, offset, gain, out);
}

// ---- layout resolution ---------------------------------------------------
class Resolver {
 public:
  Resolver(C3dFile* file) : f_(*file) {}

  void Warn(const std::string& what) {
    f_.warnings.push_back(f_.path + ": " + what);
  }
  const C3dParameter* P(const char* g, const char* p) const {
    return f_.parameters.Find(g, p);
  }
  std::optional<std::int64_t> U(const char* g, const char* p) const {
    const C3dParameter* q = P(g, p);
    return q ? q->Unsigned(0) : std::nullopt;
  }
  std::optional<double> N(const char* g, const char* p) const {
    const C3dParameter* q = P(g, p);
    return q ? q->Number(0) : std::nullopt;
  }
  // GROUP:NAME, NAME2, NAME3 ... concatenated (labels beyond 255, §9).
  std::vector<std::string> StringsSeries(const char* g,
                                         const std::string& p) const {
    std::vector<std::string> out;
    for (int k = 1; k < 1000; ++k) {
      const std::string name = k == 1 ? p : p + std::to_string(k);
      const C3dParameter* q = f_.parameters.Find(g, name);
      if (!q) break;
      for (std::string& s : q->Strings()) out.push_back(Trim(s));
    }
    return out;
  }
  std::vector<double> NumbersSeries(const char* g,
                                    const std::string& p,
                                    bool as_unsigned) const {
    std::vector<double> out;
    for (int k = 1; k < 1000; ++k) {
      const std::string name = k == 1 ? p : p + std::to_string(k);
      const C3dParameter* q = f_.parameters.Find(g, name);
      if (!q) break;
      const std::size_t n = q->NumElements();
      for (std::size_t i = 0; i < n; ++i) {
        std::optional<double> v;
        if (as_unsigned) {
          auto u = q->Unsigned(i);
          if (u) v = static_cast<double>(*u);
        } else {
          v = q->Number(i);
        }
        out.push_back(v.value_or(0.0));
      }
    }
    return out;
  }

  C3dFile& f_;
};

double UnitsToMm(const std::string& units, bool* known) {
  const std::string u = Lower(Trim(units));
  *known = true;
  if (u.empty() || u == "mm" || u == "millimeters" || u == "millimetres")
    return 1.0;
  if (u == "cm") return 10.0;
  if (u == "dm") return 100.0;
  if (u == "m" || u == "meters" || u == "metres") return 1000.0;
  if (u == "in" || u == "inch" || u == "inches") return 25.4;
  if (u == "ft" || u == "feet") return 304.8;
  *known = false;
  return 1.0;
}

void ResolveLayout(C3dFile* file) {
  Resolver r(file);
  C3dFile& f = *file;
  const C3dHeader& h = f.header;

  // Points and storage.
  f.num_points = static_cast<int>(r.U("POINT", "USED").value_or(h.num_points));
  if (r.P("POINT", "USED") && f.num_points != h.num_points) {
    r.Warn("POINT:USED = " + std::to_string(f.num_points) +
           " but header word 2 = " + std::to_string(h.num_points) +
           "; using POINT:USED");
  }
  double scale = r.N("POINT", "SCALE").value_or(h.scale);
  if (!std::isfinite(scale) || scale == 0.0) {
    scale = std::isfinite(h.scale) && h.scale != 0.0f ? h.scale : 1.0;
    r.Warn("POINT:SCALE is 0 or missing; using " + std::to_string(scale));
  }
  if (r.P("POINT", "SCALE") && (scale < 0) != (h.scale < 0) &&
      h.scale != 0.0f) {
    r.Warn(
        "POINT:SCALE and header words 7-8 disagree in sign; storage "
        "follows POINT:SCALE");
  }
  f.point_scale = scale;
  f.float_storage = scale < 0;

  // Rates.
  f.point_rate = r.N("POINT", "RATE").value_or(h.frame_rate);
  if (!std::isfinite(f.point_rate) || f.point_rate < 0) f.point_rate = 0;

  // Analog layout: channels × samples per frame (§7).
  const int word3 = h.analog_values_per_frame;
  int apf = h.analog_samples_per_frame;
  int channels = 0;
  if (auto used = r.U("ANALOG", "USED")) {
    channels = static_cast<int>(*used);
  } else if (apf > 0) {
    channels = word3 / apf;
  }
  if (channels > 0) {
    if (apf == 0 || channels * apf != word3) {
      if (word3 > 0 && word3 % channels == 0) {
        const int derived = word3 / channels;
        if (derived != apf)
          r.Warn("header word 10 (" + std::to_string(apf) +
                 " analog samples per frame) disagrees with word 3 / "
                 "ANALOG:USED; using " +
                 std::to_string(derived));
        apf = derived;
      } else if (apf == 0) {
        r.Warn("ANALOG:USED = " + std::to_string(channels) +
               " but the header stores no analog samples per frame; "
               "ignoring the analog channels");
        channels = 0;
      }
    }
  } else {
    apf = 0;
  }
  f.analog_channels = channels;
  f.analog_samples_per_frame = apf;
  f.analog_rate = r.N("ANALOG", "RATE").value_or(f.point_rate * apf);
  if (!std::isfinite(f.analog_rate) || f.analog_rate < 0) f.analog_rate = 0;

  // Data start (unsigned block number, §1).
  std::int64_t ds = h.data_start;
  if (auto pds = r.U("POINT", "DATA_START"); pds && *pds != ds) {
    r.Warn("POINT:DATA_START = " + std::to_string(*pds) +
           " but header word 9 = " + std::to_string(ds) +
           "; using header word 9");
  }
  if (ds < 1) {
    std::ostringstream os;
    os << f.path << ": byte offset 16: corrupt header: data section at "
       << "block " << ds;
    throw IoError(os.str());
  }
  f.data_offset = static_cast<std::size_t>(ds - 1) * kBlockSize;

  // Frame count, rules of §8.
  std::int64_t declared = -1;
  if (const C3dParameter* pf = r.P("POINT", "FRAMES")) {
    if (auto v = pf->Unsigned(0)) declared = *v;
  }
  if (declared == 65535 || declared < 0) {
    const C3dParameter* s = r.P("TRIAL", "ACTUAL_START_FIELD");
    const C3dParameter* e = r.P("TRIAL", "ACTUAL_END_FIELD");
    auto lf = r.N("POINT", "LONG_FRAMES");
    if (declared == 65535 && lf && *lf > 65535 && *lf < 4.0e9) {
      declared = static_cast<std::int64_t>(std::llround(*lf));
    } else if (s && e && s->NumElements() >= 2 && e->NumElements() >= 2) {
      const std::int64_t start =
          s->Unsigned(0).value_or(0) | (s->Unsigned(1).value_or(0) << 16);
      const std::int64_t end =
          e->Unsigned(0).value_or(0) | (e->Unsigned(1).value_or(0) << 16);
      if (end >= start && (declared < 0 || end - start + 1 > 65535))
        declared = end - start + 1;
    }
  }
  if (declared < 0) {
    declared =
        h.last_frame >= h.first_frame ? h.last_frame - h.first_frame + 1 : 0;
  }
  f.declared_frames = declared;
  f.first_frame = h.first_frame;
  if (const C3dParameter* s = r.P("TRIAL", "ACTUAL_START_FIELD");
      s && s->NumElements() >= 2) {
    const std::int64_t start =
        s->Unsigned(0).value_or(0) | (s->Unsigned(1).value_or(0) << 16);
    if (start > 0) f.first_frame = start;
  }

  // Clamp to the data that is really there.
  const std::size_t elem = f.float_storage ? 4 : 2;
  const std::size_t frame_bytes = (static_cast<std::size_t>(f.num_points) * 4 +
                                   static_cast<std::size_t>(channels) * apf) *
                                  elem;
  std::int64_t frames = declared;
  if (frame_bytes == 0) {
    frames = 0;
  } else {
    const std::size_t avail =
        f.file_size > f.data_offset ? f.file_size - f.data_offset : 0;
    const std::int64_t present = static_cast<std::int64_t>(avail / frame_bytes);
    if (present < declared) {
      r.Warn("truncated file: " + std::to_string(declared) +
             " frames declared but the data section (byte " +
             std::to_string(f.data_offset) + " to " +
             std::to_string(f.file_size) + ") holds only " +
             std::to_string(present) + "; reading " + std::to_string(present));
      frames = present;
    }
  }
  const std::int64_t kMaxFrames =
      std::numeric_limits<int>::max() / std::max(1, apf);
  if (frames > kMaxFrames) {
    r.Warn("more than " + std::to_string(kMaxFrames) +
           " frames; reading the first " + std::to_string(kMaxFrames));
    frames = kMaxFrames;
  }
  f.frames = frames;

  // Units.
  const std::vector<std::string> units = r.StringsSeries("POINT", "UNITS");
  f.point_units = units.empty() ? "" : units[0];
  bool known = true;
  f.units_to_mm = UnitsToMm(f.point_units, &known);
  if (!known) {
    r.Warn("unknown POINT:UNITS '" + f.point_units +
           "'; positions left as stored");
  }
}

std::vector<std::string> UniqueLabels(std::vector<std::string> labels,
                                      int count,
                                      C3dFile* file) {
  labels.resize(count);
  for (int i = 0; i < count; ++i)
    if (labels[i].empty()) labels[i] = "point" + std::to_string(i + 1);
  if (internal::MakeUnique(&labels))
    file->warnings.push_back(file->path +
                             ": duplicate point labels renamed with _2, _3...");
  return labels;
}

void ReadEvents(const C3dFile& f, std::vector<MarkerEvent>* events) {
  const C3dParameters& ps = f.parameters;
  // EVENT group (§10): TIMES is [2, USED]: minutes, seconds.
  if (const C3dGroup* g = ps.FindGroup("EVENT")) {
    std::int64_t used = 0;
    if (const C3dParameter* u = g->Find("USED"))
      used = u->Unsigned(0).value_or(0);
    std::vector<std::string> labels, contexts;
    if (const C3dParameter* p = g->Find("LABELS")) labels = p->Strings();
    if (const C3dParameter* p = g->Find("CONTEXTS")) contexts = p->Strings();
    std::vector<double> times;
    if (const C3dParameter* p = g->Find("TIMES")) times = p->Numbers();
    used = std::min<std::int64_t>(used, times.size() / 2);
    for (std::int64_t e = 0; e < used; ++e) {
      MarkerEvent ev;
      ev.label =
          e < static_cast<std::int64_t>(labels.size()) ? Trim(labels[e]) : "";
      ev.context = e < static_cast<std::int64_t>(contexts.size())
                       ? Trim(contexts[e])
                       : "";
      ev.time = 60.0 * times[2 * e] + times[2 * e + 1];
      events->push_back(ev);
    }
  }
  // Header events, skipped when the EVENT group already holds the same one.
  const C3dHeader& h = f.header;
  const int n = std::min(h.num_events, 18);
  for (int e = 0; e < n; ++e) {
    MarkerEvent ev;
    ev.label = Trim(h.event_labels[e]);
    ev.time = h.event_times[e];
    if (!std::isfinite(ev.time)) continue;
    bool dup = false;
    for (const MarkerEvent& x : *events) {
      if (std::abs(x.time - ev.time) < 1e-4 &&
          x.label.compare(0, ev.label.size(), ev.label) == 0)
        dup = true;
    }
    if (!dup) events->push_back(ev);
  }
}

void FillMetadata(const C3dFile& f, MarkerSequence* seq) {
  auto& md = seq->metadata;
  const C3dParameters& ps = f.parameters;
  auto str = [&](const char* g, const char* p) -> std::string {
    const C3dParameter* q = ps.Find(g, p);
    if (!q) return "";
    if (q->type == C3dType::kChar) {
      std::string out;
      for (const std::string& s : q->Strings()) {
        if (Trim(s).empty()) continue;
        if (!out.empty()) out += " ";
        out += Trim(s);
      }
      return out;
    }
    std::string out;
    for (double v : q->Numbers()) {
      if (!out.empty()) out += ".";
      std::ostringstream os;
      os << v;
      out += os.str();
    }
    return out;
  };
  md["format"] = "c3d";
  md["processor"] = ToString(f.processor);
  md["storage"] = f.float_storage ? "float" : "int";
  md["units"] = f.point_units.empty() ? "mm" : f.point_units;
  md["manufacturer"] = str("MANUFACTURER", "COMPANY");
  md["software"] = str("MANUFACTURER", "SOFTWARE");
  std::string version = str("MANUFACTURER", "VERSION_LABEL");
  if (version.empty()) version = str("MANUFACTURER", "VERSION");
  md["software_version"] = version;
  std::ostringstream os;
  os.precision(9);
  os << f.point_scale;
  md["point_scale"] = os.str();
  md["declared_frames"] = std::to_string(f.declared_frames);
  for (auto it = md.begin(); it != md.end();) {
    it = it->second.empty() ? md.erase(it) : std::next(it);
  }
}

void DecodeData(C3dFile* file,
                const C3dReadOptions& options,
                const std::uint8_t* data,
                MarkerSequence* seq) {
  const C3dFile& f = *file;
  Layout l;
  l.data = data + f.data_offset;
  l.frames = f.frames;
  l.points = f.num_points;
  l.channels = f.analog_channels;
  l.samples_per_frame = f.analog_samples_per_frame;
  const std::size_t elem = f.float_storage ? 4 : 2;
  l.point_bytes = static_cast<std::size_t>(l.points) * 4 * elem;
  l.frame_bytes = l.point_bytes + static_cast<std::size_t>(l.channels) *
                                      l.samples_per_frame * elem;
  const double units = options.convert_units ? f.units_to_mm : 1.0;
  l.coord_scale = (f.float_storage ? 1.0 : f.point_scale) * units;
  l.residual_scale = std::abs(f.point_scale) * units;

  const int frames = static_cast<int>(f.frames);
  const int m = l.points;
  seq->positions.resize(frames, 3 * m);
  seq->valid.resize(frames, m);
  seq->residuals.resize(frames, m);
  seq->camera_masks.resize(frames, m);
  const bool big = f.processor == C3dProcessor::kMips;
  if (frames > 0 && m > 0) {
    if (f.float_storage) {
      switch (f.processor) {
        case C3dProcessor::kIntel:
          DecodePoints<IntelFloat>(l, seq);
          break;
        case C3dProcessor::kDec:
          DecodePoints<DecFloat>(l, seq);
          break;
        case C3dProcessor::kMips:
          DecodePoints<MipsFloat>(l, seq);
          break;
      }
    } else if (big) {
      DecodePoints<BigInt>(l, seq);
    } else {
      DecodePoints<LittleInt>(l, seq);
    }
  }

  // Analog channels.
  Resolver r(file);
  AnalogData& a = seq->analog;
  a.rate = f.analog_rate;
  const int nc = l.channels;
  a.labels = r.StringsSeries("ANALOG", "LABELS");
  a.labels.resize(std::max<std::size_t>(a.labels.size(), nc));
  a.labels.resize(nc);
  for (int c = 0; c < nc; ++c)
    if (a.labels[c].empty()) a.labels[c] = "analog" + std::to_string(c + 1);
  a.units = r.StringsSeries("ANALOG", "UNITS");
  a.units.resize(nc);
  if (!options.read_analog || nc == 0 || frames == 0) {
    a.samples.resize(0, nc);
    return;
  }
  std::string format;
  if (const C3dParameter* p = r.P("ANALOG", "FORMAT")) {
    auto s = p->Strings();
    if (!s.empty()) format = Lower(Trim(s[0]));
  }
  l.unsigned_analog = !f.float_storage && format == "unsigned";
  std::vector<double> offset =
      r.NumbersSeries("ANALOG", "OFFSET", l.unsigned_analog);
  std::vector<double> scale = r.NumbersSeries("ANALOG", "SCALE", false);
  offset.resize(std::max<std::size_t>(offset.size(), nc), 0.0);
  if (scale.size() < static_cast<std::size_t>(nc)) {
    if (!r.P("ANALOG", "SCALE") && nc > 0)
      r.Warn("ANALOG:SCALE missing; analog values left unscaled");
    scale.resize(nc, 1.0);
  }
  const double gen = r.N("ANALOG", "GEN_SCALE").value_or(1.0);
  std::vector<double> gain(nc);
  for (int c = 0; c < nc; ++c) gain[c] = scale[c] * gen;
  a.samples.resize(static_cast<Eigen::Index>(frames) * l.samples_per_frame, nc);
  if (f.float_storage) {
    switch (f.processor) {
      case C3dProcessor::kIntel:
        DecodeAnalogDispatch<IntelFloat>(l, offset, gain, &a.samples);
        break;
      case C3dProcessor::kDec:
        DecodeAnalogDispatch<DecFloat>(l, offset, gain, &a.samples);
        break;
      case C3dProcessor::kMips:
        DecodeAnalogDispatch<MipsFloat>(l, offset, gain, &a.samples);
        break;
    }
  } else if (big) {
    DecodeAnalogDispatch<BigInt>(l, offset, gain, &a.samples);
  } else {
    DecodeAnalogDispatch<LittleInt>(l, offset, gain, &a.samples);
  }
}

}  // namespace

bool C3dReadOptions::Check(std::string*) const { return true; }
bool C3dWriteOptions::Check(std::string* why) const {
  if (software.size() > 255) {
    if (why) *why = "software name longer than 255 characters";
    return false;
  }
  return true;
}

C3dRecording ParseC3d(const std::uint8_t* data,
                      std::size_t size,
                      const std::string& name,
                      const C3dReadOptions& options) {
  C3dRecording rec;
  rec.file = ParseC3dParameters(data, size, name, options.recover_parameters);
  C3dFile& f = rec.file;
  ResolveLayout(&f);
  MarkerSequence& seq = rec.sequence;
  Resolver r(&f);
  seq.labels =
      UniqueLabels(r.StringsSeries("POINT", "LABELS"), f.num_points, &f);
  std::vector<std::string> desc = r.StringsSeries("POINT", "DESCRIPTIONS");
  desc.resize(f.num_points);
  seq.descriptions = std::move(desc);
  seq.frame_rate = f.point_rate;
  seq.first_frame = f.first_frame;
  DecodeData(&f, options, data, &seq);
  ReadEvents(f, &seq.events);
  FillMetadata(f, &seq);
  for (const std::string& w : f.warnings) LogWarning(w);
  return rec;
}

C3dPointRecord ReadC3dPointRecord(const std::uint8_t* data,
                                  std::size_t size,
                                  const C3dFile& file,
                                  std::int64_t frame,
                                  int point) {
  const std::size_t elem = file.float_storage ? 4 : 2;
  const std::size_t frame_bytes =
      (static_cast<std::size_t>(file.num_points) * 4 +
       static_cast<std::size_t>(file.analog_channels) *
           file.analog_samples_per_frame) *
      elem;
  if (frame < 0 || point < 0 || point >= file.num_points ||
      frame >= file.frames) {
    throw InvalidInputError("ReadC3dPointRecord: frame " +
                            std::to_string(frame) + " point " +
                            std::to_string(point) + " out of range");
  }
  const std::size_t at = file.data_offset + frame * frame_bytes +
                         static_cast<std::size_t>(point) * 4 * elem;
  if (at + 4 * elem > size)
    throw InvalidInputError("ReadC3dPointRecord: sample past the data");
  const std::uint8_t* p = data + at;
  float v[4];
  for (int c = 0; c < 4; ++c) {
    if (file.float_storage) {
      v[c] = internal::DecodeFloat(p + 4 * c, file.processor);
    } else {
      v[c] = file.processor == C3dProcessor::kMips ? BigInt::Get(p + 2 * c)
                                                   : LittleInt::Get(p + 2 * c);
    }
  }
  const double k = file.float_storage ? 1.0 : file.point_scale;
  return {v[0] * k, v[1] * k, v[2] * k, v[3]};
}

namespace {

// Reads a whole file into a per-thread buffer that is kept between calls
// (up to kKeepBytes): a fresh buffer per call costs a zero-fill and a page
// fault per 4 KiB, which took longer than decoding the file.
constexpr std::size_t kKeepBytes = std::size_t(64) << 20;

struct FileBuffer {
  std::unique_ptr<std::uint8_t[]> data;
  std::size_t capacity = 0;
};

// Returns the file size, or nullopt if the file cannot be read this way.
std::optional<std::size_t> ReadWholeFile(const std::filesystem::path& path,
                                         FileBuffer* buffer) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;
  struct stat st;
  std::optional<std::size_t> result;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size >= 0) {
    const std::size_t size = static_cast<std::size_t>(st.st_size);
    if (size > buffer->capacity) {
      buffer->data.reset(new std::uint8_t[size]);
      buffer->capacity = size;
    }
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::read(fd, buffer->data.get() + done, size - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    if (done == size) result = size;
  }
  ::close(fd);
  return result;
}

}  // namespace

C3dRecording ReadC3d(const std::filesystem::path& path,
                     const C3dReadOptions& options) {
  thread_local FileBuffer buffer;
  if (auto size = ReadWholeFile(path, &buffer)) {
    C3dRecording rec =
        ParseC3d(buffer.data.get(), *size, path.string(), options);
    if (buffer.capacity > kKeepBytes) {
      buffer.data.reset();
      buffer.capacity = 0;
    }
    return rec;
  }
  // Not a regular readable file: this reports the error (or reads a pipe).
  const std::string bytes = ReadFileToString(path);
  return ParseC3d(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                  bytes.size(), path.string(), options);
}

}  // namespace exclone::capture
