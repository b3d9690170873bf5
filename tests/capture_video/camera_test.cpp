#include "exclone/capture_video/camera.h"

#include <fstream>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "exclone/core/errors.h"
#include "test_support.h"

namespace exclone {
namespace {

Camera MakeCamera(const std::string& name, double yaw_deg, bool distortion) {
  Camera c;
  c.name = name;
  c.image_width = 1280;
  c.image_height = 720;
  c.camera_matrix << 1100, 0, 642.5, 0, 1095, 358.25, 0, 0, 1;
  if (distortion) {
    c.distortion.resize(5);
    c.distortion << -0.21, 0.08, 0.0013, -0.0007, -0.01;
  }
  c.rotation =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  c.translation = Vec3(-30, 12.5, 900);
  return c;
}

TEST(CameraRig, YamlRoundTripIsExact) {
  CameraRig rig;
  rig.cameras = {MakeCamera("left", 12, true), MakeCamera("right", -15, false)};
  rig.cameras[1].distortion.resize(8);
  rig.cameras[1].distortion << 0.1, -0.05, 0.001, 0.002, 0.01, 0.02, -0.01,
      0.005;
  const auto dir = test::CreateTestDir();
  WriteCameraRig(dir / "rig.yml", rig);
  const CameraRig back = ReadCameraRig(dir / "rig.yml");
  ASSERT_EQ(back.num_cameras(), 2);
  for (int i = 0; i < 2; ++i) {
    const Camera &a = rig.cameras[i], &b = back.cameras[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.image_width, a.image_width);
    EXPECT_EQ(b.image_height, a.image_height);
    // cv::FileStorage prints doubles with 17 significant digits.
    EXPECT_TRUE(test::MatrixNear(b.camera_matrix, a.camera_matrix, 0));
    EXPECT_TRUE(test::MatrixNear(b.distortion, a.distortion, 0));
    EXPECT_TRUE(test::MatrixNear(b.rotation, a.rotation, 0));
    EXPECT_TRUE(test::MatrixNear(b.translation, a.translation, 0));
  }
}

// The layout samples/cpp/calibration.cpp writes (abridged, real key names).
constexpr char kOpenCvSampleYaml[] = R"(%YAML:1.0
---
calibration_time: "Sun 13 Dec 2026 05:00:00 UTC"
nframes: 20
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
)";

TEST(CameraRig, ReadsTheOpenCvCalibrationSampleLayout) {
  const CameraRig rig = ReadCameraRigFromString(kOpenCvSampleYaml, "sample");
  ASSERT_EQ(rig.num_cameras(), 1);
  const Camera& c = rig.cameras[0];
  EXPECT_EQ(c.image_width, 640);
  EXPECT_EQ(c.image_height, 480);
  EXPECT_DOUBLE_EQ(c.camera_matrix(0, 0), 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(c.camera_matrix(1, 2), 2.3557082909788173e+02);
  ASSERT_EQ(c.distortion.size(), 5);
  EXPECT_DOUBLE_EQ(c.distortion[4], 2.3839153080878486e-01);
  EXPECT_TRUE(c.rotation.isIdentity(0));
  EXPECT_TRUE(c.translation.isZero(0));
}

TEST(CameraRig, ReadsRvecTvecExtrinsics) {
  const std::string yaml = R"(%YAML:1.0
cameras:
  - image_width: 100
    image_height: 80
    camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 100., 0., 50., 0., 100., 40., 0., 0., 1. ]
    rvec: !!opencv-matrix
      rows: 3
      cols: 1
      dt: d
      data: [ 0., 0.5, 0. ]
    tvec: !!opencv-matrix
      rows: 3
      cols: 1
      dt: d
      data: [ 1., 2., 300. ]
)";
  const CameraRig rig = ReadCameraRigFromString(yaml);
  ASSERT_EQ(rig.num_cameras(), 1);
  const Mat3 expected =
      Eigen::AngleAxisd(0.5, Vec3::UnitY()).toRotationMatrix();
  EXPECT_TRUE(test::MatrixNear(rig.cameras[0].rotation, expected, 1e-12));
  EXPECT_TRUE(test::MatrixNear(rig.cameras[0].translation, Vec3(1, 2, 300), 0));
  EXPECT_EQ(rig.cameras[0].name, "cam0");
}

void ExpectIoError(const std::string& yaml, const std::string& fragment) {
  try {
    ReadCameraRigFromString(yaml, "bad.yml");
    ADD_FAILURE() << "no error for: " << fragment;
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.yml"), std::string::npos)
        << e.what();
  }
}

TEST(CameraRig, BadFilesGiveClearErrors) {
  EXPECT_THROW(ReadCameraRig("/nonexistent/rig.yml"), IoError);
  ExpectIoError("", "empty");
  ExpectIoError("%YAML:1.0\nfoo: 1\n", "neither 'cameras' nor 'camera_matrix'");
  ExpectIoError("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 2\n"
                "  cols: 2\n  dt: d\n  data: [1., 0., 0., 1.]\n"
                "image_width: 10\nimage_height: 10\n",
                "3x3");
  ExpectIoError("%YAML:1.0\ncameras:\n  - image_width: 10\n"
                "    image_height: 10\n",
                "camera_matrix");
  ExpectIoError("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 3\n"
                "  cols: 3\n  dt: d\n  data: [1., 0., 0., 0., 1., 0., 0., 0., "
                "1.]\n",
                "image_width");
  ExpectIoError("%YAML:1.0\n[[[ not yaml", "cannot parse");
}

TEST(Camera, ProjectionMatchesOpenCv) {
  const Camera c = MakeCamera("c", 20, true);
  cv::Mat k(3, 3, CV_64F), d(5, 1, CV_64F), rvec, tvec(3, 1, CV_64F), r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    tvec.at<double>(i) = c.translation[i];
    for (int j = 0; j < 3; ++j) {
      k.at<double>(i, j) = c.camera_matrix(i, j);
      r.at<double>(i, j) = c.rotation(i, j);
    }
  }
  for (int i = 0; i < 5; ++i) d.at<double>(i) = c.distortion[i];
  cv::Rodrigues(r, rvec);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 20; ++i) {
    points.emplace_back(-150 + 15 * i, 80 - 9 * i, 40 * std::sin(i));
  }
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, rvec, tvec, k, d, expected);
  for (int i = 0; i < 20; ++i) {
    const Vec2 p = ProjectPoint(
        c, Vec3(points[i].x, points[i].y, points[i].z));
    EXPECT_NEAR(p.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(p.y(), expected[i].y, 1e-9);
    // Undistortion inverts the lens model.
    const Vec2 xy = UndistortToNormalized(c, p);
    const Vec3 cam = c.rotation * Vec3(points[i].x, points[i].y, points[i].z) +
                     c.translation;
    EXPECT_NEAR(xy.x(), cam.x() / cam.z(), 1e-10);
    EXPECT_NEAR(xy.y(), cam.y() / cam.z(), 1e-10);
  }
}

TEST(Camera, CheckRejectsBadCalibrations) {
  Camera c = MakeCamera("c", 0, false);
  std::string why;
  EXPECT_TRUE(c.Check(&why)) << why;
  c.rotation(0, 0) = 2;
  EXPECT_FALSE(c.Check(&why));
  c = MakeCamera("c", 0, false);
  c.distortion.resize(3);
  c.distortion.setZero();
  EXPECT_FALSE(c.Check(&why));
  EXPECT_NE(why.find("0, 4, 5 or 8"), std::string::npos);
  c = MakeCamera("c", 0, false);
  c.camera_matrix(0, 0) = -5;
  EXPECT_FALSE(c.Check(&why));
}

}  // namespace
}  // namespace exclone
