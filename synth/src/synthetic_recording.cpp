// Synthetic marker recordings of the procedural heads with exact truth.
#include "exclone/synth/synthetic_recording.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/expressions.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "head_model.h"
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace exclone::synth {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Box–Muller on our own uniform numbers, so noise is identical across
// standard libraries.
double Normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform01(rng);  // (0, 1]
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * 3.14159265358979 * u2);
}

// C1 cubic ease between two keys.
double Ease(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Index i of the key segment [i, i+1] holding t and the eased fraction.
template <typename Key>
std::pair<int, double> Segment(const std::vector<Key>& keys, double t) {
  if (t <= keys.front().time) return {0, 0.0};
  if (t >= keys.back().time) return {static_cast<int>(keys.size()) - 1, 0.0};
  int i = 0;
  while (keys[i + 1].time < t) ++i;
  const double span = keys[i + 1].time - keys[i].time;
  return {i, span > 0 ? Ease((t - keys[i].time) / span) : 1.0};
}

std::vector<double> KeyWeights(const WeightKey& key) {
  std::vector<double> w(ExpressionNames().size(), 0.0);
  for (const auto& [name, value] : key.weights) {
    const int i = FindExpression(name);
    if (i >= 0) w[i] = value;
  }
  return w;
}

Eigen::Quaterniond EulerDeg(const Vec3& deg) {
  return Eigen::AngleAxisd(deg.z() * kDeg, Vec3::UnitZ()) *
         Eigen::AngleAxisd(deg.y() * kDeg, Vec3::UnitY()) *
         Eigen::AngleAxisd(deg.x() * kDeg, Vec3::UnitX());
}

// Marker site from (θ, e) angles in degrees.
Vec2 FromAngles(double azimuth_deg, double elevation_deg) {
  return {internal::UFromTheta(azimuth_deg * kDeg),
          internal::VFromElevation(elevation_deg * kDeg)};
}

Vec2 FromMouth(HeadStyle style, double fraction, double de_deg) {
  const internal::StyleParams& p = internal::Params(style);
  return {internal::UFromTheta(fraction * p.mouth_half_theta),
          internal::VFromElevation(p.mouth_e + de_deg * kDeg)};
}

const SynthHead& LandmarkHead(HeadStyle style) {
  // Landmarks are surface points, independent of the tessellation: a coarse
  // head answers them cheaply.
  static std::vector<SynthHead> heads = [] {
    std::vector<SynthHead> all;
    for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kBigEars,
                        HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
      HeadOptions o;
      o.style = s;
      o.resolution = 32;
      all.push_back(MakeHead(o));
    }
    return all;
  }();
  return heads[static_cast<int>(style)];
}

Vec2 FromLandmark(HeadStyle style, const std::string& name) {
  return LandmarkHead(style).Landmark(name).parameter;
}

}  // namespace

int MarkerLayout::num_rigid() const {
  return static_cast<int>(std::count_if(markers.begin(), markers.end(),
                                        [](auto& m) { return m.rigid; }));
}

MarkerLayout ParseMarkerLayout(const std::string& json,
                               const std::string& name,
                               HeadStyle style) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json);
  } catch (const nlohmann::json::exception& e) {
    throw IoError(name + ": " + e.what());
  }
  if (!j.contains("markers") || !j["markers"].is_array()) {
    throw IoError(name + ": no \"markers\" array");
  }
  MarkerLayout layout;
  std::set<std::string> labels;
  int index = 0;
  for (const auto& m : j["markers"]) {
    const std::string where = name + ": marker " + std::to_string(index++);
    try {
      MarkerSite site;
      if (!m.contains("label")) throw IoError(where + ": no \"label\"");
      site.label = m["label"].get<std::string>();
      if (!labels.insert(site.label).second) {
        throw IoError(where + ": duplicate label '" + site.label + "'");
      }
      site.rigid = m.value("rigid", false);
      site.lip_side = m.value("lip_side", 0);
      if (m.contains("landmark")) {
        const std::string lm = m["landmark"].get<std::string>();
        const auto& names = LandmarkNames();
        if (std::find(names.begin(), names.end(), lm) == names.end()) {
          throw IoError(where + ": unknown landmark '" + lm + "'");
        }
        site.parameter = FromLandmark(style, lm);
      } else if (m.contains("angles_deg")) {
        site.parameter = FromAngles(m["angles_deg"].at(0).get<double>(),
                                    m["angles_deg"].at(1).get<double>());
      } else if (m.contains("mouth")) {
        site.parameter = FromMouth(style, m["mouth"].at(0).get<double>(),
                                   m["mouth"].at(1).get<double>());
      } else if (m.contains("parameter")) {
        site.parameter = Vec2(m["parameter"].at(0).get<double>(),
                              m["parameter"].at(1).get<double>());
      } else {
        throw IoError(where + " ('" + site.label +
                      "'): needs landmark, angles_deg, mouth or parameter");
      }
      layout.markers.push_back(site);
    } catch (const nlohmann::json::exception& e) {
      throw IoError(where + ": " + e.what());
    }
  }
  return layout;
}

MarkerLayout ReadMarkerLayout(const std::filesystem::path& path,
                              HeadStyle style) {
  return ParseMarkerLayout(ReadFileToString(path), path.string(), style);
}

std::string MarkerLayoutJson(const MarkerLayout& layout) {
  nlohmann::json j;
  j["markers"] = nlohmann::json::array();
  for (const MarkerSite& m : layout.markers) {
    nlohmann::json s = {{"label", m.label},
                        {"parameter", {m.parameter.x(), m.parameter.y()}}};
    if (m.lip_side) s["lip_side"] = m.lip_side;
    if (m.rigid) s["rigid"] = true;
    j["markers"].push_back(s);
  }
  return j.dump(2) + "\n";
}

MarkerLayout DefaultMarkerLayout(HeadStyle style) {
  // (label, form, a, b): form 'A' angles in degrees, 'M' mouth-relative,
  // 'L' landmark (a, b unused), 'R' rigid angles.
  struct Row {
    const char* label;
    char form;
    double a, b;
    const char* lm;
  };
  const Row rows[] = {
      {"brow_C", 'A', 0, 24, nullptr},
      {"brow_inner_L", 'A', 12, 23, nullptr},
      {"brow_inner_R", 'A', -12, 23, nullptr},
      {"brow_mid_L", 'A', 22, 26, nullptr},
      {"brow_mid_R", 'A', -22, 26, nullptr},
      {"brow_outer_L", 'A', 32, 23, nullptr},
      {"brow_outer_R", 'A', -32, 23, nullptr},
      {"lower_lid_L", 'A', 21, 11, nullptr},
      {"lower_lid_R", 'A', -21, 11, nullptr},
      {"eye_outer_L", 'A', 33, 14, nullptr},
      {"eye_outer_R", 'A', -33, 14, nullptr},
      {"cheekbone_L", 'A', 38, 3, nullptr},
      {"cheekbone_R", 'A', -38, 3, nullptr},
      {"cheek_L", 'A', 28, -5, nullptr},
      {"cheek_R", 'A', -28, -5, nullptr},
      {"cheek_lower_L", 'A', 33, -21, nullptr},
      {"cheek_lower_R", 'A', -33, -21, nullptr},
      {"jaw_L", 'A', 48, -33, nullptr},
      {"jaw_R", 'A', -48, -33, nullptr},
      {"nose_bridge", 'L', 0, 0, "nose_top"},
      {"nose_tip", 'L', 0, 0, "nose_tip"},
      {"nostril_L", 'L', 0, 0, "nose_bottom_left"},
      {"nostril_R", 'L', 0, 0, "nose_bottom_right"},
      {"nasolabial_L", 'M', 1.3, 6, nullptr},
      {"nasolabial_R", 'M', -1.3, 6, nullptr},
      {"upper_lip", 'L', 0, 0, "lip_top"},
      {"upper_lip_L", 'M', 0.5, 1.7, nullptr},
      {"upper_lip_R", 'M', -0.5, 1.7, nullptr},
      {"mouth_corner_L", 'L', 0, 0, "mouth_corner_left"},
      {"mouth_corner_R", 'L', 0, 0, "mouth_corner_right"},
      {"lower_lip", 'M', 0, -2.3, nullptr},
      {"lower_lip_L", 'M', 0.5, -2.3, nullptr},
      {"lower_lip_R", 'M', -0.5, -2.3, nullptr},
      {"mentolabial", 'L', 0, 0, "lip_bottom"},
      {"chin", 'L', 0, 0, "chin"},
      {"chin_L", 'M', 0.8, -19, nullptr},
      {"chin_R", 'M', -0.8, -19, nullptr},
      {"mouth_outer_L", 'M', 1.45, -3, nullptr},
      {"mouth_outer_R", 'M', -1.45, -3, nullptr},
      {"under_chin", 'A', 0, -56, nullptr},
      {"forehead_C", 'R', 0, 55, nullptr},
      {"forehead_L", 'R', 16, 52, nullptr},
      {"forehead_R", 'R', -16, 52, nullptr},
      {"temple_L", 'R', 62, 22, nullptr},
      {"temple_R", 'R', -62, 22, nullptr},
  };
  MarkerLayout layout;
  for (const Row& r : rows) {
    MarkerSite s;
    s.label = r.label;
    switch (r.form) {
      case 'L':
        s.parameter = FromLandmark(style, r.lm);
        break;
      case 'M':
        s.parameter = FromMouth(style, r.a, r.b);
        break;
      default:
        s.parameter = FromAngles(r.a, r.b);
        break;
    }
    s.rigid = r.form == 'R';
    layout.markers.push_back(s);
  }
  return layout;
}

int Performance::num_frames() const {
  return static_cast<int>(std::lround(duration * frame_rate)) + 1;
}

std::vector<double> Performance::WeightsAt(double t) const {
  if (weight_keys.empty()) return std::vector<double>(ExpressionNames().size());
  const auto [i, f] = Segment(weight_keys, t);
  std::vector<double> w = KeyWeights(weight_keys[i]);
  if (f > 0) {
    const std::vector<double> b = KeyWeights(weight_keys[i + 1]);
    for (std::size_t k = 0; k < w.size(); ++k) w[k] += f * (b[k] - w[k]);
  }
  return w;
}

Rigid3 Performance::MotionAt(double t) const {
  Rigid3 r;
  if (pose_keys.empty()) return r;
  const auto [i, f] = Segment(pose_keys, t);
  const PoseKey& a = pose_keys[i];
  const PoseKey& b = f > 0 ? pose_keys[i + 1] : a;
  r.rotation = EulerDeg(a.rotation_deg).slerp(f, EulerDeg(b.rotation_deg));
  r.translation = a.translation_mm + f * (b.translation_mm - a.translation_mm);
  return r;
}

bool Performance::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(frame_rate > 0) || !std::isfinite(frame_rate)) {
    return fail("frame_rate must be positive");
  }
  if (!(duration > 0) || !std::isfinite(duration) || num_frames() > 1000000) {
    return fail("duration must be positive (and under 10^6 frames)");
  }
  for (std::size_t i = 0; i < weight_keys.size(); ++i) {
    if (!std::isfinite(weight_keys[i].time) ||
        (i && weight_keys[i].time < weight_keys[i - 1].time)) {
      return fail("weight keys must be sorted by time (key " +
                  std::to_string(i) + ")");
    }
    for (const auto& [name, value] : weight_keys[i].weights) {
      if (FindExpression(name) < 0) {
        return fail("unknown expression '" + name + "' in key " +
                    std::to_string(i));
      }
      if (!std::isfinite(value)) return fail("non-finite weight of " + name);
    }
  }
  for (std::size_t i = 0; i < pose_keys.size(); ++i) {
    if (!std::isfinite(pose_keys[i].time) ||
        (i && pose_keys[i].time < pose_keys[i - 1].time)) {
      return fail("head motion keys must be sorted by time (key " +
                  std::to_string(i) + ")");
    }
    if (!pose_keys[i].rotation_deg.allFinite() ||
        !pose_keys[i].translation_mm.allFinite()) {
      return fail("non-finite head motion in key " + std::to_string(i));
    }
  }
  return true;
}

Performance DefaultPerformance() {
  Performance p;
  p.frame_rate = 60;
  p.duration = 4.0;
  using W = std::vector<std::pair<std::string, double>>;
  p.weight_keys = {
      {0.0, W{}},
      {0.4, W{{"jaw_open", 1.0}}},
      {0.8, W{{"smile_left", 1.0}, {"smile_right", 1.0}}},
      {1.2, W{{"smile_left", 1.0}}},
      {1.6, W{{"brow_raise", 1.0}, {"jaw_open", 0.3}}},
      {2.0, W{{"brow_furrow", 1.0}, {"frown", 0.7}}},
      {2.4, W{{"pucker", 1.0}}},
      {2.8, W{{"surprise", 1.0}}},
      {3.2, W{{"squint", 1.0}, {"lip_corner_down", 0.8}}},
      {3.6, W{{"cheek_puff", 0.8}, {"nose_wrinkle", 0.5}}},
      {4.0, W{}},
  };
  p.pose_keys = {
      {0.0, Vec3(0, 0, 0), Vec3(0, 0, 0)},
      {1.0, Vec3(6, 10, 2), Vec3(15, 5, -10)},
      {2.0, Vec3(-4, -8, -3), Vec3(-10, -5, 12)},
      {3.0, Vec3(-6, 4, 2), Vec3(5, 8, -5)},
      {4.0, Vec3(0, 0, 0), Vec3(0, 0, 0)},
  };
  return p;
}

Performance ParsePerformance(const std::string& json, const std::string& name) {
  Performance p;
  try {
    const nlohmann::json j = nlohmann::json::parse(json);
    p.frame_rate = j.value("frame_rate", p.frame_rate);
    p.duration = j.value("duration", p.duration);
    p.weight_keys.clear();
    const nlohmann::json keys = j.value("keys", nlohmann::json::array());
    for (const auto& k : keys) {
      WeightKey key;
      key.time = k.at("time").get<double>();
      // Keep the object alive: items() only refers to it.
      const nlohmann::json weights =
          k.value("weights", nlohmann::json::object());
      for (const auto& [n, v] : weights.items()) {
        key.weights.emplace_back(n, v.get<double>());
      }
      p.weight_keys.push_back(key);
    }
    p.pose_keys.clear();
    const nlohmann::json motion =
        j.value("head_motion", nlohmann::json::array());
    for (const auto& k : motion) {
      PoseKey key;
      key.time = k.at("time").get<double>();
      if (k.contains("rotation_deg")) {
        for (int i = 0; i < 3; ++i)
          key.rotation_deg[i] = k["rotation_deg"].at(i);
      }
      if (k.contains("translation_mm")) {
        for (int i = 0; i < 3; ++i) {
          key.translation_mm[i] = k["translation_mm"].at(i);
        }
      }
      p.pose_keys.push_back(key);
    }
  } catch (const nlohmann::json::exception& e) {
    throw IoError(name + ": " + e.what());
  }
  std::string why;
  if (!p.Check(&why)) throw IoError(name + ": " + why);
  return p;
}

Performance ReadPerformance(const std::filesystem::path& path) {
  return ParsePerformance(ReadFileToString(path), path.string());
}

std::string PerformanceJson(const Performance& p) {
  nlohmann::json j;
  j["frame_rate"] = p.frame_rate;
  j["duration"] = p.duration;
  j["keys"] = nlohmann::json::array();
  for (const WeightKey& k : p.weight_keys) {
    nlohmann::json w = nlohmann::json::object();
    for (const auto& [n, v] : k.weights) w[n] = v;
    j["keys"].push_back({{"time", k.time}, {"weights", w}});
  }
  j["head_motion"] = nlohmann::json::array();
  for (const PoseKey& k : p.pose_keys) {
    j["head_motion"].push_back(
        {{"time", k.time},
         {"rotation_deg",
          {k.rotation_deg.x(), k.rotation_deg.y(), k.rotation_deg.z()}},
         {"translation_mm",
          {k.translation_mm.x(), k.translation_mm.y(), k.translation_mm.z()}}});
  }
  return j.dump(2) + "\n";
}

bool RecordingOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(noise_mm >= 0) || !std::isfinite(noise_mm)) {
    return fail("noise_mm must be ≥ 0");
  }
  if (!(dropout_fraction >= 0 && dropout_fraction < 0.9)) {
    return fail("dropout_fraction must be in [0, 0.9)");
  }
  if (!(dropout_mean_frames >= 1) || !std::isfinite(dropout_mean_frames)) {
    return fail("dropout_mean_frames must be ≥ 1");
  }
  return true;
}

SurfacePoint LocateParameter(const SynthHead& head,
                             const Vec2& uv,
                             int lip_side) {
  const Triangles& tris = head.mesh.topology.triangles();
  Vec2 q(uv.x() - std::floor(uv.x()), uv.y() - 1e-9 * lip_side);
  SurfacePoint best;
  double best_slack = -std::numeric_limits<double>::infinity();
  for (int t = 0; t < tris.rows(); ++t) {
    Vec2 a = head.parameters[tris(t, 0)];
    Vec2 b = head.parameters[tris(t, 1)];
    Vec2 c = head.parameters[tris(t, 2)];
    if (tris(t, 0) == 0 || tris(t, 1) == 0 || tris(t, 2) == 0) continue;
    // Triangles across the u seam: unwrap b and c next to a, then move the
    // whole triangle to the query's side.
    for (Vec2* p : {&b, &c}) {
      if (p->x() - a.x() > 0.5) p->x() -= 1;
      if (a.x() - p->x() > 0.5) p->x() += 1;
    }
    const double shift =
        q.x() - a.x() > 0.5 ? 1.0 : (a.x() - q.x() > 0.5 ? -1.0 : 0.0);
    a.x() += shift;
    b.x() += shift;
    c.x() += shift;
    Eigen::Matrix2d m;
    m << b - a, c - a;
    if (std::abs(m.determinant()) < 1e-18) continue;
    const Vec2 w = m.inverse() * (q - a);
    const double slack = std::min({1 - w.sum(), w.x(), w.y()});
    if (slack > best_slack) {
      best_slack = slack;
      best.triangle = TriangleId(t);
      best.barycentric = Vec3(1 - w.sum(), w.x(), w.y());
    }
    if (slack >= 0) break;
  }
  if (best_slack < -1e-9) {
    throw InvalidInputError(
        "LocateParameter: no triangle of the head contains (" +
        std::to_string(uv.x()) + ", " + std::to_string(uv.y()) + ")");
  }
  best.barycentric = best.barycentric.cwiseMax(0.0);
  best.barycentric /= best.barycentric.sum();
  return best;
}

SyntheticRecording MakeRecording(const SynthHead& head,
                                 const MarkerLayout& layout,
                                 const Performance& performance,
                                 const RecordingOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("MakeRecording: " + why);
  if (!performance.Check(&why)) {
    throw InvalidInputError("MakeRecording: performance: " + why);
  }
  if (layout.markers.empty()) {
    throw InvalidInputError("MakeRecording: the marker layout is empty");
  }
  SyntheticRecording rec;
  const MeshTopology& topo = head.mesh.topology;
  for (const MarkerSite& site : layout.markers) {
    MarkerBinding b;
    b.label = site.label;
    b.parameter = site.parameter;
    b.rigid = site.rigid;
    b.point = LocateParameter(head, site.parameter, site.lip_side);
    int k = 0;
    b.point.barycentric.maxCoeff(&k);
    b.nearest_vertex = VertexId(topo.triangles()(b.point.triangle.value(), k));
    rec.marker_map.push_back(b);
  }

  const int frames = performance.num_frames();
  const int n = head.mesh.num_vertices();
  const int m = static_cast<int>(layout.markers.size());
  rec.dense.frame_rate = performance.frame_rate;
  rec.dense.Resize(frames, n);
  MarkerSequence& clean = rec.clean_markers;
  for (const MarkerSite& s : layout.markers) {
    clean.labels.push_back(s.label);
    clean.descriptions.push_back(s.rigid ? "rigid head marker" : "face marker");
  }
  clean.frame_rate = performance.frame_rate;
  clean.first_frame = 1;
  clean.Allocate(frames);
  clean.metadata["source"] = "exclone synthetic recording";
  clean.metadata["head_style"] = StyleName(head.style);
  clean.metadata["head_vertices"] = std::to_string(n);
  clean.metadata["units"] = "mm";

  for (int f = 0; f < frames; ++f) {
    const double t = f / performance.frame_rate;
    const std::vector<double> w = performance.WeightsAt(t);
    Vertices x = head.mesh.positions;
    for (int e = 0; e < head.expressions.size(); ++e) {
      const int k = FindExpression(head.expressions.names[e]);
      if (k >= 0 && w[k] != 0) x += w[k] * head.expressions.deltas[e];
    }
    rec.dense.SetFrame(f, x);
    rec.weights.push_back(w);
    const Rigid3 pose =
        options.capture_from_head_rest * performance.MotionAt(t);
    rec.capture_from_head.push_back(pose);
    for (int i = 0; i < m; ++i) {
      const Vec3 p_cm = Evaluate(topo, x, rec.marker_map[i].point);
      clean.SetPosition(f, MarkerId(i), pose.Apply(Vec3(10.0 * p_cm)));
      clean.residuals(f, i) = 0.0f;
    }
  }

  // Noise, then dropout bursts: a two-state Markov chain per marker whose
  // stationary missing fraction is dropout_fraction and whose mean burst is
  // dropout_mean_frames (leave a burst with p = 1/L, enter one with
  // p = q/(L(1 − q))).
  rec.markers = clean;
  std::mt19937_64 rng(options.seed);
  const double q = options.dropout_fraction;
  const double leave = 1.0 / options.dropout_mean_frames;
  const double enter = q > 0 ? q * leave / (1 - q) : 0.0;
  for (int i = 0; i < m; ++i) {
    bool missing = q > 0 && Uniform01(rng) < q;
    for (int f = 0; f < frames; ++f) {
      Vec3 noise(Normal(rng), Normal(rng), Normal(rng));
      if (q > 0) {
        const double r = Uniform01(rng);
        missing = missing ? r >= leave : r < enter;
      }
      if (missing) {
        rec.markers.SetInvalid(f, MarkerId(i));
      } else if (options.noise_mm > 0) {
        rec.markers.SetPosition(
            f, MarkerId(i),
            clean.Position(f, MarkerId(i)) + options.noise_mm * noise);
      }
    }
  }
  std::ostringstream meta;
  meta << options.noise_mm;
  rec.markers.metadata["noise_mm"] = meta.str();
  meta.str("");
  meta << options.dropout_fraction;
  rec.markers.metadata["dropout_fraction"] = meta.str();
  rec.markers.metadata["seed"] = std::to_string(options.seed);
  return rec;
}

std::string MarkerMapJson(const SyntheticRecording& recording) {
  nlohmann::json j;
  j["markers"] = nlohmann::json::array();
  for (const MarkerBinding& b : recording.marker_map) {
    j["markers"].push_back({{"label", b.label},
                            {"triangle", b.point.triangle.value()},
                            {"barycentric",
                             {b.point.barycentric.x(), b.point.barycentric.y(),
                              b.point.barycentric.z()}},
                            {"nearest_vertex", b.nearest_vertex.value()},
                            {"role", b.rigid ? "rigid" : "face"},
                            {"parameter", {b.parameter.x(), b.parameter.y()}},
                            {"rigid", b.rigid}});
  }
  j["units"] = "head: cm, markers: mm";
  return j.dump(2) + "\n";
}

std::vector<std::filesystem::path> WriteRecordingTruth(
    const std::filesystem::path& dir,
    const SynthHead& head,
    const SyntheticRecording& recording) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    throw IoError(dir.string() + ": cannot create folder: " + ec.message());
  std::vector<std::filesystem::path> files;
  WriteObj(dir / "head.obj", head.mesh);
  files.push_back(dir / "head.obj");
  WritePc2(dir / "truth.pc2", recording.dense);
  files.push_back(dir / "truth.pc2");
  const std::string map = MarkerMapJson(recording);
  WriteFileAtomically(
      dir / "marker_map.json", [&](std::ostream& os) { os << map; }, false);
  files.push_back(dir / "marker_map.json");
  const double rate = recording.dense.frame_rate;
  WriteFileAtomically(
      dir / "head_poses.csv",
      [&](std::ostream& os) {
        os.precision(10);
        os << "frame,time_s,qw,qx,qy,qz,tx_mm,ty_mm,tz_mm\n";
        for (std::size_t f = 0; f < recording.capture_from_head.size(); ++f) {
          const Rigid3& r = recording.capture_from_head[f];
          os << f << "," << f / rate << "," << r.rotation.w() << ","
             << r.rotation.x() << "," << r.rotation.y() << "," << r.rotation.z()
             << "," << r.translation.x() << "," << r.translation.y() << ","
             << r.translation.z() << "\n";
        }
      },
      false);
  files.push_back(dir / "head_poses.csv");
  WriteFileAtomically(
      dir / "weights.csv",
      [&](std::ostream& os) {
        os.precision(10);
        os << "frame,time_s";
        for (const std::string& n : ExpressionNames()) os << "," << n;
        os << "\n";
        for (std::size_t f = 0; f < recording.weights.size(); ++f) {
          os << f << "," << f / rate;
          for (double w : recording.weights[f]) os << "," << w;
          os << "\n";
        }
      },
      false);
  files.push_back(dir / "weights.csv");
  return files;
}

}  // namespace exclone::synth
