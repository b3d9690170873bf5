#include "exclone/capture_video/triangulation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Dense>

#include "exclone/core/errors.h"

namespace exclone {
namespace {

// Linear triangulation: each view gives two rows of A·X = 0 from the
// undistorted normalised ray (x', y') and P = [R | t]; X is the smallest
// right singular vector. Working in normalised coordinates keeps A well
// conditioned without Hartley's extra normalisation step.
bool TriangulateDlt(const CameraRig& rig,
                    const std::vector<Observation>& obs,
                    const std::vector<int>& use,
                    const std::vector<Vec2>& rays, Vec3* point) {
  Eigen::MatrixXd a(2 * use.size(), 4);
  for (std::size_t i = 0; i < use.size(); ++i) {
    const Camera& c = rig.cameras[obs[use[i]].camera];
    Eigen::Matrix<double, 3, 4> p;
    p << c.rotation, c.translation;
    const Vec2& xy = rays[use[i]];
    a.row(2 * i) = xy.x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = xy.y() * p.row(2) - p.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  if (std::abs(x[3]) < 1e-12) return false;
  *point = x.head<3>() / x[3];
  return point->allFinite();
}

double SquaredError(const CameraRig& rig, const std::vector<Observation>& obs,
                    const std::vector<int>& use, const Vec3& x) {
  double sum = 0;
  for (int i : use) {
    sum += (ProjectPoint(rig.cameras[obs[i].camera], x) - obs[i].pixel)
               .squaredNorm();
  }
  return sum;
}

// Levenberg–Marquardt on the pixel reprojection error of the used views;
// three unknowns, so a central-difference Jacobian is cheap and exact enough.
Vec3 Refine(const CameraRig& rig, const std::vector<Observation>& obs,
            const std::vector<int>& use, Vec3 x, int max_iterations) {
  double lambda = 1e-3;
  double cost = SquaredError(rig, obs, use, x);
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::MatrixXd j(2 * use.size(), 3);
    Eigen::VectorXd r(2 * use.size());
    const double h = std::max(1e-6, 1e-7 * x.norm());
    for (std::size_t i = 0; i < use.size(); ++i) {
      const Camera& c = rig.cameras[obs[use[i]].camera];
      r.segment<2>(2 * i) = ProjectPoint(c, x) - obs[use[i]].pixel;
      for (int k = 0; k < 3; ++k) {
        Vec3 dx = Vec3::Zero();
        dx[k] = h;
        j.block<2, 1>(2 * i, k) =
            (ProjectPoint(c, x + dx) - ProjectPoint(c, x - dx)) / (2 * h);
      }
    }
    const Mat3 jtj = j.transpose() * j;
    const Vec3 g = j.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Mat3 damped = jtj;
      damped.diagonal() *= 1 + lambda;
      const Vec3 step = damped.ldlt().solve(-g);
      const Vec3 candidate = x + step;
      const double candidate_cost = SquaredError(rig, obs, use, candidate);
      if (step.allFinite() && candidate_cost < cost) {
        const bool converged = cost - candidate_cost < 1e-12 * (1 + cost);
        x = candidate;
        cost = candidate_cost;
        lambda = std::max(lambda / 10, 1e-9);
        improved = true;
        if (converged) return x;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return x;
}

double RayAngleDeg(const CameraRig& rig, const std::vector<Observation>& obs,
                   const std::vector<int>& use, const Vec3& x) {
  double widest = 0;
  for (std::size_t a = 0; a < use.size(); ++a) {
    for (std::size_t b = a + 1; b < use.size(); ++b) {
      const Vec3 ra = x - rig.cameras[obs[use[a]].camera].Center();
      const Vec3 rb = x - rig.cameras[obs[use[b]].camera].Center();
      const double c = ra.normalized().dot(rb.normalized());
      widest = std::max(widest, std::acos(std::clamp(c, -1.0, 1.0)));
    }
  }
  return widest * 180.0 / M_PI;
}

}  // namespace

bool TriangulationOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(max_reprojection_error_px > 0)) {
    return fail("max_reprojection_error_px must be > 0");
  }
  if (min_views < 2) return fail("min_views must be >= 2");
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(min_triangulation_angle_deg >= 0)) {
    return fail("min_triangulation_angle_deg must be >= 0");
  }
  return true;
}

TriangulatedPoint TriangulatePoint(const CameraRig& rig,
                                   const std::vector<Observation>& observations,
                                   const TriangulationOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("triangulation: " + why);
  std::vector<Vec2> rays(observations.size());
  std::vector<int> use;
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const int c = observations[i].camera;
    if (c < 0 || c >= rig.num_cameras()) {
      throw InvalidInputError("triangulation: observation of camera " +
                              std::to_string(c) + " but the rig has " +
                              std::to_string(rig.num_cameras()));
    }
    if (!observations[i].pixel.allFinite()) continue;
    rays[i] = UndistortToNormalized(rig.cameras[c], observations[i].pixel);
    use.push_back(static_cast<int>(i));
  }
  TriangulatedPoint result;
  const double max_sq = options.max_reprojection_error_px *
                        options.max_reprojection_error_px;
  // Solves with the views in `subset`; returns the worst squared error
  // (infinite if the point is behind a camera or the solve failed).
  auto solve = [&](const std::vector<int>& subset, Vec3* x) {
    if (!TriangulateDlt(rig, observations, subset, rays, x)) {
      return std::numeric_limits<double>::infinity();
    }
    *x = Refine(rig, observations, subset, *x, options.max_iterations);
    double worst = 0;
    for (int i : subset) {
      bool in_front = false;
      const Vec2 p =
          ProjectPoint(rig.cameras[observations[i].camera], *x, &in_front);
      if (!in_front) return std::numeric_limits<double>::infinity();
      worst = std::max(worst, (p - observations[i].pixel).squaredNorm());
    }
    return worst;
  };
  while (static_cast<int>(use.size()) >= options.min_views) {
    Vec3 x;
    const double worst_sq = solve(use, &x);
    if (worst_sq <= max_sq) {
      if (RayAngleDeg(rig, observations, use, x) <
          options.min_triangulation_angle_deg) {
        return result;
      }
      result.valid = true;
      result.point_in_world = x;
      result.rms_error_px =
          std::sqrt(SquaredError(rig, observations, use, x) / use.size());
      result.inliers = use;
      return result;
    }
    // With only min_views views left we cannot tell which one is wrong.
    if (static_cast<int>(use.size()) <= options.min_views) return result;
    // Leave-one-out: the outlier is the view whose removal best explains
    // the others. The largest residual of the joint fit is not reliable,
    // because an error along an epipolar line is shared out among views.
    int drop = 0;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < use.size(); ++k) {
      std::vector<int> subset = use;
      subset.erase(subset.begin() + k);
      Vec3 y;
      const double e = solve(subset, &y);
      if (e < best) {
        best = e;
        drop = static_cast<int>(k);
      }
    }
    use.erase(use.begin() + drop);
  }
  return result;
}

MarkerSequence TriangulateTracks(
    const CameraRig& rig, const std::vector<MarkerSequence>& tracks_per_camera,
    const TriangulationOptions& options, TriangulationSummary* summary) {
  if (static_cast<int>(tracks_per_camera.size()) != rig.num_cameras()) {
    throw InvalidInputError(
        "triangulation: " + std::to_string(tracks_per_camera.size()) +
        " track sets for a rig of " + std::to_string(rig.num_cameras()) +
        " cameras");
  }
  MarkerSequence out;
  std::map<std::string, int> index;
  int frames = std::numeric_limits<int>::max();
  for (const MarkerSequence& t : tracks_per_camera) {
    frames = std::min(frames, t.num_frames());
    for (const std::string& label : t.labels) {
      if (index.emplace(label, out.num_markers()).second) {
        out.labels.push_back(label);
      }
    }
  }
  if (tracks_per_camera.empty()) frames = 0;
  out.descriptions.assign(out.labels.size(), "");
  out.frame_rate =
      tracks_per_camera.empty() ? 0.0 : tracks_per_camera[0].frame_rate;
  out.first_frame = 1;
  out.Allocate(frames);
  out.metadata["source"] = "exclone capture_video triangulation";
  // Column of each label in each camera's track set (−1 when absent).
  std::vector<std::vector<int>> column(rig.num_cameras(),
                                       std::vector<int>(out.num_markers(), -1));
  for (int c = 0; c < rig.num_cameras(); ++c) {
    for (int m = 0; m < tracks_per_camera[c].num_markers(); ++m) {
      column[c][index[tracks_per_camera[c].labels[m]]] = m;
    }
  }
  TriangulationSummary s;
  s.num_frames = frames;
  s.num_markers = out.num_markers();
  double sum_sq = 0;
  std::vector<Observation> obs;
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < out.num_markers(); ++m) {
      obs.clear();
      for (int c = 0; c < rig.num_cameras(); ++c) {
        const int col = column[c][m];
        if (col < 0 || !tracks_per_camera[c].valid(f, col)) continue;
        const Vec3 p = tracks_per_camera[c].Position(f, MarkerId(col));
        obs.push_back({c, p.head<2>()});
      }
      if (static_cast<int>(obs.size()) < options.min_views) {
        ++s.too_few_views;
        continue;
      }
      const TriangulatedPoint t = TriangulatePoint(rig, obs, options);
      if (!t.valid) {
        ++s.rejected;
        continue;
      }
      s.outlier_views += static_cast<int>(obs.size() - t.inliers.size());
      out.SetPosition(f, MarkerId(m), t.point_in_world);
      // Residual in mm: the pixel error back-projected at the point's depth
      // in the first inlier camera (error_px · Z / f).
      const Camera& c0 = rig.cameras[obs[t.inliers[0]].camera];
      const double depth =
          (c0.rotation * t.point_in_world + c0.translation).z();
      out.residuals(f, m) = static_cast<float>(
          t.rms_error_px * depth / c0.camera_matrix(0, 0));
      std::uint16_t mask = 0;
      for (int i : t.inliers) {
        if (obs[i].camera < 16) mask |= std::uint16_t(1u << obs[i].camera);
      }
      out.camera_masks(f, m) = mask;
      ++s.triangulated;
      sum_sq += t.rms_error_px * t.rms_error_px;
    }
  }
  s.rms_error_px = s.triangulated ? std::sqrt(sum_sq / s.triangulated) : 0.0;
  if (summary) *summary = s;
  return out;
}

}  // namespace exclone
