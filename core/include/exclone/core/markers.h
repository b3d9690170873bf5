// MarkerSequence: recorded marker trajectories, the common currency of
// capture (readers, video tracking, synthetic recordings) and solve.
//
// Units and frames: positions are in millimetres in the recording's own
// (capture volume) frame, whatever unit the file stored (readers convert).
// Frames are indexed 0..num_frames()-1 in memory; `first_frame` keeps the
// file's own number of frame 0 (C3D files often start at 1 or later).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/types.h"

namespace exclone {

/// Analog channels sampled alongside the markers (force plates, EMG...).
struct AnalogData {
  std::vector<std::string> labels;  ///< one per channel
  std::vector<std::string> units;   ///< one per channel (may be empty strings)
  double rate = 0.0;                ///< samples per second (Hz)
  /// #samples×#channels, already scaled: (raw − offset)·scale·gen_scale.
  Eigen::MatrixXd samples;

  int num_channels() const { return static_cast<int>(labels.size()); }
  int num_samples() const { return static_cast<int>(samples.rows()); }
};

/// A labelled instant of the recording (foot strike, clap, take marker...).
struct MarkerEvent {
  std::string label;
  std::string context;  ///< e.g. "Left", "Right", "General" (may be empty)
  double time = 0.0;    ///< seconds from the start of frame 0
};

/// #frames × #markers × xyz marker trajectories with validity per sample.
///
/// Invariants (checked by Check()): positions is #frames×(3·#markers),
/// valid/residuals/camera_masks are #frames×#markers, invalid samples hold
/// NaN positions, valid ones are finite.
struct MarkerSequence {
  using PositionMatrix =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using MaskMatrix =
      Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic,
                    Eigen::RowMajor>;
  using ResidualMatrix =
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using CameraMaskMatrix =
      Eigen::Matrix<std::uint16_t, Eigen::Dynamic, Eigen::Dynamic,
                    Eigen::RowMajor>;

  std::vector<std::string> labels;        ///< one per marker, unique
  std::vector<std::string> descriptions;  ///< one per marker (may be empty)
  double frame_rate = 0.0;                ///< frames per second (Hz)
  std::int64_t first_frame = 1;           ///< file frame number of frame 0
  /// #frames×(3·#markers): row f holds x0 y0 z0 x1 y1 z1 ... in mm.
  PositionMatrix positions;
  /// #frames×#markers: 1 where the marker was seen, 0 where it is missing.
  MaskMatrix valid;
  /// #frames×#markers: reconstruction residual in mm (C3D 4th word), 0 when
  /// unknown, −1 where invalid.
  ResidualMatrix residuals;
  /// #frames×#markers: bit i set if camera i+1 saw the marker (C3D), else 0.
  CameraMaskMatrix camera_masks;
  AnalogData analog;
  std::vector<MarkerEvent> events;
  /// Free-form facts of the source file (manufacturer, software, processor,
  /// storage, original units...), shown by `exclone inspect`.
  std::map<std::string, std::string> metadata;

  int num_frames() const { return static_cast<int>(positions.rows()); }
  int num_markers() const { return static_cast<int>(labels.size()); }

  /// Resizes to #frames×#markers, every sample invalid (NaN), keeping labels
  /// (which must already hold #markers entries).
  void Allocate(int num_frames);

  Vec3 Position(int frame, MarkerId marker) const {
    return positions.block<1, 3>(frame, 3 * marker.value()).transpose();
  }
  bool IsValid(int frame, MarkerId marker) const {
    return valid(frame, marker.value()) != 0;
  }
  void SetPosition(int frame, MarkerId marker, const Vec3& p) {
    positions.block<1, 3>(frame, 3 * marker.value()) = p.transpose();
    valid(frame, marker.value()) = 1;
  }
  void SetInvalid(int frame, MarkerId marker);

  /// Marker with this exact label, or nullopt.
  std::optional<MarkerId> FindMarker(const std::string& label) const;
  /// Number of valid frames of one marker.
  int ValidCount(MarkerId marker) const;
  /// Number of invalid (frame, marker) samples.
  std::int64_t InvalidSampleCount() const;
  /// Time of frame f in seconds (f / frame_rate).
  double Time(int frame) const {
    return frame_rate > 0 ? frame / frame_rate : 0.0;
  }

  /// Checks the invariants above. Returns false and fills `why`.
  bool Check(std::string* why = nullptr) const;
};

}  // namespace exclone
