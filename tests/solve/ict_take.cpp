#include "ict_take.h"

#include <cmath>
#include <random>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "ict_facts.h"

namespace exclone::test {
namespace {

// The face-region vertex (0..9408) closest to p.
int ClosestFaceVertex(const IctFace& f, const Vec3& p) {
  int best = 0;
  double bd = 1e300;
  for (int v = 0; v <= 9408; ++v) {
    const double d = (f.mesh.positions.row(v).transpose() - p).squaredNorm();
    if (d < bd) {
      bd = d;
      best = v;
    }
  }
  return best;
}

}  // namespace

IctFace LoadIctFace(const std::filesystem::path& folder) {
  IctFace f;
  f.mesh = ReadObj(folder / "neutral.obj");
  f.shapes = ReadBlendshapeFolder(folder / "expressions", f.mesh.positions);
  const IctFacts facts = ReadIctFacts(folder / "regions_and_landmarks.txt");
  f.landmarks = facts.MultiPie68();
  f.mouth_loop = facts.MouthSlit();
  return f;
}

std::vector<IctMarker> IctFaceMarkers(const IctFace& f) {
  const auto& L = f.landmarks;
  auto P = [&](int v) { return Vec3(f.mesh.positions.row(v).transpose()); };
  std::vector<IctMarker> m;
  auto add = [&](const std::string& label, int v) { m.push_back({label, v}); };
  // Multi-PIE 68 (0-based): 0–16 jaw line, 17–21 / 22–26 brows, 27–30 nose
  // bridge, 31–35 nose base, 36–41 / 42–47 eyes, 48–59 outer lip.
  for (int k : {3, 5, 7, 8, 9, 11, 13}) add("jaw" + std::to_string(k), L[k]);
  add("brow_out_R", L[17]); add("brow_mid_R", L[19]); add("brow_in_R", L[21]);
  add("brow_in_L", L[22]); add("brow_mid_L", L[24]); add("brow_out_L", L[26]);
  add("nose_bridge", L[28]); add("nose_tip", L[30]);
  add("nostril_R", L[31]); add("nostril_L", L[35]);
  add("lid_up_R", L[37]); add("lid_lo_R", L[41]);
  add("lid_up_L", L[44]); add("lid_lo_L", L[46]);
  add("mouth_corner_R", L[48]); add("lip_up_R", L[50]); add("lip_up_mid", L[51]);
  add("lip_up_L", L[52]); add("mouth_corner_L", L[54]); add("lip_lo_L", L[56]);
  add("lip_lo_mid", L[57]); add("lip_lo_R", L[58]);
  // Markers between landmarks, moved onto the face surface.
  const Vec3 up(0, 1, 0);
  add("forehead_mid", ClosestFaceVertex(f, 0.5 * (P(L[21]) + P(L[22])) + 3.5 * up));
  add("forehead_R", ClosestFaceVertex(f, P(L[19]) + 3.0 * up));
  add("forehead_L", ClosestFaceVertex(f, P(L[24]) + 3.0 * up));
  add("cheekbone_R", ClosestFaceVertex(f, P(L[36]) + Vec3(0, -1.5, 0) + Vec3(-1.0, 0, 0)));
  add("cheekbone_L", ClosestFaceVertex(f, P(L[45]) + Vec3(0, -1.5, 0) + Vec3(1.0, 0, 0)));
  add("cheek_R", ClosestFaceVertex(f, 0.5 * (P(L[41]) + P(L[48])) + Vec3(-1.5, 0, 0)));
  add("cheek_L", ClosestFaceVertex(f, 0.5 * (P(L[46]) + P(L[54])) + Vec3(1.5, 0, 0)));
  add("nasolabial_R", ClosestFaceVertex(f, 0.5 * (P(L[31]) + P(L[48]))));
  add("nasolabial_L", ClosestFaceVertex(f, 0.5 * (P(L[35]) + P(L[54]))));
  add("chin", ClosestFaceVertex(f, 0.5 * (P(L[57]) + P(L[8]))));
  add("jowl_R", ClosestFaceVertex(f, 0.5 * (P(L[48]) + P(L[5])) ));
  add("jowl_L", ClosestFaceVertex(f, 0.5 * (P(L[54]) + P(L[11]))));
  return m;
}

std::vector<IctMarker> IctRigidMarkers(const IctFace& f) {
  const Vertices& P = f.mesh.positions;
  std::vector<double> moved(P.rows(), 0.0);
  for (const Vertices& d : f.shapes.deltas) {
    for (int v = 0; v < P.rows(); ++v) moved[v] = std::max(moved[v], d.row(v).norm());
  }
  // Extremes among still head vertices: top, back, right and left temple.
  const std::vector<std::pair<std::string, Vec3>> dirs = {
      {"head_top", {0, 1, 0}}, {"head_back", {0, 0.3, -1}},
      {"temple_R", {-1, 0.4, 0.3}}, {"temple_L", {1, 0.4, 0.3}}};
  std::vector<IctMarker> m;
  for (const auto& [label, dir] : dirs) {
    int best = -1;
    double bd = -1e300;
    for (int v = 9409; v < P.rows(); ++v) {
      if (moved[v] > 1e-6) continue;
      const double s = P.row(v).dot(dir.normalized().transpose());
      if (s > bd) {
        bd = s;
        best = v;
      }
    }
    m.push_back({label, best});
  }
  return m;
}

IctTake MakeIctTake(const IctFace& f, const IctTakeOptions& o) {
  IctTake take;
  take.face_markers = IctFaceMarkers(f);
  take.rigid_markers = IctRigidMarkers(f);
  const int ns = f.shapes.size();
  const int jaw = f.shapes.Find("jawOpen"), close = f.shapes.Find("mouthClose");
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  // Key poses every 15 frames: 3–6 random shapes at random weights (jawOpen
  // in every other key), cosine-blended in between; key 0 is neutral.
  const int key_step = 15;
  const int num_keys = o.num_frames / key_step + 2;
  std::vector<std::vector<double>> keys(num_keys, std::vector<double>(ns, 0.0));
  for (int k = 1; k < num_keys; ++k) {
    const int count = 3 + static_cast<int>(uni(rng) * 4);
    for (int c = 0; c < count; ++c) {
      keys[k][static_cast<int>(uni(rng) * ns) % ns] = 0.3 + 0.7 * uni(rng);
    }
    if (k % 2 == 0 && jaw >= 0) keys[k][jaw] = 0.2 + 0.6 * uni(rng);
    // ARKit convention: mouthClose only together with jawOpen.
    if (close >= 0) keys[k][close] = std::min(keys[k][close], jaw >= 0 ? keys[k][jaw] : 0.0);
  }
  // Capture frame: Z up, face toward −Y, mm.
  Sim3 cfs;
  cfs.scale = 10.0;
  Mat3 R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  cfs.rotation = Eigen::Quaterniond(R);
  cfs.translation = Vec3(-15, -250, 1550);
  take.capture_from_source = cfs;
  MarkerSequence& s = take.sequence;
  for (const auto& m : take.face_markers) s.labels.push_back(m.label);
  for (const auto& m : take.rigid_markers) s.labels.push_back(m.label);
  s.descriptions.assign(s.labels.size(), "");
  s.frame_rate = 60;
  s.Allocate(o.num_frames);
  const Vertices normals = VertexNormals(f.mesh.topology, f.mesh.positions);
  for (int fr = 0; fr < o.num_frames; ++fr) {
    const int k = fr / key_step;
    const double a = 0.5 - 0.5 * std::cos(M_PI * (fr % key_step) / key_step);
    std::vector<double> w(ns);
    for (int i = 0; i < ns; ++i) w[i] = (1 - a) * keys[k][i] + a * keys[k + 1][i];
    take.truth.push_back(f.shapes.Combine(f.mesh.positions, w));
    take.weights.push_back(w);
    const double t = static_cast<double>(fr) / o.num_frames;
    Rigid3 head;
    head.rotation = Eigen::AngleAxisd(0.17 * std::sin(2 * M_PI * t),
                                      Vec3(0.2, 0.1, 1.0).normalized());
    const Vec3 pivot = cfs.Apply(Vec3(0, -8, -3));
    head.translation = pivot - head.rotation * pivot + Vec3(10 * std::sin(3 * t), 4 * t, -6 * t);
    int id = 0;
    auto record = [&](const Vec3& in_source) {
      const MarkerId mid(id++);
      if (fr > 0 && o.dropout > 0 && uni(rng) < o.dropout) return;
      Vec3 p = head.Apply(cfs.Apply(in_source));
      if (o.noise_mm > 0) p += o.noise_mm * Vec3(n01(rng), n01(rng), n01(rng));
      s.SetPosition(fr, mid, p);
      s.residuals(fr, mid.value()) = 0.0f;
    };
    for (const auto& m : take.face_markers) {
      record(take.truth.back().row(m.vertex).transpose());
    }
    for (const auto& m : take.rigid_markers) {
      // A head band 1 cm off the skin.
      record(f.mesh.positions.row(m.vertex).transpose() +
             normals.row(m.vertex).transpose());
    }
  }
  return take;
}

}  // namespace exclone::test
