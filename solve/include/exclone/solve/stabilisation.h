// Head stabilisation: the rigid pose of the head in every frame from the
// markers on the skull / head rig (role `rigid`), so the face's own motion
// can be expressed in the head frame.
//
// The head frame is the capture frame at the neutral frame: the pose of the
// neutral frame is the identity and a rigid marker's head-frame position is
// its neutral position (markers missing in the neutral frame get theirs from
// the frames where they are seen, mapped back by the pose). Per frame the
// pose capture_from_head is fitted in closed form (Umeyama, FitRigid), then
// refined in Ceres with a Huber loss (scale in mm) so a marker that slipped
// or was mislabelled in that frame pulls less.
#pragma once

#include <string>
#include <vector>

#include "exclone/core/markers.h"
#include "exclone/core/progress.h"
#include "exclone/core/transform.h"

namespace exclone::solve {

struct StabilisationOptions {
  double loss_scale_mm = 1.0;  ///< Huber scale of the refinement (mm)
  bool refine = true;          ///< Ceres refinement after the closed form
  int max_iterations = 20;     ///< Ceres iterations per frame
  int min_markers = 3;         ///< fewer visible rigid markers: no pose
  bool Check(std::string* why = nullptr) const;
};

struct HeadPose {
  Rigid3 capture_from_head;  ///< head frame → capture frame (mm)
  bool valid = false;        ///< false: too few rigid markers (pose held)
  int num_markers = 0;       ///< visible rigid markers used
  double rms_residual_mm = 0;  ///< RMS ‖pose·p_head − p_capture‖
  double max_residual_mm = 0;
};

struct PoseTrack {
  std::vector<HeadPose> poses;  ///< one per frame
  /// #rigid×3 head-frame positions of the rigid markers (mm), in the order
  /// of the marker list given.
  Vertices rigid_in_head;
  int num_invalid_frames = 0;
  double rms_residual_mm = 0;  ///< over all valid frames and markers
  double max_residual_mm = 0;
};

/// Fits the head pose of every frame.
/// \param rigid ≥ 3 marker ids of the rigid set.
/// \param neutral_frame the frame defining the head frame.
/// \pre at least 3 rigid markers visible in the neutral frame.
/// \throws InvalidInputError on bad ids, options, too few rigid markers
///         (names the neutral frame).
/// Frames with too few rigid markers get the previous valid pose (or the
/// identity) and valid = false.
PoseTrack EstimateHeadPoses(const MarkerSequence& sequence,
                            const std::vector<MarkerId>& rigid,
                            int neutral_frame,
                            const StabilisationOptions& options = {},
                            const ProgressCallback& progress = nullptr);

/// Fits one pose: rigid markers' head-frame positions `in_head` (#N×3) onto
/// their capture positions `in_capture` (#N×3, rows with visible[i] only),
/// closed form then robust refinement. Returns valid = false when fewer
/// than min_markers rows are visible.
HeadPose FitHeadPose(const Vertices& in_head, const Vertices& in_capture,
                     const std::vector<bool>& visible,
                     const StabilisationOptions& options = {});

}  // namespace exclone::solve
