#include "exclone/capture_video/camera.h"

#include <cmath>
#include <sstream>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

namespace exclone {
namespace {

// Applies the OpenCV distortion polynomial to normalised coordinates.
Vec2 Distort(const Eigen::VectorXd& d, const Vec2& xy) {
  if (d.size() == 0) return xy;
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3];
  const double k3 = d.size() >= 5 ? d[4] : 0.0;
  double denominator = 1.0;
  if (d.size() >= 8) denominator += d[5] * r2 + d[6] * r4 + d[7] * r6;
  const double radial = (1.0 + k1 * r2 + k2 * r4 + k3 * r6) / denominator;
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

std::string Where(const std::string& file, int camera) {
  std::ostringstream os;
  os << "calibration '" << file << "'";
  if (camera >= 0) os << ", camera " << camera;
  return os.str();
}

// Reads a double matrix node of the expected shape (rows×cols, or any
// length when `any_length_vector`).
cv::Mat ReadMatrix(const cv::FileNode& node, const std::string& key,
                   const std::string& where, bool required) {
  const cv::FileNode child = node[key];
  if (child.empty() || child.isNone()) {
    if (required) throw IoError(where + ": missing key '" + key + "'");
    return {};
  }
  cv::Mat m;
  try {
    child >> m;
  } catch (const cv::Exception& e) {
    throw IoError(where + ": key '" + key + "' is not an opencv-matrix (" +
                  e.msg + ")");
  }
  if (m.empty()) {
    if (child.isSeq() && child.size() == 0 && !required) return {};
    throw IoError(where + ": key '" + key + "' is not an opencv-matrix");
  }
  m.convertTo(m, CV_64F);
  return m;
}

Camera ReadCamera(const cv::FileNode& node, const std::string& where) {
  Camera camera;
  if (!node["name"].empty() && node["name"].isString()) {
    camera.name = static_cast<std::string>(node["name"]);
  }
  for (const char* key : {"image_width", "image_height"}) {
    if (node[key].empty() || !node[key].isInt()) {
      throw IoError(where + ": missing or non-integer '" + key + "'");
    }
  }
  camera.image_width = static_cast<int>(node["image_width"]);
  camera.image_height = static_cast<int>(node["image_height"]);

  const cv::Mat k = ReadMatrix(node, "camera_matrix", where, true);
  if (k.rows != 3 || k.cols != 3) {
    throw IoError(where + ": camera_matrix must be 3x3, got " +
                  std::to_string(k.rows) + "x" + std::to_string(k.cols));
  }
  cv::cv2eigen(k, camera.camera_matrix);

  const cv::Mat d = ReadMatrix(node, "distortion_coefficients", where, false);
  if (!d.empty()) {
    if (d.rows != 1 && d.cols != 1) {
      throw IoError(where + ": distortion_coefficients must be a vector");
    }
    const cv::Mat flat = d.reshape(1, static_cast<int>(d.total()));
    camera.distortion.resize(flat.rows);
    for (int i = 0; i < flat.rows; ++i) {
      camera.distortion[i] = flat.at<double>(i);
    }
  }

  cv::Mat r = ReadMatrix(node, "R", where, false);
  if (r.empty()) {
    const cv::Mat rvec = ReadMatrix(node, "rvec", where, false);
    if (!rvec.empty()) {
      if (rvec.total() != 3) throw IoError(where + ": rvec must be 3x1");
      cv::Rodrigues(rvec.reshape(1, 3), r);
    }
  }
  if (!r.empty()) {
    if (r.rows != 3 || r.cols != 3) throw IoError(where + ": R must be 3x3");
    cv::cv2eigen(r, camera.rotation);
  }
  cv::Mat t = ReadMatrix(node, "T", where, false);
  if (t.empty()) t = ReadMatrix(node, "tvec", where, false);
  if (!t.empty()) {
    if (t.total() != 3) throw IoError(where + ": T/tvec must be 3x1");
    const cv::Mat flat = t.reshape(1, 3);
    camera.translation = Vec3(flat.at<double>(0), flat.at<double>(1),
                              flat.at<double>(2));
  }
  std::string why;
  if (!camera.Check(&why)) throw IoError(where + ": " + why);
  return camera;
}

CameraRig ReadRig(cv::FileStorage& fs, const std::string& name) {
  CameraRig rig;
  const cv::FileNode cameras = fs["cameras"];
  if (!cameras.empty()) {
    if (!cameras.isSeq()) {
      throw IoError(Where(name, -1) + ": 'cameras' must be a sequence");
    }
    int i = 0;
    for (auto it = cameras.begin(); it != cameras.end(); ++it, ++i) {
      if (!(*it).isMap()) {
        throw IoError(Where(name, i) + ": entry is not a map");
      }
      rig.cameras.push_back(ReadCamera(*it, Where(name, i)));
      if (rig.cameras.back().name.empty()) {
        rig.cameras.back().name = "cam" + std::to_string(i);
      }
    }
    if (rig.cameras.empty()) {
      throw IoError(Where(name, -1) + ": 'cameras' is empty");
    }
    return rig;
  }
  if (fs["camera_matrix"].empty()) {
    throw IoError(Where(name, -1) +
                  ": neither 'cameras' nor 'camera_matrix' found (not an "
                  "OpenCV calibration file?)");
  }
  rig.cameras.push_back(ReadCamera(fs.root(), Where(name, -1)));
  if (rig.cameras[0].name.empty()) rig.cameras[0].name = "cam0";
  return rig;
}

}  // namespace

bool Camera::Check(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (image_width <= 0 || image_height <= 0) {
    return fail("image size must be positive, got " +
                std::to_string(image_width) + "x" +
                std::to_string(image_height));
  }
  if (!camera_matrix.allFinite() || !rotation.allFinite() ||
      !translation.allFinite() || !distortion.allFinite()) {
    return fail("non-finite calibration value");
  }
  if (!(camera_matrix(0, 0) > 0) || !(camera_matrix(1, 1) > 0)) {
    return fail("focal lengths fx, fy must be positive");
  }
  if (camera_matrix(1, 0) != 0 || camera_matrix(2, 0) != 0 ||
      camera_matrix(2, 1) != 0 || camera_matrix(2, 2) != 1) {
    return fail("camera_matrix must be [fx s cx; 0 fy cy; 0 0 1]");
  }
  const auto n = distortion.size();
  if (n != 0 && n != 4 && n != 5 && n != 8) {
    return fail("distortion_coefficients must have 0, 4, 5 or 8 entries, "
                "got " + std::to_string(n));
  }
  constexpr double kRotationTolerance = 1e-6;
  if ((rotation.transpose() * rotation - Mat3::Identity()).norm() >
          kRotationTolerance ||
      rotation.determinant() < 0) {
    return fail("R is not a proper rotation matrix");
  }
  return true;
}

CameraRig ReadCameraRig(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError("calibration '" + path.string() + "': no such file");
  }
  return ReadCameraRigFromString(ReadFileToString(path), path.string());
}

CameraRig ReadCameraRigFromString(const std::string& yaml,
                                  const std::string& name) {
  if (yaml.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw IoError(Where(name, -1) + ": file is empty");
  }
  cv::FileStorage fs;
  try {
    fs.open(yaml, cv::FileStorage::READ | cv::FileStorage::MEMORY |
                      cv::FileStorage::FORMAT_AUTO);
  } catch (const cv::Exception& e) {
    throw IoError(Where(name, -1) + ": cannot parse (" + e.msg + ")");
  }
  if (!fs.isOpened()) throw IoError(Where(name, -1) + ": cannot parse");
  try {
    return ReadRig(fs, name);
  } catch (const cv::Exception& e) {
    throw IoError(Where(name, -1) + ": " + e.msg);
  }
}

std::string WriteCameraRigToString(const CameraRig& rig) {
  if (rig.cameras.empty()) throw InvalidInputError("rig has no cameras");
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE |
                                 cv::FileStorage::MEMORY |
                                 cv::FileStorage::FORMAT_YAML);
  fs << "cameras" << "[";
  for (int i = 0; i < rig.num_cameras(); ++i) {
    const Camera& c = rig.cameras[i];
    std::string why;
    if (!c.Check(&why)) {
      throw InvalidInputError("camera " + std::to_string(i) + ": " + why);
    }
    cv::Mat k, r, d, t;
    cv::eigen2cv(c.camera_matrix, k);
    cv::eigen2cv(c.rotation, r);
    cv::eigen2cv(c.translation, t);
    d = cv::Mat(static_cast<int>(c.distortion.size()), 1, CV_64F);
    for (int j = 0; j < d.rows; ++j) d.at<double>(j) = c.distortion[j];
    fs << "{";
    fs << "name" << (c.name.empty() ? "cam" + std::to_string(i) : c.name);
    fs << "image_width" << c.image_width << "image_height" << c.image_height;
    fs << "camera_matrix" << k;
    if (d.rows > 0) fs << "distortion_coefficients" << d;
    fs << "R" << r << "T" << t;
    fs << "}";
  }
  fs << "]";
  return fs.releaseAndGetString();
}

void WriteCameraRig(const std::filesystem::path& path, const CameraRig& rig) {
  const std::string text = WriteCameraRigToString(rig);
  WriteFileAtomically(
      path, [&](std::ostream& os) { os << text; }, /*binary=*/false);
}

Vec2 ProjectPoint(const Camera& camera, const Vec3& point_in_world,
                  bool* in_front) {
  const Vec3 p = camera.rotation * point_in_world + camera.translation;
  if (in_front) *in_front = p.z() > 0;
  const Vec2 xy = Distort(camera.distortion, p.head<2>() / p.z());
  const Mat3& k = camera.camera_matrix;
  return {k(0, 0) * xy.x() + k(0, 1) * xy.y() + k(0, 2),
          k(1, 1) * xy.y() + k(1, 2)};
}

Vec2 UndistortToNormalized(const Camera& camera, const Vec2& pixel) {
  const Mat3& k = camera.camera_matrix;
  // Distorted normalised coordinates (inverting K exactly, skew included).
  const double yd = (pixel.y() - k(1, 2)) / k(1, 1);
  const double xd = (pixel.x() - k(0, 2) - k(0, 1) * yd) / k(0, 0);
  const Vec2 target(xd, yd);
  if (camera.distortion.size() == 0) return target;
  // Newton on Distort(xy) = target with a finite-difference Jacobian: more
  // robust than OpenCV's default 5 fixed-point iterations for strong lenses.
  Vec2 xy = target;
  constexpr double kStep = 1e-7;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const Vec2 r = Distort(camera.distortion, xy) - target;
    if (r.norm() < 1e-14) break;
    Eigen::Matrix2d j;
    j.col(0) = (Distort(camera.distortion, xy + Vec2(kStep, 0)) - target -
                r) / kStep;
    j.col(1) = (Distort(camera.distortion, xy + Vec2(0, kStep)) - target -
                r) / kStep;
    const Vec2 step = j.colPivHouseholderQr().solve(r);
    if (!step.allFinite()) break;
    xy -= step;
  }
  return xy;
}

Vec2 UndistortPixel(const Camera& camera, const Vec2& pixel) {
  const Vec2 xy = UndistortToNormalized(camera, pixel);
  const Mat3& k = camera.camera_matrix;
  return {k(0, 0) * xy.x() + k(0, 1) * xy.y() + k(0, 2),
          k(1, 1) * xy.y() + k(1, 2)};
}

}  // namespace exclone
