// Faces and recordings from files or built-in specs (inputs.h).
#include "exclone/pipeline/inputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "exclone/capture/recording_io.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/synthetic_recording.h"

namespace exclone::pipeline {
namespace fs = std::filesystem;
namespace {

constexpr const char* kBuiltin = "builtin:";

struct Spec {
  std::string name;
  std::map<std::string, std::string> keys;
};

// "builtin:NAME,k=v,k=v" -> {NAME, {k: v}}; unknown keys are refused by the
// callers so a typo never silently falls back to a default.
Spec ParseSpec(const std::string& spec) {
  Spec out;
  std::istringstream is(spec.substr(std::string(kBuiltin).size()));
  std::string item;
  bool first = true;
  while (std::getline(is, item, ',')) {
    if (first) {
      out.name = item;
      first = false;
      continue;
    }
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw InvalidInputError("'" + spec + "': expected key=value, got '" +
                              item + "'");
    }
    out.keys[item.substr(0, eq)] = item.substr(eq + 1);
  }
  if (out.name.empty()) {
    throw InvalidInputError("'" + spec + "': no name after builtin:");
  }
  return out;
}

void RefuseUnknownKeys(const std::string& spec, const Spec& s,
                       const std::vector<std::string>& allowed) {
  for (const auto& [k, v] : s.keys) {
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InvalidInputError("'" + spec + "': unknown key '" + k +
                              "' (known: " + list + ")");
    }
  }
}

double ToDouble(const std::string& spec, const std::string& key,
                const std::string& value) {
  try {
    std::size_t used = 0;
    const double d = std::stod(value, &used);
    if (used == value.size() && std::isfinite(d)) return d;
  } catch (const std::exception&) {
  }
  throw InvalidInputError("'" + spec + "': " + key + "='" + value +
                          "' is not a number");
}

int ToInt(const std::string& spec, const std::string& key,
          const std::string& value) {
  const double d = ToDouble(spec, key, value);
  if (d != std::floor(d) || std::abs(d) > 1e9) {
    throw InvalidInputError("'" + spec + "': " + key + "='" + value +
                            "' is not an integer");
  }
  return static_cast<int>(d);
}

synth::HeadOptions HeadFromKeys(const std::string& spec, const Spec& s,
                                const std::string& style) {
  synth::HeadOptions h;
  h.style = synth::ParseStyle(style);
  if (auto it = s.keys.find("tessellation"); it != s.keys.end()) {
    h.tessellation = synth::ParseTessellation(it->second);
  }
  if (auto it = s.keys.find("resolution"); it != s.keys.end()) {
    h.resolution = ToInt(spec, "resolution", it->second);
  }
  if (auto it = s.keys.find("seed"); it != s.keys.end()) {
    h.seed = static_cast<std::uint64_t>(ToInt(spec, "seed", it->second));
  }
  std::string why;
  if (!h.Check(&why)) throw InvalidInputError("'" + spec + "': " + why);
  return h;
}

}  // namespace

bool IsBuiltinSpec(const std::string& spec) {
  return spec.rfind(kBuiltin, 0) == 0;
}

synth::HeadOptions ParseBuiltinFace(const std::string& spec) {
  if (!IsBuiltinSpec(spec)) {
    throw InvalidInputError("'" + spec + "' is not a builtin: spec");
  }
  const Spec s = ParseSpec(spec);
  RefuseUnknownKeys(spec, s, {"tessellation", "resolution", "seed"});
  return HeadFromKeys(spec, s, s.name);
}

std::string FaceName(const std::string& spec) {
  if (!IsBuiltinSpec(spec)) return fs::path(spec).stem().string();
  const synth::HeadOptions h = ParseBuiltinFace(spec);
  std::string name = synth::StyleName(h.style);
  if (h.tessellation != synth::Tessellation::kRegular) {
    name += "-" + synth::TessellationName(h.tessellation);
  }
  if (h.resolution != 96) name += "-" + std::to_string(h.resolution);
  return name;
}

FaceInput LoadFace(const std::string& spec, const std::string& name,
                   const fs::path& landmarks) {
  FaceInput f;
  f.spec = spec;
  f.name = name.empty() ? FaceName(spec) : name;
  f.landmarks = landmarks;
  if (IsBuiltinSpec(spec)) {
    f.head_options = ParseBuiltinFace(spec);
    f.head = synth::MakeHead(*f.head_options);
    f.mesh = f.head->mesh;
  } else {
    f.mesh = ReadMesh(spec);
  }
  return f;
}

std::string RecordingName(const std::string& spec) {
  if (!IsBuiltinSpec(spec)) return fs::path(spec).stem().string();
  return ParseSpec(spec).name;
}

RecordingInput LoadRecording(const std::string& spec, const fs::path& map,
                             const std::string& name) {
  RecordingInput r;
  r.spec = spec;
  r.name = name.empty() ? RecordingName(spec) : name;
  if (IsBuiltinSpec(spec)) {
    const Spec s = ParseSpec(spec);
    if (s.name != "tour") {
      throw InvalidInputError("'" + spec +
                              "': the built-in recording is builtin:tour");
    }
    RefuseUnknownKeys(spec, s,
                      {"frames", "noise", "dropout", "seed", "style",
                       "resolution", "tessellation"});
    auto get = [&](const std::string& k) -> const std::string* {
      auto it = s.keys.find(k);
      return it == s.keys.end() ? nullptr : &it->second;
    };
    const std::string style = get("style") ? *get("style") : "human";
    Spec head_keys = s;
    head_keys.keys.erase("frames");
    head_keys.keys.erase("noise");
    head_keys.keys.erase("dropout");
    head_keys.keys.erase("style");
    const synth::HeadOptions ho = HeadFromKeys(spec, head_keys, style);
    synth::Performance perf = synth::DefaultPerformance();
    if (const std::string* v = get("frames")) {
      const int n = ToInt(spec, "frames", *v);
      if (n < 2) throw InvalidInputError("'" + spec + "': frames must be >= 2");
      perf.frame_rate = (n - 1) / perf.duration;
    }
    synth::RecordingOptions ro;
    if (const std::string* v = get("noise")) ro.noise_mm = ToDouble(spec, "noise", *v);
    if (const std::string* v = get("dropout")) {
      ro.dropout_fraction = ToDouble(spec, "dropout", *v);
    }
    if (const std::string* v = get("seed")) {
      ro.seed = static_cast<std::uint64_t>(ToInt(spec, "seed", *v));
    }
    std::string why;
    if (!ro.Check(&why)) throw InvalidInputError("'" + spec + "': " + why);
    const synth::SynthHead head = synth::MakeHead(ho);
    synth::SyntheticRecording rec = synth::MakeRecording(
        head, synth::DefaultMarkerLayout(ho.style), perf, ro);
    r.builtin_map = solve::ParseMarkerMap(synth::MarkerMapJson(rec),
                                          spec + " (generator's marker map)");
    r.sequence = std::move(rec.markers);
    r.weights = std::move(rec.weights);
    r.head_options = ho;
  } else {
    capture::RecordingReadResult rec = capture::ReadRecording(spec);
    r.sequence = std::move(rec.sequence);
    r.warnings = std::move(rec.warnings);
  }
  if (!map.empty()) {
    r.map = solve::ReadMarkerMap(map);
    r.map_path = map;
  }
  return r;
}

void ContentHash::Add(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    h_ ^= p[i];
    h_ *= 1099511628211ull;
  }
}

void ContentHash::Add(const std::string& text) {
  const std::uint64_t n = text.size();
  Add(&n, sizeof n);  // length first: "ab"+"c" differs from "a"+"bc"
  Add(text.data(), text.size());
}

void ContentHash::Add(const Mesh& mesh) {
  const std::int64_t nv = mesh.positions.rows();
  Add(&nv, sizeof nv);
  Add(mesh.positions.data(),
      sizeof(double) * static_cast<std::size_t>(mesh.positions.size()));
  const MeshTopology& t = mesh.topology;
  const std::int64_t nf = t.num_faces();
  Add(&nf, sizeof nf);
  for (int f = 0; f < t.num_faces(); ++f) {
    const std::int32_t size = t.FaceSize(FaceId(f));
    Add(&size, sizeof size);
    for (int v : t.FaceVertices(FaceId(f))) {
      const std::int32_t id = v;
      Add(&id, sizeof id);
    }
  }
}

void ContentHash::AddFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  Add(ss.str());
}

std::string ContentHash::Hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx",
                static_cast<unsigned long long>(h_));
  return buf;
}

}  // namespace exclone::pipeline
