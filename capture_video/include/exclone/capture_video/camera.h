// Calibrated cameras and rigs: the OpenCV pinhole + distortion model, read
// from and written to OpenCV YAML (cv::FileStorage) files.
//
// Model (OpenCV's, https://docs.opencv.org/4.x/d9/d0c/group__calib3d.html):
//   p_cam = R · p_world + t                    (camera_from_world, mm)
//   x' = X/Z, y' = Y/Z                          (normalised image coords)
//   radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
//   x'' = x' radial + 2 p1 x'y' + p2 (r² + 2x'²)
//   y'' = y' radial + p1 (r² + 2y'²) + 2 p2 x'y'
//   u = fx x'' + cx,  v = fy y'' + cy          (pixels)
// Pixel coordinates are OpenCV's: x right, y down, the centre of the
// top-left pixel at (0, 0). The camera looks along its +Z axis with +Y down.
// The world frame is the rig's: extrinsics map it into each camera; its
// unit is millimetres (T in mm), so triangulated points are in mm.
//
// File format (YAML, `%YAML:1.0`, read and written by cv::FileStorage):
//
// 1. A single camera exactly as OpenCV's calibration sample
//    (samples/cpp/calibration.cpp) writes it, at the top level:
//      image_width: 1280
//      image_height: 720
//      camera_matrix: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [...]}
//      distortion_coefficients: !!opencv-matrix {rows: 5, cols: 1, ...}
//    optionally with extrinsics (see below); other keys (avg_reprojection_
//    error, extrinsic_parameters of the calibration board...) are ignored.
// 2. A rig: a sequence `cameras`, each element a map with the keys above
//    plus an optional `name`:
//      cameras:
//        - { name: cam0, image_width: 1280, image_height: 720,
//            camera_matrix: !!opencv-matrix ..., distortion_coefficients: ...,
//            R: !!opencv-matrix {rows: 3, cols: 3, ...},
//            T: !!opencv-matrix {rows: 3, cols: 1, ...} }
// Extrinsics (camera_from_world) are either `R` (3×3 rotation matrix) or
// `rvec` (3×1 Rodrigues vector), plus `T` or `tvec` (3×1, mm). Without them
// the camera sits at the world origin (R = I, t = 0).
// distortion_coefficients has 0, 4, 5 or 8 entries (k1 k2 p1 p2 [k3
// [k4 k5 k6]]); the thin-prism/tilt models (12, 14) are rejected.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/types.h"

namespace exclone {

/// One calibrated camera (intrinsics, distortion, camera_from_world pose).
struct Camera {
  std::string name;      ///< e.g. "cam0" (may be empty)
  int image_width = 0;   ///< pixels
  int image_height = 0;  ///< pixels
  /// K = [fx 0 cx; 0 fy cy; 0 0 1] in pixels.
  Mat3 camera_matrix = Mat3::Identity();
  /// 0, 4, 5 or 8 OpenCV coefficients k1 k2 p1 p2 [k3 [k4 k5 k6]].
  Eigen::VectorXd distortion;
  Mat3 rotation = Mat3::Identity();   ///< R of camera_from_world
  Vec3 translation = Vec3::Zero();    ///< t of camera_from_world, mm

  /// Camera centre in the world frame, −Rᵀt (mm).
  Vec3 Center() const { return -rotation.transpose() * translation; }
  /// Checks sizes, a proper rotation, positive focal lengths, finite
  /// values and a supported distortion length. Fills `why` on failure.
  bool Check(std::string* why = nullptr) const;
};

/// Cameras of one capture session, in the order of the videos.
struct CameraRig {
  std::vector<Camera> cameras;
  int num_cameras() const { return static_cast<int>(cameras.size()); }
};

/// Reads a calibration file (either layout above).
/// \throws IoError naming the file if it cannot be opened or parsed, or a
///         key is missing/malformed (names the camera and the key).
CameraRig ReadCameraRig(const std::filesystem::path& path);
/// Same as ReadCameraRig on YAML text in memory (`name` is used in messages).
CameraRig ReadCameraRigFromString(const std::string& yaml,
                                  const std::string& name = "<memory>");

/// Writes a rig in layout 2 (a single camera too), extrinsics as R and T,
/// atomically. \throws InvalidInputError if a camera fails Check(),
///         IoError if the file cannot be written.
void WriteCameraRig(const std::filesystem::path& path, const CameraRig& rig);
/// Same as WriteCameraRig, into a string.
std::string WriteCameraRigToString(const CameraRig& rig);

/// Projects a world point (mm) to distorted pixel coordinates.
/// `in_front` (optional) is set to whether the point has Z > 0 in the camera.
Vec2 ProjectPoint(const Camera& camera, const Vec3& point_in_world,
                  bool* in_front = nullptr);

/// Removes lens distortion from a pixel position: returns the normalised
/// image coordinates (x', y') = (X/Z, Y/Z) of its ray, found iteratively.
Vec2 UndistortToNormalized(const Camera& camera, const Vec2& pixel);
/// Undistorted pixel position K·(x', y', 1) of a distorted pixel.
Vec2 UndistortPixel(const Camera& camera, const Vec2& pixel);

}  // namespace exclone
