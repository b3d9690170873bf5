// Monocular solve (monocular_fit.h): head pose + site displacements from 2D
// tracks by reprojection residuals, then the dense face through
// MarkerFitSolver. Issue 7 ("the solve accepts 2D tracks plus one camera's
// intrinsics and fits head pose and the deformation with reprojection
// residuals in Ceres, with depth regularised by the neutral face").
#include "exclone/solve/monocular_fit.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "cost_functions/reprojection_cost.h"
#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <nlohmann/json.hpp>

namespace exclone::solve {
namespace {

using Clock = std::chrono::steady_clock;

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

PinholeIntrinsics IntrinsicsOf(const PinholeCamera& c) {
  PinholeIntrinsics k;
  k.fx = c.fx;
  k.fy = c.fy;
  k.cx = c.cx;
  k.cy = c.cy;
  k.distortion = c.distortion;
  return k;
}

// Pose as Ceres parameter blocks: camera_from_head, quaternion in Eigen's
// memory order (x y z w) for EigenQuaternionManifold.
struct Pose {
  std::array<double, 4> q{0, 0, 0, 1};
  std::array<double, 3> t{0, 0, 0};
  Eigen::Quaterniond rotation() const {
    return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
  }
  void set_rotation(const Eigen::Quaterniond& r) {
    const Eigen::Quaterniond n = r.normalized();
    q = {n.x(), n.y(), n.z(), n.w()};
  }
  Vec3 translation() const { return Vec3(t[0], t[1], t[2]); }
  Vec3 Apply(const Vec3& p) const { return rotation() * p + translation(); }
};

// One marker the solve uses.
struct SolveMarker {
  int track = -1;               // column in the 2D tracks
  bool drives = false;          // face / lip marker (has a site and a u block)
  int site = -1;                // index among the driving sites
  Vec3 neutral = Vec3::Zero();  // head frame, mm
  double weight = 1.0;
};

struct Observation {
  int marker;
  Vec2 pixel;
};

ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kHuber:
      return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy:
      return new ceres::CauchyLoss(scale);
    case RobustLoss::kNone:
      break;
  }
  return nullptr;
}

// The frame fit: a Problem over the pose and every driving site's u.
class FrameProblem {
 public:
  FrameProblem(const std::vector<SolveMarker>& markers,
               const PinholeIntrinsics& k,
               const MonocularFitOptions& o)
      : markers_(markers), k_(k), o_(o) {}

  // Pose-only (u fixed at `u`) or joint fit; returns the final cost.
  double Solve(const std::vector<Observation>& obs,
               Pose* pose,
               std::vector<Vec3>* u,
               const std::vector<Vec3>& previous,
               const std::vector<Vec3>& centre,
               bool pose_only,
               int* iterations) const {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    std::vector<std::array<double, 3>> ub(markers_.size());
    std::array<double, 3> zero{0, 0, 0};
    for (std::size_t i = 0; i < markers_.size(); ++i) {
      ub[i] = {(*u)[i].x(), (*u)[i].y(), (*u)[i].z()};
    }
    for (const Observation& ob : obs) {
      const SolveMarker& m = markers_[ob.marker];
      double* ublock = m.drives ? ub[ob.marker].data() : zero.data();
      problem.AddResidualBlock(
          ReprojectionCost::Create(k_, m.neutral, ob.pixel, m.weight),
          MakeLoss(o_.loss, o_.loss_scale_px), pose->q.data(), pose->t.data(),
          ublock);
      if (!m.drives || pose_only) problem.SetParameterBlockConstant(ublock);
    }
    problem.SetManifold(pose->q.data(), new ceres::EigenQuaternionManifold);
    if (!pose_only) {
      const Eigen::Quaterniond head_from_camera = pose->rotation().inverse();
      for (std::size_t i = 0; i < markers_.size(); ++i) {
        const SolveMarker& m = markers_[i];
        if (!m.drives) continue;
        // Viewing ray of the neutral site, in the head frame.
        const Vec3 ray =
            (head_from_camera * pose->Apply(m.neutral)).normalized();
        const double gamma = previous.empty() ? 0.0 : o_.temporal_weight;
        const Vec3 prev = previous.empty() ? Vec3::Zero() : previous[i];
        const Vec3 c = centre.empty() ? Vec3::Zero() : centre[i];
        problem.AddResidualBlock(
            SitePriorCost::Create(ray, o_.depth_weight, o_.displacement_weight,
                                  prev, gamma, c),
            nullptr, ub[i].data());
      }
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = o_.max_iterations;
    so.minimizer_progress_to_stdout = false;
    so.logging_type = ceres::SILENT;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (iterations) *iterations = static_cast<int>(summary.iterations.size());
    for (std::size_t i = 0; i < markers_.size(); ++i) {
      (*u)[i] = Vec3(ub[i][0], ub[i][1], ub[i][2]);
    }
    return summary.final_cost;
  }

  // Unweighted reprojection errors (px) of the observations.
  std::vector<double> Errors(const std::vector<Observation>& obs,
                             const Pose& pose,
                             const std::vector<Vec3>& u) const {
    std::vector<double> e;
    e.reserve(obs.size());
    for (const Observation& ob : obs) {
      const SolveMarker& m = markers_[ob.marker];
      const Vec3 x = m.neutral + (m.drives ? u[ob.marker] : Vec3::Zero());
      const Vec2 px = ProjectPinhole<double>(k_, pose.Apply(x));
      e.push_back((px - ob.pixel).norm());
    }
    return e;
  }

 private:
  const std::vector<SolveMarker>& markers_;
  PinholeIntrinsics k_;
  const MonocularFitOptions& o_;
};

// Starting poses for a frame without a previous one: the head facing the
// camera (head +Z toward the camera, +Y up), at the depth where the
// neutral markers' spread matches the observed one, turned about the
// camera's vertical axis by a few angles (the rig may view from the side).
std::vector<Pose> InitialPoses(const std::vector<SolveMarker>& markers,
                               const std::vector<Observation>& obs,
                               const PinholeIntrinsics& k,
                               const Mat3& mesh_from_head) {
  Vec3 c3 = Vec3::Zero();
  Vec2 c2 = Vec2::Zero();
  for (const Observation& ob : obs) {
    c3 += markers[ob.marker].neutral;
    c2 += ob.pixel;
  }
  c3 /= obs.size();
  c2 /= obs.size();
  double s3 = 0, s2 = 0;
  for (const Observation& ob : obs) {
    const Vec3 d = mesh_from_head * (markers[ob.marker].neutral - c3);
    s3 += d.head<2>().squaredNorm();
    s2 += (ob.pixel - c2).squaredNorm();
  }
  const double f = 0.5 * (k.fx + k.fy);
  const double depth =
      s2 > 0 ? f * std::sqrt(s3 / std::max(s2, 1e-12)) : 1000.0;
  const Vec3 ray((c2.x() - k.cx) / k.fx, (c2.y() - k.cy) / k.fy, 1.0);
  const Mat3 camera_from_mesh = Vec3(1, -1, -1).asDiagonal();
  std::vector<Pose> poses;
  for (double yaw_deg : {0.0, 25.0, -25.0, 50.0, -50.0, 80.0, -80.0}) {
    const Mat3 turn =
        Eigen::AngleAxisd(yaw_deg * 3.14159265358979323846 / 180.0,
                          Vec3::UnitY())
            .toRotationMatrix();
    const Mat3 r = turn * camera_from_mesh * mesh_from_head;
    Pose p;
    p.set_rotation(Eigen::Quaterniond(r));
    const Vec3 t = depth * ray - r * c3;
    p.t = {t.x(), t.y(), t.z()};
    poses.push_back(p);
  }
  return poses;
}

double Rms(const std::vector<double>& e) {
  double s = 0;
  for (double x : e) s += x * x;
  return e.empty() ? 0.0 : std::sqrt(s / e.size());
}

// One frame's fit, kept between the passes.
struct FrameState {
  bool solved = false;
  Pose pose;
  std::vector<Vec3> u;            // per marker (0 for rigid ones), mm
  std::vector<Observation> used;  // after the rejections
  int iterations = 0;
  int rejected = 0;
};

double Median(std::vector<double>* v) {
  const std::size_t h = v->size() / 2;
  std::nth_element(v->begin(), v->begin() + h, v->end());
  const double hi = (*v)[h];
  if (v->size() % 2 == 1) return hi;
  return 0.5 * (hi + *std::max_element(v->begin(), v->begin() + h));
}

// Per marker, per coordinate median of u over `frames`, using the frames
// in which the marker was observed (its u elsewhere is the prior's guess);
// a marker never observed there keeps 0.
std::vector<Vec3> SiteMedian(const std::vector<SolveMarker>& markers,
                             const std::vector<FrameState>& states,
                             const std::vector<int>& frames) {
  const int nm = static_cast<int>(markers.size());
  std::vector<std::vector<bool>> seen(frames.size(),
                                      std::vector<bool>(nm, false));
  for (std::size_t k = 0; k < frames.size(); ++k) {
    for (const Observation& ob : states[frames[k]].used) {
      seen[k][ob.marker] = true;
    }
  }
  std::vector<Vec3> u0(nm, Vec3::Zero());
  std::vector<double> c[3];
  for (int i = 0; i < nm; ++i) {
    if (!markers[i].drives) continue;
    for (auto& v : c) v.clear();
    for (std::size_t k = 0; k < frames.size(); ++k) {
      if (!seen[k][i]) continue;
      for (int d = 0; d < 3; ++d) c[d].push_back(states[frames[k]].u[i][d]);
    }
    if (c[0].empty()) continue;
    for (int d = 0; d < 3; ++d) u0[i][d] = Median(&c[d]);
  }
  return u0;
}

// The densest configuration (MonocularNeutral::kAuto): the solved frame
// whose k-th nearest solved frame (weighted RMS site distance) is closest,
// k = 10 % of the solved frames; returns the frame and, in *neighbours,
// it and its k nearest frames. At most ~1000 candidate frames (a stride
// over long takes) are scored against all solved frames.
int DensestFrame(const std::vector<SolveMarker>& markers,
                 const std::vector<FrameState>& states,
                 const std::vector<int>& solved,
                 std::vector<int>* neighbours) {
  const int n = static_cast<int>(solved.size());
  const int k = std::max(1, static_cast<int>(std::lround(0.1 * n)));
  std::vector<int> drive;
  for (std::size_t i = 0; i < markers.size(); ++i) {
    if (markers[i].drives) drive.push_back(static_cast<int>(i));
  }
  // Configurations as rows (weighted by the site weight, so the jaw
  // contour's sliding landmarks count less).
  Eigen::MatrixXd x(n, 3 * drive.size());
  for (int a = 0; a < n; ++a) {
    for (std::size_t j = 0; j < drive.size(); ++j) {
      x.row(a).segment<3>(3 * j) = std::sqrt(markers[drive[j]].weight) *
                                   states[solved[a]].u[drive[j]].transpose();
    }
  }
  const int stride = std::max(1, (n + 999) / 1000);
  double best = std::numeric_limits<double>::infinity();
  int best_a = 0;
  std::vector<std::pair<double, int>> d(n), best_d;
  for (int a = 0; a < n; a += stride) {
    for (int b = 0; b < n; ++b) d[b] = {(x.row(a) - x.row(b)).squaredNorm(), b};
    // d[a] = 0 is the frame itself: the k-th neighbour is the (k+1)-th.
    const int kk = std::min(k, n - 1);
    std::nth_element(d.begin(), d.begin() + kk, d.end());
    if (d[kk].first < best) {
      best = d[kk].first;
      best_a = a;
      best_d.assign(d.begin(), d.begin() + kk + 1);
    }
  }
  neighbours->clear();
  for (const auto& [dist, b] : best_d) neighbours->push_back(solved[b]);
  return solved[best_a];
}

}  // namespace

Vec2 PinholeCamera::Project(const Vec3& point_in_world, bool* in_front) const {
  const Vec3 p = rotation * point_in_world + translation;
  if (in_front) *in_front = p.z() > 0;
  return ProjectPinhole<double>(IntrinsicsOf(*this), p);
}

bool PinholeCamera::Check(std::string* why) const {
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    return Fail(why, "camera focal lengths must be positive and finite");
  }
  if (!std::isfinite(cx) || !std::isfinite(cy) || !rotation.allFinite() ||
      !translation.allFinite()) {
    return Fail(why, "camera has non-finite values");
  }
  for (double d : distortion) {
    if (!std::isfinite(d)) return Fail(why, "camera distortion is not finite");
  }
  if ((rotation * rotation.transpose() - Mat3::Identity()).norm() > 1e-6 ||
      rotation.determinant() < 0) {
    return Fail(why, "camera rotation is not a proper rotation");
  }
  if (image_width < 0 || image_height < 0) {
    return Fail(why, "camera image size must be >= 0");
  }
  return true;
}

const char* MonocularNeutralName(MonocularNeutral mode) {
  switch (mode) {
    case MonocularNeutral::kOff:
      return "off";
    case MonocularNeutral::kFrame:
      return "frame";
    case MonocularNeutral::kMedian:
      return "median";
    case MonocularNeutral::kAuto:
      return "auto";
  }
  return "?";
}

bool MonocularFitOptions::Check(std::string* why) const {
  std::string inner;
  if (!fit.Check(&inner)) return Fail(why, "dense fit: " + inner);
  if (!(loss_scale_px > 0)) return Fail(why, "loss_scale_px must be > 0");
  if (!(depth_weight >= 0) || !(displacement_weight >= 0) ||
      !(temporal_weight >= 0) || !std::isfinite(depth_weight) ||
      !std::isfinite(displacement_weight) || !std::isfinite(temporal_weight)) {
    return Fail(why, "prior weights must be finite and >= 0");
  }
  if (depth_weight == 0 && displacement_weight == 0) {
    return Fail(why,
                "depth_weight and displacement_weight are both 0: the "
                "depth of the sites is then unconstrained");
  }
  if (!(mesh_units_per_mm > 0)) {
    return Fail(why, "mesh_units_per_mm must be > 0");
  }
  if (max_iterations < 1) return Fail(why, "max_iterations must be >= 1");
  if (min_markers < 4) {
    return Fail(why, "min_markers must be >= 4 (a pose needs 4 points)");
  }
  if (!(poor_fit_px > 0)) return Fail(why, "poor_fit_px must be > 0");
  if (!(max_site_motion_mm > 0)) {
    return Fail(why, "max_site_motion_mm must be > 0");
  }
  if (neutral == MonocularNeutral::kFrame && neutral_frame < 0) {
    return Fail(why, "neutral mode 'frame' needs neutral_frame >= 0 (got " +
                         std::to_string(neutral_frame) + ")");
  }
  return true;
}

MonocularSolution SolveMonocular(const MarkerSequence& tracks_2d,
                                 const Mesh& source,
                                 const MarkerMap& map,
                                 const PinholeCamera& camera,
                                 const MonocularFitOptions& options,
                                 const ProgressCallback& progress) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("monocular solve: " + why);
  if (!camera.Check(&why)) throw InvalidInputError("monocular solve: " + why);
  if (!map.Check(&why)) throw InvalidInputError("marker map: " + why);
  map.CheckAgainstMesh(source.topology, source.positions);
  const auto t0 = Clock::now();
  MonocularSolution out;

  // Head frame = capture frame of the neutral: head mm → mesh units.
  Sim3 source_from_head;
  if (map.source_from_capture) {
    source_from_head = *map.source_from_capture;
  } else {
    source_from_head.scale = options.mesh_units_per_mm;
  }
  const Sim3 head_from_source = source_from_head.Inverse();
  const Mat3 mesh_from_head_rotation =
      source_from_head.rotation.toRotationMatrix();

  // Markers: tracked and mapped (not ignored).
  std::vector<SolveMarker> markers;
  std::vector<SurfacePoint> sites;
  std::vector<double> site_weights;
  for (int c = 0; c < tracks_2d.num_markers(); ++c) {
    const int e = map.Find(tracks_2d.labels[c]);
    if (e < 0) {
      out.unmapped_labels.push_back(tracks_2d.labels[c]);
      continue;
    }
    const MarkerMapEntry& entry = map.markers[e];
    if (entry.role == MarkerRole::kIgnore || !entry.binding.is_bound())
      continue;
    SolveMarker m;
    m.track = c;
    m.weight = entry.weight;
    m.drives = DrivesFace(entry.role);
    m.neutral = head_from_source.Apply(
        entry.binding.Position(source.topology, source.positions));
    if (m.drives) {
      m.site = static_cast<int>(sites.size());
      sites.push_back(entry.binding.AsSurfacePoint(source.topology));
      site_weights.push_back(entry.weight);
    }
    markers.push_back(m);
    out.labels.push_back(tracks_2d.labels[c]);
  }
  if (static_cast<int>(markers.size()) < options.min_markers) {
    throw InvalidInputError("monocular solve: only " +
                            std::to_string(markers.size()) +
                            " tracked labels are in the marker map (need " +
                            std::to_string(options.min_markers) +
                            "): the labels of the tracks do not match the map");
  }
  if (sites.empty()) {
    throw InvalidInputError(
        "monocular solve: no face marker of the map is tracked");
  }
  const Mat3 source_from_head_linear =
      source_from_head.scale * mesh_from_head_rotation;
  const Eigen::VectorXd weights = Eigen::Map<const Eigen::VectorXd>(
      site_weights.data(), site_weights.size());
  MarkerFitSolver dense(source, sites, weights, source_from_head_linear,
                        options.fit);

  const PinholeIntrinsics k = IntrinsicsOf(camera);
  const Eigen::Quaterniond world_from_camera_q(camera.rotation.transpose());
  const Rigid3 world_from_camera = [&] {
    Rigid3 r;
    r.rotation = world_from_camera_q;
    r.translation = -(camera.rotation.transpose() * camera.translation);
    return r;
  }();

  const int nf = tracks_2d.num_frames();
  const int nm = static_cast<int>(markers.size());
  const int nv = source.num_vertices();
  out.animation.frame_rate =
      tracks_2d.frame_rate > 0 ? tracks_2d.frame_rate : 30.0;
  out.animation.Resize(nf, nv);
  out.frames.resize(nf);
  out.world_from_head.resize(nf);
  out.markers_in_head.resize(nf);
  Vertices neutral_markers(nm, 3);
  for (int i = 0; i < nm; ++i) neutral_markers.row(i) = markers[i].neutral;

  const double max_w = camera.image_width > 0 ? camera.image_width : 1e9;
  const double max_h = camera.image_height > 0 ? camera.image_height : 1e9;
  if (options.neutral == MonocularNeutral::kFrame &&
      options.neutral_frame >= nf) {
    throw InvalidInputError("monocular solve: neutral frame " +
                            std::to_string(options.neutral_frame) +
                            " is outside the tracks (" + std::to_string(nf) +
                            " frames, 0-based)");
  }
  // The observations of every frame (the passes share them).
  std::vector<std::vector<Observation>> frame_obs(nf);
  int out_of_image = 0;
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < nm; ++i) {
      const int c = markers[i].track;
      if (!tracks_2d.IsValid(f, MarkerId(c))) continue;
      const Vec3 p = tracks_2d.Position(f, MarkerId(c));
      if (!p.head<2>().allFinite()) continue;
      if (p.x() < -max_w || p.y() < -max_h || p.x() > 2 * max_w ||
          p.y() > 2 * max_h) {
        ++out_of_image;
        continue;
      }
      frame_obs[f].push_back({i, p.head<2>()});
    }
  }

  FrameProblem frame_problem(markers, k, options);
  // The joint fit of one frame from `pose` and `u`, priors centred on
  // `centre` (empty: 0), with the rejection of sites bent further than
  // max_site_motion_mm from the centre (tracking errors): their
  // observations drop out and the frame is refitted from its start pose.
  auto fit_frame = [&](const std::vector<Observation>& all_obs,
                       const std::vector<Vec3>& previous,
                       const std::vector<Vec3>& centre, FrameState* st) {
    std::vector<Observation> obs = all_obs;
    const Pose start = st->pose;
    int it = 0;
    frame_problem.Solve(obs, &st->pose, &st->u, previous, centre,
                        /*pose_only=*/false, &it);
    st->iterations += it;
    st->rejected = 0;
    for (int round = 0; round < 2; ++round) {
      std::vector<Observation> kept;
      for (const Observation& ob : obs) {
        const Vec3 c = centre.empty() ? Vec3::Zero() : centre[ob.marker];
        if (markers[ob.marker].drives &&
            (st->u[ob.marker] - c).norm() > options.max_site_motion_mm) {
          ++st->rejected;
          st->u[ob.marker] = c;
        } else {
          kept.push_back(ob);
        }
      }
      if (kept.size() == obs.size() ||
          static_cast<int>(kept.size()) < options.min_markers) {
        break;
      }
      obs.swap(kept);
      st->pose = start;
      frame_problem.Solve(obs, &st->pose, &st->u, previous, centre,
                          /*pose_only=*/false, &it);
      st->iterations += it;
    }
    st->used = std::move(obs);
    st->solved = true;
  };

  const bool two_pass =
      options.neutral != MonocularNeutral::kOff && options.recentre_priors;
  const std::size_t total_steps = std::size_t(nf) * (two_pass ? 2 : 1);
  bool cancelled = false;
  auto report_progress = [&](std::size_t step, const char* what) {
    if (!progress || cancelled) return;
    if (!progress({what, step, total_steps})) {
      cancelled = true;
      out.warnings.push_back(std::string("cancelled during the ") + what);
    }
  };

  // Pass 1: priors centred on the source's neutral (u = 0).
  std::vector<FrameState> states(nf);
  {
    bool have_pose = false;
    Pose pose;
    std::vector<Vec3> u(nm, Vec3::Zero()), previous_u;
    for (int f = 0; f < nf && !cancelled; ++f) {
      const std::vector<Observation>& obs = frame_obs[f];
      if (static_cast<int>(obs.size()) < options.min_markers) {
        previous_u.clear();
        have_pose = false;  // after a gap (a cut), start afresh
        report_progress(f + 1, "monocular solve");
        continue;
      }
      FrameState& st = states[f];
      if (!have_pose) {
        // Fresh start: the best pose-only fit over a few starting poses.
        double best = std::numeric_limits<double>::infinity();
        Pose best_pose;
        std::vector<Vec3> zero(nm, Vec3::Zero());
        for (Pose p : InitialPoses(markers, obs, k, mesh_from_head_rotation)) {
          int it = 0;
          const double cost = frame_problem.Solve(obs, &p, &zero, {}, {},
                                                  /*pose_only=*/true, &it);
          st.iterations += it;
          if (cost < best) {
            best = cost;
            best_pose = p;
          }
        }
        pose = best_pose;
        std::fill(u.begin(), u.end(), Vec3::Zero());
      }
      st.pose = pose;
      st.u = u;
      fit_frame(obs, previous_u, {}, &st);
      pose = st.pose;
      u = st.u;
      have_pose = true;
      previous_u = u;
      report_progress(f + 1, "monocular solve");
    }
  }

  // The per-actor neutral u0 from pass 1.
  std::vector<Vec3> u0(nm, Vec3::Zero());
  out.neutral_mode = options.neutral;
  if (options.neutral != MonocularNeutral::kOff && !cancelled) {
    std::vector<int> solved;
    for (int f = 0; f < nf; ++f) {
      if (states[f].solved) solved.push_back(f);
    }
    if (options.neutral == MonocularNeutral::kFrame) {
      const int f = options.neutral_frame;
      if (!states[f].solved) {
        throw InvalidInputError(
            "monocular solve: neutral frame " + std::to_string(f) +
            " is not solved (" + std::to_string(frame_obs[f].size()) +
            " markers visible, " + std::to_string(options.min_markers) +
            " needed): pick a frame with the face in view");
      }
      u0 = SiteMedian(markers, states, {f});
      out.neutral_frame = f;
    } else if (solved.empty()) {
      out.warnings.push_back("no solved frame: no per-actor neutral");
    } else if (options.neutral == MonocularNeutral::kMedian) {
      u0 = SiteMedian(markers, states, solved);
    } else {
      std::vector<int> neighbours;
      out.neutral_frame = DensestFrame(markers, states, solved, &neighbours);
      u0 = SiteMedian(markers, states, neighbours);
    }
  }
  out.neutral_offset_in_head = Vertices::Zero(nm, 3);
  {
    double s2 = 0;
    for (int i = 0; i < nm; ++i) {
      out.neutral_offset_in_head.row(i) = u0[i].transpose();
      s2 += u0[i].squaredNorm();
    }
    out.rms_neutral_offset_mm = std::sqrt(s2 / sites.size());
  }

  // Pass 2: every solved frame refitted from its pass-1 pose and u with the
  // depth and β priors centred on u0 (the actor's neutral).
  if (two_pass && !cancelled && out.rms_neutral_offset_mm > 0) {
    std::vector<Vec3> previous_u;
    for (int f = 0; f < nf && !cancelled; ++f) {
      if (!states[f].solved) {
        previous_u.clear();
      } else {
        fit_frame(frame_obs[f], previous_u, u0, &states[f]);
        previous_u = states[f].u;
      }
      report_progress(std::size_t(nf) + f + 1, "monocular solve, pass 2");
    }
  }

  // Outputs: the neutral-relative displacement u − u0.
  double sum2 = 0;
  std::int64_t count = 0;
  Vertices site_u(sites.size(), 3);
  std::vector<bool> site_visible(sites.size());
  for (int f = 0; f < nf; ++f) {
    MonocularFrameReport& rep = out.frames[f];
    const FrameState& st = states[f];
    rep.num_markers = static_cast<int>(frame_obs[f].size());
    if (!st.solved) {
      // Too few markers (no face in the frame) or cancelled: neutral face,
      // pose held.
      if (rep.num_markers < options.min_markers) ++out.num_unsolved_frames;
      out.animation.SetFrame(f, source.positions);
      out.markers_in_head[f] = neutral_markers;
      out.world_from_head[f] =
          f > 0 ? out.world_from_head[f - 1] : world_from_camera;
      continue;
    }
    rep.num_rejected = st.rejected;
    out.num_rejected_samples += rep.num_rejected;
    rep.num_markers = static_cast<int>(st.used.size());
    const std::vector<double> err =
        frame_problem.Errors(st.used, st.pose, st.u);
    rep.solved = true;
    rep.iterations = st.iterations;
    rep.rms_reprojection_px = Rms(err);
    rep.max_reprojection_px = *std::max_element(err.begin(), err.end());
    rep.poor_fit = rep.rms_reprojection_px > options.poor_fit_px;
    if (rep.poor_fit) ++out.num_poor_frames;
    for (double e : err) sum2 += e * e;
    count += static_cast<std::int64_t>(err.size());

    // Dense face from the site displacements (the 3D solve's fit).
    std::vector<bool> seen(nm, false);
    for (const Observation& ob : st.used) seen[ob.marker] = true;
    double motion2 = 0;
    Vertices in_head = neutral_markers;
    for (int i = 0; i < nm; ++i) {
      if (markers[i].site < 0) continue;
      const Vec3 e = st.u[i] - u0[i];
      site_u.row(markers[i].site) = e.transpose();
      site_visible[markers[i].site] = seen[i];
      motion2 += e.squaredNorm();
      in_head.row(i) += e.transpose();
    }
    rep.rms_site_motion_mm = std::sqrt(motion2 / sites.size());
    const FrameFit fit = dense.SolveFrame(site_u, site_visible);
    out.animation.SetFrame(f, source.positions + fit.displacements);
    out.markers_in_head[f] = in_head;
    Rigid3 camera_from_head;
    camera_from_head.rotation = st.pose.rotation();
    camera_from_head.translation = st.pose.translation();
    out.world_from_head[f] = world_from_camera * camera_from_head;
  }
  out.rms_reprojection_px = count ? std::sqrt(sum2 / count) : 0.0;
  if (out_of_image > 0) {
    out.warnings.push_back(std::to_string(out_of_image) +
                           " samples far outside the image were dropped");
  }
  if (out.num_unsolved_frames > 0) {
    out.warnings.push_back(std::to_string(out.num_unsolved_frames) +
                           " frames with fewer than " +
                           std::to_string(options.min_markers) +
                           " markers (neutral face, pose held)");
  }
  out.solve_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

MarkerMap LandmarkMarkerMap(const std::vector<int>& vertices,
                            const MeshTopology& topology,
                            const Vertices& positions,
                            double contour_weight) {
  if (vertices.size() != 68) {
    throw InvalidInputError("landmark map: " + std::to_string(vertices.size()) +
                            " vertices given, 68 expected (Multi-PIE order)");
  }
  MarkerMap map;
  for (int i = 0; i < 68; ++i) {
    if (vertices[i] < 0 || vertices[i] >= positions.rows()) {
      throw InvalidInputError("landmark map: landmark " + std::to_string(i) +
                              " names vertex " + std::to_string(vertices[i]) +
                              ", the mesh has " +
                              std::to_string(positions.rows()));
    }
    MarkerMapEntry e;
    char label[8];
    std::snprintf(label, sizeof label, "lm%02d", i);
    e.label = label;
    e.role = MarkerRole::kFace;
    e.binding = MarkerBinding::AtVertex(VertexId(vertices[i]));
    e.weight = i <= 16 ? contour_weight : 1.0;
    map.markers.push_back(e);
  }
  map.mesh = MeshSignature::Of(topology, positions);
  return map;
}

std::vector<int> ReadMultiPieLandmarkVertices(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open");
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream is(line);
    std::string key;
    if (!(is >> key) || key != "landmarks_multipie68") continue;
    std::vector<int> v;
    int x;
    while (is >> x) v.push_back(x);
    if (!is.eof() || v.size() != 68) {
      throw IoError(path + ":" + std::to_string(line_no) +
                    ": landmarks_multipie68 needs 68 vertex indices, got " +
                    std::to_string(v.size()));
    }
    return v;
  }
  throw IoError(path + ": no landmarks_multipie68 line");
}

std::string MonocularSummaryJson(const MonocularSolution& s) {
  nlohmann::json j;
  j["frames"] = s.frames.size();
  j["labels"] = s.labels;
  j["unmapped_labels"] = s.unmapped_labels;
  j["num_unsolved_frames"] = s.num_unsolved_frames;
  j["num_poor_frames"] = s.num_poor_frames;
  j["num_rejected_samples"] = s.num_rejected_samples;
  j["rms_reprojection_px"] = s.rms_reprojection_px;
  j["neutral"] = {
      {"mode", MonocularNeutralName(s.neutral_mode)},
      {"frame", s.neutral_frame >= 0 ? nlohmann::json(s.neutral_frame)
                                     : nlohmann::json(nullptr)},
      {"rms_offset_mm", s.rms_neutral_offset_mm}};
  j["solve_seconds"] = s.solve_seconds;
  j["warnings"] = s.warnings;
  nlohmann::json per = nlohmann::json::array();
  for (std::size_t f = 0; f < s.frames.size(); ++f) {
    const MonocularFrameReport& r = s.frames[f];
    const Rigid3& p = s.world_from_head[f];
    per.push_back(
        {{"frame", f},
         {"solved", r.solved},
         {"markers", r.num_markers},
         {"rms_px", r.rms_reprojection_px},
         {"max_px", r.max_reprojection_px},
         {"poor_fit", r.poor_fit},
         {"rejected", r.num_rejected},
         {"iterations", r.iterations},
         {"rms_site_motion_mm", r.rms_site_motion_mm},
         {"rotation_wxyz",
          {p.rotation.w(), p.rotation.x(), p.rotation.y(), p.rotation.z()}},
         {"translation_mm",
          {p.translation.x(), p.translation.y(), p.translation.z()}}});
  }
  j["per_frame"] = per;
  return j.dump(2);
}

}  // namespace exclone::solve
