#include "synthetic_face.h"

#include <cmath>
#include <map>

#include "exclone/core/aabb_tree.h"

namespace exclone::test {
namespace {

// A dome with a nose (2.5 cm high, centred at y = 2.5): the nose makes the
// alignment well posed, as on a real face.
double Dome(double x, double y) {
  const double t = 1.0 - (x / 11.0) * (x / 11.0) - (y / 15.0) * (y / 15.0);
  const double nose = 2.5 * std::exp(-(x * x) / (2 * 0.9 * 0.9) -
                                     (y - 2.5) * (y - 2.5) / (2 * 1.6 * 1.6));
  return 8.0 * std::sqrt(std::max(t, 0.05)) + nose;
}

double SmoothBump(double r2, double sigma) {
  return std::exp(-r2 / (2 * sigma * sigma));
}

}  // namespace

SyntheticFace MakeSyntheticFace(double h) {
  SyntheticFace face;
  const int nx = static_cast<int>(std::round(14.0 / h)) + 1;
  const int ny = static_cast<int>(std::round(18.0 / h)) + 1;
  const int y0 = static_cast<int>(std::round(9.0 / h));  // row of y = 0
  std::vector<Vec3> pos;
  std::vector<int> side;
  std::vector<std::vector<int>> id(ny, std::vector<int>(nx));
  std::map<int, int> lower_copy;  // grid column → duplicated vertex
  for (int r = 0; r < ny; ++r) {
    for (int c = 0; c < nx; ++c) {
      const double x = -7.0 + c * h, y = -9.0 + r * h;
      id[r][c] = static_cast<int>(pos.size());
      pos.emplace_back(x, y, Dome(x, y));
      const bool in_slit = r == y0 && std::abs(x) < face.slit_half_width - 1e-9;
      side.push_back(y > 1e-9 ? 1 : (y < -1e-9 ? -1 : (in_slit ? 1 : 0)));
      if (in_slit) {
        lower_copy[c] = static_cast<int>(pos.size());
        pos.emplace_back(x, y, Dome(x, y));
        side.push_back(-1);
      }
    }
  }
  std::vector<std::vector<int>> quads;
  for (int r = 0; r + 1 < ny; ++r) {
    for (int c = 0; c + 1 < nx; ++c) {
      // The quads just below the slit row use the lower copies.
      auto top = [&](int cc) {
        if (r + 1 == y0 && lower_copy.count(cc)) return lower_copy[cc];
        return id[r + 1][cc];
      };
      quads.push_back({id[r][c], id[r][c + 1], top(c + 1), top(c)});
    }
  }
  face.mesh.positions.resize(pos.size(), 3);
  for (std::size_t i = 0; i < pos.size(); ++i) face.mesh.positions.row(i) = pos[i];
  face.mesh.topology =
      MeshTopology::FromPolygons(static_cast<int>(pos.size()), quads);
  face.side = side;
  for (int v = 0; v < static_cast<int>(pos.size()); ++v) {
    const double x = pos[v].x(), y = pos[v].y();
    // The middle 60 % of each lip (the corners are shared by both lips).
    if (std::abs(x) > 0.6 * face.slit_half_width) continue;
    if (side[v] > 0 && y < 1.0 + 1e-9) face.upper_lip_vertices.push_back(v);
    if (side[v] < 0 && y > -1.0 - 1e-9) face.lower_lip_vertices.push_back(v);
  }
  return face;
}

Vertices ExpressionField(const SyntheticFace& face, int e) {
  const Vertices& P = face.mesh.positions;
  Vertices d = Vertices::Zero(P.rows(), 3);
  const double w = face.slit_half_width;
  for (int v = 0; v < P.rows(); ++v) {
    const double x = P(v, 0), y = P(v, 1);
    if (e == 0 && face.side[v] < 0) {
      // Jaw open: the lower face between the corners drops, most at the lip.
      const double hx = std::abs(x) < w ? std::pow(std::cos(M_PI * x / (2 * w)), 2) : 0;
      const double qy = std::exp(-(y * y) / (2 * 6.0 * 6.0));
      d.row(v) = Vec3(0, -1.0, 0.25) * hx * qy;
    } else if (e == 1) {
      // Smile: bumps at both corners, up and out (same on both lips).
      for (double sx : {-1.0, 1.0}) {
        const double r2 = (x - sx * w) * (x - sx * w) + y * y;
        d.row(v) += Vec3(0.5 * sx, 0.6, -0.2) * SmoothBump(r2, 1.5);
      }
    } else if (e == 2 && y > 3) {
      // Brow raise over two brows at y = 6.
      for (double sx : {-1.0, 1.0}) {
        const double r2 = (x - sx * 3) * (x - sx * 3) + (y - 6) * (y - 6);
        d.row(v) += Vec3(0, 0.7, 0) * SmoothBump(r2, 1.4);
      }
    } else if (e == 3 && std::abs(x) < w) {
      // Pucker: both lips forward, towards the midline.
      const double hx = std::pow(std::cos(M_PI * x / (2 * w)), 2);
      d.row(v) = Vec3(-0.15 * x / w, 0, 0.8) * hx * SmoothBump(y * y, 1.8);
    }
  }
  return d;
}

SyntheticTake MakeSyntheticTake(const SyntheticFace& face,
                                const SyntheticTakeOptions& o) {
  SyntheticTake take;
  const Mesh& mesh = face.mesh;
  const AabbTree tree(mesh.topology, mesh.positions);
  // Face marker layout (cm on the mask's xy plane): a sparse pattern, plus
  // three markers on each lip close to the contact line.
  std::vector<std::pair<double, double>> xy = {
      {-3, 6}, {0, 6.5}, {3, 6}, {-5, 5}, {5, 5},          // brows/forehead
      {-1.2, 4}, {1.2, 4}, {-4.5, 2}, {4.5, 2}, {0, 2.5},  // eyes/nose
      {-5.5, -1}, {5.5, -1}, {-3.5, 1.5}, {3.5, 1.5},      // cheeks
      {-3.2, 0}, {3.2, 0},                                 // near corners
      {-4, -3.5}, {4, -3.5}, {-1.8, -4.5}, {1.8, -4.5},    // jaw/chin
      {0, -6}, {-3, -6.5}, {3, -6.5}, {-6, 3}, {6, 3}, {0, 8}};
  std::vector<std::pair<double, double>> lips = {
      {-1.3, 0.4}, {0, 0.5}, {1.3, 0.4}, {-1.3, -0.4}, {0, -0.5}, {1.3, -0.4}};
  auto site_at = [&](double x, double y, int want_side) {
    // The closest surface point to the mask above (x, y) on the wanted side.
    const Vec3 p(x, y, Dome(x, y));
    const auto hit = tree.ClosestPoint(p);
    SurfacePoint sp{hit->triangle, hit->barycentric};
    (void)want_side;
    return sp;
  };
  for (auto [x, y] : xy) {
    take.sites.push_back(site_at(x, y, 0));
    take.face_labels.push_back("face" + std::to_string(take.face_labels.size()));
  }
  for (std::size_t i = 0; i < lips.size(); ++i) {
    take.sites.push_back(site_at(lips[i].first, lips[i].second, i < 3 ? 1 : -1));
    take.face_labels.push_back(i < 3 ? "lip_up" + std::to_string(i)
                                     : "lip_lo" + std::to_string(i - 3));
  }
  // Rigid head band, 1–2 cm off the surface (never deformed).
  const std::vector<Vec3> rigid_in_source = {
      {-6, 9.5, 6}, {6, 9.5, 6}, {0, 10.5, 7.5}, {0, 8.5, -2}};
  for (std::size_t i = 0; i < rigid_in_source.size(); ++i) {
    take.rigid_labels.push_back("head" + std::to_string(i));
  }
  // Capture frame: Z up, the face looks toward −Y, mm, 1 m high.
  Sim3 cfs;
  cfs.scale = 10.0;
  Mat3 R;
  R << 1, 0, 0,   //
      0, 0, -1,   // source +Z (facing) → capture −Y
      0, 1, 0;    // source +Y (up) → capture +Z
  cfs.rotation = Eigen::Quaterniond(R);
  cfs.translation = Vec3(20, -300, 1000);
  take.capture_from_source = cfs;

  MarkerSequence& s = take.sequence;
  s.labels = take.face_labels;
  s.labels.insert(s.labels.end(), take.rigid_labels.begin(), take.rigid_labels.end());
  s.descriptions.assign(s.labels.size(), "");
  s.frame_rate = 60;
  s.first_frame = 1;
  s.Allocate(o.num_frames);
  std::vector<Vertices> fields;
  for (int e = 0; e < kNumSyntheticExpressions; ++e) fields.push_back(ExpressionField(face, e));
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const int nf = o.num_frames;
  for (int f = 0; f < nf; ++f) {
    // The take opens with a short neutral hold (frames 0..nf/10), as
    // actors do before performing.
    const int hold = nf / 10;
    const double t = f <= hold ? 0.0
                               : static_cast<double>(f - hold) /
                                     std::max(1, nf - 1 - hold);
    // Smooth weights in [0, 1]; frame 0 is neutral.
    const double w[4] = {std::pow(std::sin(M_PI * t), 2),
                         std::pow(std::sin(2 * M_PI * t), 2) * 0.8,
                         std::pow(std::sin(3 * M_PI * t), 2) * 0.9,
                         std::pow(std::sin(1.5 * M_PI * t), 2) * 0.6};
    Vertices truth = mesh.positions;
    for (int e = 0; e < kNumSyntheticExpressions; ++e) truth += w[e] * fields[e];
    take.truth.push_back(truth);
    Rigid3 head;  // capture_from_head (head frame = capture frame at f = 0)
    if (o.head_motion) {
      const Vec3 axis = Vec3(0.3, 0.2, 1.0).normalized();
      const double angle = 0.15 * std::sin(2 * M_PI * t);  // ~8.6°
      const Vec3 pivot = cfs.Apply(Vec3(0, -5, -5));
      head.rotation = Eigen::AngleAxisd(angle, axis);
      head.translation = pivot - head.rotation * pivot +
                         Vec3(8 * std::sin(M_PI * t), 5 * t, -3 * t);
    }
    take.head_motion.push_back(head);
    int k = 0;
    auto record = [&](const Vec3& in_source) {
      const MarkerId id(k++);
      if (f > 0 && o.dropout > 0 && uni(rng) < o.dropout) return;
      Vec3 p = head.Apply(cfs.Apply(in_source));
      if (o.noise_mm > 0) p += o.noise_mm * Vec3(noise(rng), noise(rng), noise(rng));
      s.SetPosition(f, id, p);
      s.residuals(f, id.value()) = 0.0f;
    };
    for (const SurfacePoint& sp : take.sites) {
      record(Evaluate(mesh.topology, truth, sp));
    }
    for (const Vec3& r : rigid_in_source) record(r);
  }
  return take;
}

double DenseRelativeError(const SyntheticTake& take, const Mesh& mesh,
                          const Animation& animation) {
  const int nv = mesh.num_vertices();
  std::vector<char> moving(nv, 0);
  for (const Vertices& t : take.truth) {
    for (int v = 0; v < nv; ++v) {
      if ((t.row(v) - mesh.positions.row(v)).norm() > 1e-3) moving[v] = 1;
    }
  }
  double err2 = 0, mot2 = 0;
  for (std::size_t f = 0; f < take.truth.size(); ++f) {
    const Vertices got = animation.Frame(static_cast<int>(f));
    for (int v = 0; v < nv; ++v) {
      if (!moving[v]) continue;
      err2 += (got.row(v) - take.truth[f].row(v)).squaredNorm();
      mot2 += (take.truth[f].row(v) - mesh.positions.row(v)).squaredNorm();
    }
  }
  return std::sqrt(err2 / mot2);
}

}  // namespace exclone::test
