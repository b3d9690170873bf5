// Intensity knobs and default facial regions (paper §5). The default regions
// are a heuristic placed from the §3 landmarks; they are meant as editable
// starting points, not anatomy.
#include "exclone/controls/intensity.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace exclone::controls {
namespace {

// 1 up to `inner`, C¹ smoothstep down to 0 at `outer`.
double Falloff(double d, double inner, double outer) {
  if (d <= inner) return 1.0;
  if (d >= outer) return 0.0;
  const double t = (outer - d) / (outer - inner);
  return t * t * (3.0 - 2.0 * t);
}

double SegmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t =
      len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

double PolylineDistance(const Vec3& p, const std::vector<Vec3>& line) {
  double best = (p - line.front()).norm();
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    best = std::min(best, SegmentDistance(p, line[i], line[i + 1]));
  }
  return best;
}

}  // namespace

Region RegionFromVertexGroup(const std::string& name,
                             int num_vertices,
                             const std::vector<int>& vertices) {
  Region r{name, Eigen::VectorXd::Zero(num_vertices)};
  for (int v : vertices) {
    if (v < 0 || v >= num_vertices) {
      std::ostringstream os;
      os << "region '" << name << "': vertex " << v << " is outside [0, "
         << num_vertices << ")";
      throw InvalidInputError(os.str());
    }
    r.weights[v] = 1.0;
  }
  return r;
}

bool DefaultRegionOptions::Check(std::string* why) const {
  for (double r :
       {eye_radius, brow_radius, nose_radius, mouth_radius, jaw_radius}) {
    if (!(r > 0) || !std::isfinite(r)) {
      if (why) *why = "default region radii must be positive";
      return false;
    }
  }
  if (!(inner_fraction >= 0 && inner_fraction < 1)) {
    if (why) *why = "inner_fraction must be in [0, 1)";
    return false;
  }
  return true;
}

const std::vector<std::string>& DefaultRegionLandmarks() {
  static const std::vector<std::string> kNames = {
      "eye_socket_left",    "eye_socket_right",
      "nose_top",           "nose_tip",
      "nose_bottom",        "lip_top",
      "lip_bottom",         "mouth_corner_left",
      "mouth_corner_right", "chin"};
  return kNames;
}

std::vector<Region> DefaultFaceRegions(const Vertices& positions,
                                       const LandmarkMap& landmarks,
                                       const DefaultRegionOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError(why);
  for (const auto& name : DefaultRegionLandmarks()) {
    if (!landmarks.count(name)) {
      throw InvalidInputError("default face regions need the landmark '" +
                              name + "'");
    }
  }
  const auto L = [&](const char* n) { return landmarks.at(n); };
  const double d = (L("eye_socket_left") - L("eye_socket_right")).norm();
  if (!(d > 0)) {
    throw InvalidInputError(
        "default face regions: the eye sockets coincide (inter-ocular "
        "distance 0)");
  }
  const Vec3 up(0, 1, 0);
  const double f = options.inner_fraction;
  const int n = static_cast<int>(positions.rows());
  std::vector<Region> regions = {{"brows", Eigen::VectorXd::Zero(n)},
                                 {"eyes", Eigen::VectorXd::Zero(n)},
                                 {"nose", Eigen::VectorXd::Zero(n)},
                                 {"mouth", Eigen::VectorXd::Zero(n)},
                                 {"jaw", Eigen::VectorXd::Zero(n)}};
  const std::vector<Vec3> nose = {L("nose_top"), L("nose_tip"),
                                  L("nose_bottom")};
  const std::vector<Vec3> upper_lip = {L("mouth_corner_right"), L("lip_top"),
                                       L("mouth_corner_left")};
  const std::vector<Vec3> lower_lip = {L("mouth_corner_right"), L("lip_bottom"),
                                       L("mouth_corner_left")};
  const Vec3 brow_l = L("eye_socket_left") + 0.45 * d * up;
  const Vec3 brow_r = L("eye_socket_right") + 0.45 * d * up;
  const double mouth_y =
      0.5 * (L("mouth_corner_left").y() + L("mouth_corner_right").y());
  const auto band = [&](double dist, double radius) {
    return Falloff(dist, f * radius * d, radius * d);
  };
  for (int v = 0; v < n; ++v) {
    const Vec3 p = positions.row(v).transpose();
    regions[0].weights[v] =
        band(std::min((p - brow_l).norm(), (p - brow_r).norm()),
             options.brow_radius);
    regions[1].weights[v] = band(std::min((p - L("eye_socket_left")).norm(),
                                          (p - L("eye_socket_right")).norm()),
                                 options.eye_radius);
    regions[2].weights[v] =
        band(PolylineDistance(p, nose), options.nose_radius);
    regions[3].weights[v] = band(std::min(PolylineDistance(p, upper_lip),
                                          PolylineDistance(p, lower_lip)),
                                 options.mouth_radius);
    // The jaw moves below the mouth: fade in over 0.1·d under the corners.
    const double below = Falloff(p.y() - (mouth_y - 0.1 * d), 0.0, 0.1 * d);
    regions[4].weights[v] =
        below * band((p - L("chin")).norm(), options.jaw_radius);
  }
  return regions;
}

bool IntensityOptions::Check(std::string* why) const {
  if (!std::isfinite(global)) {
    if (why) *why = "global intensity must be finite";
    return false;
  }
  for (const auto& [name, g] : region_gains) {
    if (!std::isfinite(g)) {
      if (why) *why = "intensity of region '" + name + "' must be finite";
      return false;
    }
  }
  return true;
}

Eigen::VectorXd VertexGains(int num_vertices,
                            const std::vector<Region>& regions,
                            const IntensityOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError(why);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(num_vertices);
  Eigen::VectorXd weighted = Eigen::VectorXd::Zero(num_vertices);
  for (const auto& [name, gain] : options.region_gains) {
    const auto it =
        std::find_if(regions.begin(), regions.end(),
                     [&](const Region& r) { return r.name == name; });
    if (it == regions.end()) {
      std::ostringstream os;
      os << "intensity given for region '" << name
         << "', which is not defined (regions:";
      for (const auto& r : regions) os << " " << r.name;
      os << ")";
      throw InvalidInputError(os.str());
    }
    if (it->weights.size() != num_vertices) {
      std::ostringstream os;
      os << "region '" << name << "' has " << it->weights.size()
         << " weights for " << num_vertices << " vertices";
      throw InvalidInputError(os.str());
    }
    const Eigen::VectorXd w = it->weights.cwiseMax(0.0).cwiseMin(1.0);
    sum += w;
    weighted += w * (gain - 1.0);
  }
  const Eigen::VectorXd norm = sum.cwiseMax(1.0);
  return options.global *
         (Eigen::VectorXd::Ones(num_vertices) + weighted.cwiseQuotient(norm));
}

Animation ScaleMotion(const Animation& animation,
                      const Vertices& neutral,
                      const Eigen::VectorXd& gains) {
  const int nv = animation.num_vertices();
  if (neutral.rows() != nv || gains.size() != nv) {
    std::ostringstream os;
    os << "intensity: animation has " << nv << " vertices, neutral "
       << neutral.rows() << ", gains " << gains.size();
    throw InvalidInputError(os.str());
  }
  if (!gains.allFinite()) throw InvalidInputError("intensity: non-finite gain");
  Animation out = animation;
  for (int f = 0; f < animation.num_frames(); ++f) {
    for (int v = 0; v < nv; ++v) {
      for (int c = 0; c < 3; ++c) {
        const double n0 = neutral(v, c);
        out.frames(f, 3 * v + c) = static_cast<float>(
            n0 + gains[v] * (animation.frames(f, 3 * v + c) - n0));
      }
    }
  }
  return out;
}

}  // namespace exclone::controls
