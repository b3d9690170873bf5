// Head stabilisation (see stabilisation.h): closed-form rigid fit per frame,
// refined in Ceres with a Huber loss.
#include "exclone/solve/stabilisation.h"

#include <cmath>

#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "cost_functions/rigid_pose_cost.h"
#include "exclone/core/errors.h"

namespace exclone::solve {

bool StabilisationOptions::Check(std::string* why) const {
  if (!(loss_scale_mm > 0) || !std::isfinite(loss_scale_mm)) {
    if (why) *why = "loss_scale_mm must be finite and > 0";
    return false;
  }
  if (max_iterations < 1 || min_markers < 3) {
    if (why) *why = "max_iterations must be >= 1 and min_markers >= 3";
    return false;
  }
  return true;
}

namespace {

void MeasureResiduals(const Vertices& in_head, const Vertices& in_capture,
                      const std::vector<bool>& visible, HeadPose* pose) {
  double sum2 = 0;
  int n = 0;
  pose->max_residual_mm = 0;
  for (int i = 0; i < in_head.rows(); ++i) {
    if (!visible[i]) continue;
    const double r = (pose->capture_from_head.Apply(
                          Vec3(in_head.row(i).transpose())) -
                      in_capture.row(i).transpose())
                         .norm();
    sum2 += r * r;
    pose->max_residual_mm = std::max(pose->max_residual_mm, r);
    ++n;
  }
  pose->rms_residual_mm = n ? std::sqrt(sum2 / n) : 0.0;
}

}  // namespace

HeadPose FitHeadPose(const Vertices& in_head, const Vertices& in_capture,
                     const std::vector<bool>& visible,
                     const StabilisationOptions& options) {
  HeadPose pose;
  std::vector<int> rows;
  for (int i = 0; i < in_head.rows(); ++i) {
    if (visible[i] && in_head.row(i).allFinite() &&
        in_capture.row(i).allFinite()) {
      rows.push_back(i);
    }
  }
  pose.num_markers = static_cast<int>(rows.size());
  if (pose.num_markers < options.min_markers) return pose;
  Vertices src(rows.size(), 3), dst(rows.size(), 3);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    src.row(k) = in_head.row(rows[k]);
    dst.row(k) = in_capture.row(rows[k]);
  }
  try {
    pose.capture_from_head = FitRigid(src, dst);
  } catch (const InvalidInputError&) {
    return pose;  // collinear markers: no pose this frame
  }
  std::vector<bool> used(in_head.rows(), false);
  for (int r : rows) used[r] = true;
  if (options.refine) {
    // q in Eigen storage order [x y z w], as RigidPoseCost expects.
    double q[4] = {pose.capture_from_head.rotation.x(),
                   pose.capture_from_head.rotation.y(),
                   pose.capture_from_head.rotation.z(),
                   pose.capture_from_head.rotation.w()};
    double t[3] = {pose.capture_from_head.translation.x(),
                   pose.capture_from_head.translation.y(),
                   pose.capture_from_head.translation.z()};
    ceres::Problem problem;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      problem.AddResidualBlock(
          RigidPoseCost::Create(src.row(k).transpose(), dst.row(k).transpose()),
          new ceres::HuberLoss(options.loss_scale_mm), q, t);
    }
    problem.SetManifold(q, new ceres::EigenQuaternionManifold);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = options.max_iterations;
    so.logging_type = ceres::SILENT;
    so.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    const Eigen::Quaterniond qr(q[3], q[0], q[1], q[2]);
    if (summary.IsSolutionUsable() && std::isfinite(qr.norm()) &&
        std::isfinite(t[0] + t[1] + t[2]) && qr.norm() > 0.5) {
      pose.capture_from_head.rotation = qr.normalized();
      pose.capture_from_head.translation = Vec3(t[0], t[1], t[2]);
    }
  }
  pose.valid = true;
  MeasureResiduals(in_head, in_capture, used, &pose);
  return pose;
}

PoseTrack EstimateHeadPoses(const MarkerSequence& sequence,
                            const std::vector<MarkerId>& rigid,
                            int neutral_frame,
                            const StabilisationOptions& options,
                            const ProgressCallback& progress) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("stabilisation: " + why);
  if (neutral_frame < 0 || neutral_frame >= sequence.num_frames()) {
    throw InvalidInputError("stabilisation: neutral frame " +
                            std::to_string(neutral_frame) + " outside 0.." +
                            std::to_string(sequence.num_frames() - 1));
  }
  const int n = static_cast<int>(rigid.size());
  for (MarkerId id : rigid) {
    if (!id.is_valid() || id.value() >= sequence.num_markers()) {
      throw InvalidInputError("stabilisation: rigid marker id " +
                              std::to_string(id.value()) + " out of range");
    }
  }
  PoseTrack track;
  track.rigid_in_head = Vertices::Constant(
      n, 3, std::numeric_limits<double>::quiet_NaN());
  int at_neutral = 0;
  for (int i = 0; i < n; ++i) {
    if (sequence.IsValid(neutral_frame, rigid[i])) {
      track.rigid_in_head.row(i) =
          sequence.Position(neutral_frame, rigid[i]).transpose();
      ++at_neutral;
    }
  }
  if (at_neutral < 3) {
    throw InvalidInputError(
        "stabilisation: only " + std::to_string(at_neutral) +
        " rigid markers are visible in the neutral frame " +
        std::to_string(neutral_frame) + " (need 3)");
  }
  const int nf = sequence.num_frames();
  auto frame_capture = [&](int f, std::vector<bool>* vis) {
    Vertices p(n, 3);
    vis->assign(n, false);
    for (int i = 0; i < n; ++i) {
      p.row(i) = sequence.Position(f, rigid[i]).transpose();
      (*vis)[i] = sequence.IsValid(f, rigid[i]) &&
                  track.rigid_in_head.row(i).allFinite();
    }
    return p;
  };
  // Rigid markers unseen at the neutral frame: average their head-frame
  // position over frames whose pose the others determine.
  if (at_neutral < n) {
    Vertices sum = Vertices::Zero(n, 3);
    Eigen::VectorXi count = Eigen::VectorXi::Zero(n);
    std::vector<bool> vis;
    for (int f = 0; f < nf; ++f) {
      const Vertices p = frame_capture(f, &vis);
      const HeadPose pose = FitHeadPose(track.rigid_in_head, p, vis, options);
      if (!pose.valid) continue;
      const Rigid3 head_from_capture = pose.capture_from_head.Inverse();
      for (int i = 0; i < n; ++i) {
        if (!track.rigid_in_head.row(i).allFinite() &&
            sequence.IsValid(f, rigid[i])) {
          sum.row(i) += head_from_capture.Apply(Vec3(p.row(i).transpose()))
                            .transpose();
          ++count[i];
        }
      }
    }
    for (int i = 0; i < n; ++i) {
      if (count[i] > 0) track.rigid_in_head.row(i) = sum.row(i) / count[i];
    }
  }
  track.poses.resize(nf);
  Rigid3 last;
  double sum2 = 0;
  std::int64_t count = 0;
  std::vector<bool> vis;
  for (int f = 0; f < nf; ++f) {
    const Vertices p = frame_capture(f, &vis);
    HeadPose pose = FitHeadPose(track.rigid_in_head, p, vis, options);
    if (pose.valid) {
      last = pose.capture_from_head;
      sum2 += pose.rms_residual_mm * pose.rms_residual_mm * pose.num_markers;
      count += pose.num_markers;
      track.max_residual_mm = std::max(track.max_residual_mm, pose.max_residual_mm);
    } else {
      pose.capture_from_head = last;
      ++track.num_invalid_frames;
    }
    track.poses[f] = pose;
    if (progress && (f % 64 == 0 || f + 1 == nf)) {
      if (!progress({"stabilise head", static_cast<std::size_t>(f + 1),
                     static_cast<std::size_t>(nf)})) {
        throw Error("stabilisation cancelled");
      }
    }
  }
  track.rms_residual_mm = count ? std::sqrt(sum2 / count) : 0.0;
  return track;
}

}  // namespace exclone::solve
