#include "exclone/capture_video/face_landmarks.h"

#include "exclone/core/errors.h"
#include "exclone/core/log.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "one_euro.h"
#include "video_source.h"
#include <Eigen/Dense>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#if EXCLONE_HAVE_DLIB
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#endif

namespace exclone {

namespace {
constexpr int kNumLandmarks = 68;
}  // namespace

bool FaceTrackerOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (detection_max_side_px < 0) return fail("detection_max_side_px < 0");
  if (detector_upsample < 0 || detector_upsample > 3) {
    return fail("detector_upsample must be in 0..3");
  }
  if (redetect_interval < 1) return fail("redetect_interval must be >= 1");
  if (!(identity_shape_scale > 0) || !(identity_colour_scale_lab > 0) ||
      !(max_identity_distance >= 0)) {
    return fail("identity scales must be > 0 and max_identity_distance >= 0");
  }
  if (!(cut_mean_difference > 0))
    return fail("cut_mean_difference must be > 0");
  if (!(cut_threshold > 0 && cut_threshold <= 1)) {
    return fail("cut_threshold must be in (0, 1]");
  }
  if (!(min_cutoff_hz > 0) || !(beta >= 0) || !(derivative_cutoff_hz > 0)) {
    return fail("One-Euro parameters must be positive");
  }
  if (max_gap_frames < 0) return fail("max_gap_frames must be >= 0");
  if (max_frames < 0) return fail("max_frames must be >= 0");
  return true;
}

std::vector<std::string> FaceLandmarkLabels() {
  std::vector<std::string> labels;
  for (int i = 0; i < kNumLandmarks; ++i) {
    char name[8];
    std::snprintf(name, sizeof(name), "lm%02d", i);
    labels.push_back(name);
  }
  return labels;
}

#if !EXCLONE_HAVE_DLIB

bool MarkerlessAvailable() { return false; }

MarkerSequence TrackFaceLandmarksInVideo(const std::filesystem::path&,
                                         const FaceTrackerOptions&,
                                         const ProgressCallback&,
                                         FaceTrackingSummary*) {
  throw InvalidInputError(
      "markerless tracking needs dlib, and this exclone was built without "
      "it: install libdlib-dev and libdlib-data (scripts/install-deps), then "
      "re-run cmake and rebuild");
}

#else

bool MarkerlessAvailable() { return true; }

namespace {

using Shape = Eigen::Matrix<double, kNumLandmarks, 2>;

cv::Mat GreyHistogram(const cv::Mat& gray) {
  cv::Mat hist;
  const int channels[] = {0};
  const int bins[] = {32};
  const float range[] = {0, 256};
  const float* ranges[] = {range};
  cv::calcHist(&gray, 1, channels, cv::Mat(), hist, 1, bins, ranges);
  cv::normalize(hist, hist, 1, 0, cv::NORM_L1);
  return hist;
}

double Iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

cv::Rect ToCv(const dlib::rectangle& r) {
  return cv::Rect(int(r.left()), int(r.top()), int(r.width()), int(r.height()));
}

// The landmarks in a frame of the face's own: centroid at 0, the eye
// centres' distance 1, the eye line along +x. What stays of a face's shape
// in it is its proportions (nose length, chin height, mouth width, eye
// size, in interocular distances), which tell two characters apart when
// colour does not (same lighting, similar skin).
Shape NormalisedShape(const Shape& p) {
  const Eigen::RowVector2d left = p.middleRows(36, 6).colwise().mean();
  const Eigen::RowVector2d right = p.middleRows(42, 6).colwise().mean();
  const Eigen::RowVector2d axis = right - left;
  const double io = std::max(axis.norm(), 1e-6);
  const double c = axis.x() / io, s = axis.y() / io;
  Eigen::Matrix2d r;  // rotates the eye line onto +x, applied to rows
  r << c, -s, s, c;
  Shape q = (p.rowwise() - p.colwise().mean()) * r / io;
  return q;
}

// RMS distance between two normalised shapes after the best similarity
// alignment of `b` onto `a` (Procrustes; both are already centred).
double ShapeDistance(const Shape& a, const Shape& b) {
  const Eigen::Matrix2d m = b.transpose() * a;
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(
      m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix2d rot = svd.matrixU() * svd.matrixV().transpose();
  if (rot.determinant() < 0) {
    Eigen::Matrix2d d = Eigen::Matrix2d::Identity();
    d(1, 1) = -1;
    rot = svd.matrixU() * d * svd.matrixV().transpose();
  }
  const double scale =
      (b * rot).cwiseProduct(a).sum() / std::max(b.squaredNorm(), 1e-12);
  return std::sqrt((a - scale * b * rot).squaredNorm() / kNumLandmarks);
}

// Mean CIE Lab colour (OpenCV 8-bit scale) inside the landmarks' hull: the
// face's skin, without the hair and background a box holds.
Eigen::Vector3d FaceColour(const cv::Mat& bgr, const Shape& p) {
  std::vector<cv::Point> points, hull;
  for (int i = 0; i < kNumLandmarks; ++i) {
    points.emplace_back(int(std::lround(p(i, 0))), int(std::lround(p(i, 1))));
  }
  cv::convexHull(points, hull);
  const cv::Rect box =
      cv::boundingRect(hull) & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (box.area() <= 0) return Eigen::Vector3d::Constant(NAN);
  cv::Mat mask = cv::Mat::zeros(box.size(), CV_8U);
  for (cv::Point& h : hull) h -= box.tl();
  cv::fillConvexPoly(mask, hull, 255);
  cv::Mat lab;
  cv::cvtColor(bgr(box), lab, cv::COLOR_BGR2Lab);
  const cv::Scalar m = cv::mean(lab, mask);
  return Eigen::Vector3d(m[0], m[1], m[2]);
}

// One face seen in consecutive frames of one shot.
struct Tracklet {
  std::vector<int> frames;
  std::vector<Shape> raw;  ///< landmarks per frame (px)
  std::vector<cv::Rect> boxes;
  std::vector<Shape> shapes;             ///< NormalisedShape per frame
  std::vector<Eigen::Vector3d> colours;  ///< FaceColour per frame
  double largest_area = 0;
  bool alive = true;  ///< may still continue into the next frame
  // Identity descriptor over the whole tracklet (Describe()).
  Shape mean_shape = Shape::Zero();
  Eigen::Vector3d colour = Eigen::Vector3d::Zero();

  void Describe() {
    mean_shape.setZero();
    for (const Shape& q : shapes) mean_shape += q;
    mean_shape /= double(shapes.size());
    // Median per channel: a frame with a hand or glass in front does not
    // count.
    for (int c = 0; c < 3; ++c) {
      std::vector<double> v;
      for (const Eigen::Vector3d& x : colours) {
        if (std::isfinite(x[c])) v.push_back(x[c]);
      }
      if (v.empty()) {
        colour[c] = NAN;
        continue;
      }
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      colour[c] = v[v.size() / 2];
    }
  }
};

// Every face of every frame is landmarked and chained into tracklets (by
// box overlap, broken at shot cuts); at the end the tracklets of the
// followed face are chosen by identity: the tracklet of the largest face
// of the first frame with a face is the reference, and every other one is
// compared with it by its mean face shape and skin colour over all its
// frames (a whole shot's worth of evidence, where one frame's expression or
// pose would mislead). Frames where only other faces are seen are marked
// without the face.
class FaceFollower {
 public:
  explicit FaceFollower(const FaceTrackerOptions& options) : options_(options) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(options.shape_predictor, ec)) {
      throw IoError("shape predictor '" + options.shape_predictor.string() +
                    "': no such file (apt-get install libdlib-data)");
    }
    try {
      dlib::deserialize(options.shape_predictor.string()) >> predictor_;
    } catch (const std::exception& e) {
      throw IoError("shape predictor '" + options.shape_predictor.string() +
                    "': cannot read (" + e.what() + ")");
    }
    if (options.detector == FaceDetectorKind::kDlibHog) {
      hog_ = dlib::get_frontal_face_detector();
    } else {
      if (!std::filesystem::is_regular_file(options.haar_cascade, ec) ||
          !haar_.load(options.haar_cascade.string())) {
        throw IoError("Haar cascade '" + options.haar_cascade.string() +
                      "': cannot load (apt-get install opencv-data)");
      }
    }
  }

  /// Detects and landmarks the faces of the next frame.
  void Process(const cv::Mat& bgr, FaceTrackingSummary* s) {
    cv::cvtColor(bgr, gray_, cv::COLOR_BGR2GRAY);
    const cv::Mat hist = GreyHistogram(gray_);
    bool cut = false;
    if (!previous_hist_.empty()) {
      cut = cv::compareHist(hist, previous_hist_, cv::HISTCMP_BHATTACHARYYA) >
                options_.cut_threshold ||
            cv::norm(gray_, previous_gray_, cv::NORM_L1) / gray_.total() >
                options_.cut_mean_difference;
    }
    previous_hist_ = hist;
    gray_.copyTo(previous_gray_);
    if (cut) {
      ++s->cuts;
      for (Tracklet& t : tracklets_) t.alive = false;
    }
    std::vector<int> alive;
    for (int i = 0; i < int(tracklets_.size()); ++i) {
      if (tracklets_[i].alive &&
          tracklets_[i].frames.back() >= frame_ - 1 - options_.max_gap_frames) {
        alive.push_back(i);
      } else {
        tracklets_[i].alive = false;
      }
    }
    std::vector<cv::Rect> boxes;
    bool any_in_last_frame = false;
    for (int i : alive) {
      any_in_last_frame |= tracklets_[i].frames.back() == frame_ - 1;
    }
    const bool detect =
        cut || !any_in_last_frame ||
        frames_since_detection_ + 1 >= options_.redetect_interval;
    if (detect) {
      boxes = DetectFaces(bgr);
      ++s->detector_runs;
      s->max_faces_in_frame =
          std::max(s->max_faces_in_frame, int(boxes.size()));
      frames_since_detection_ = 0;
    } else {
      // Between detections every face carries its box from its landmarks.
      std::vector<int> carried;
      for (int i : alive) {
        if (tracklets_[i].frames.back() != frame_ - 1) continue;
        boxes.push_back(CarriedBox(tracklets_[i]));
        carried.push_back(i);
      }
      alive = carried;
      ++frames_since_detection_;
    }
    dlib::cv_image<dlib::bgr_pixel> image(bgr);
    std::vector<char> taken(tracklets_.size(), 0);
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      const cv::Rect& box = boxes[k];
      const dlib::full_object_detection d =
          predictor_(image, dlib::rectangle(box.x, box.y, box.x + box.width - 1,
                                            box.y + box.height - 1));
      Shape raw;
      for (int i = 0; i < kNumLandmarks; ++i) {
        raw(i, 0) = double(d.part(i).x());
        raw(i, 1) = double(d.part(i).y());
      }
      int best = -1;
      if (detect) {
        double best_iou = 0.3;  // the same face moves less than this
        for (int i : alive) {
          const double iou = Iou(box, tracklets_[i].boxes.back());
          if (!taken[i] && iou > best_iou) {
            best_iou = iou;
            best = i;
          }
        }
      } else {
        best = alive[k];
      }
      if (best < 0) {
        tracklets_.emplace_back();
        taken.push_back(0);
        best = int(tracklets_.size()) - 1;
      }
      taken[best] = 1;
      Tracklet& t = tracklets_[best];
      if (detect) {
        // How the detector's box sits on the landmarks' box, so boxes
        // carried between detections look like the detector's to the model.
        const cv::Rect lm = LandmarkBox(raw);
        box_from_landmarks_ = {
            double(box.x - lm.x) / lm.width, double(box.y - lm.y) / lm.height,
            double(box.width) / lm.width, double(box.height) / lm.height};
      }
      t.frames.push_back(frame_);
      t.raw.push_back(raw);
      t.boxes.push_back(box);
      t.shapes.push_back(NormalisedShape(raw));
      t.colours.push_back(FaceColour(bgr, raw));
      t.largest_area = std::max(t.largest_area, double(box.area()));
    }
    ++frame_;
  }

  /// Chooses the followed face's tracklets; `found[f]` says whether frame
  /// f has it, `landmarks[f]` its raw landmarks.
  void Select(std::vector<Shape>* landmarks,
              std::vector<char>* found,
              std::vector<char>* other_faces) {
    landmarks->assign(frame_, Shape::Zero());
    found->assign(frame_, 0);
    other_faces->assign(frame_, 0);
    if (tracklets_.empty()) return;
    for (Tracklet& t : tracklets_) t.Describe();
    // Reference: the largest face of the first frame with a face.
    int reference = -1;
    const int first =
        std::min_element(tracklets_.begin(), tracklets_.end(),
                         [](const Tracklet& a, const Tracklet& b) {
                           return a.frames[0] < b.frames[0];
                         })
            ->frames[0];
    double largest = -1;
    for (int i = 0; i < int(tracklets_.size()); ++i) {
      const Tracklet& t = tracklets_[i];
      if (t.frames[0] == first && t.boxes[0].area() > largest) {
        largest = t.boxes[0].area();
        reference = i;
      }
    }
    const Tracklet& ref = tracklets_[reference];
    std::vector<double> distance(frame_, 1e300);
    for (int i = 0; i < int(tracklets_.size()); ++i) {
      const Tracklet& t = tracklets_[i];
      const double d = IdentityDistance(ref, t);
      const bool followed =
          i == reference || d <= options_.max_identity_distance;
      identity_distances_.push_back(
          {t.frames.front(), t.frames.back(), d, followed});
      for (std::size_t k = 0; k < t.frames.size(); ++k) {
        const int f = t.frames[k];
        if (!followed) {
          if (!(*found)[f]) (*other_faces)[f] = 1;
          continue;
        }
        // Two accepted faces in one frame: the more alike is the one.
        if (d < distance[f]) {
          distance[f] = d;
          (*landmarks)[f] = t.raw[k];
          (*found)[f] = 1;
          (*other_faces)[f] = 0;
        }
      }
    }
  }

  struct IdentityRecord {
    int first_frame, last_frame;
    double distance;
    bool followed;
  };
  const std::vector<IdentityRecord>& identity_distances() const {
    return identity_distances_;
  }

 private:
  // 0 for the same face; 1 at the acceptance limit of either cue alone.
  double IdentityDistance(const Tracklet& ref, const Tracklet& t) const {
    const double shape = ShapeDistance(ref.mean_shape, t.mean_shape) /
                         options_.identity_shape_scale;
    double colour =
        (ref.colour - t.colour).norm() / options_.identity_colour_scale_lab;
    if (!std::isfinite(colour)) colour = 0;
    return std::sqrt(shape * shape + colour * colour);
  }
  static cv::Rect LandmarkBox(const Shape& p) {
    const Eigen::Vector2d lo = p.colwise().minCoeff(),
                          hi = p.colwise().maxCoeff();
    return cv::Rect(int(lo.x()), int(lo.y()), std::max(1, int(hi.x() - lo.x())),
                    std::max(1, int(hi.y() - lo.y())));
  }
  cv::Rect CarriedBox(const Tracklet& t) const {
    const cv::Rect lm = LandmarkBox(t.raw.back());
    return cv::Rect(int(lm.x + box_from_landmarks_[0] * lm.width),
                    int(lm.y + box_from_landmarks_[1] * lm.height),
                    int(box_from_landmarks_[2] * lm.width),
                    int(box_from_landmarks_[3] * lm.height));
  }

  std::vector<cv::Rect> DetectFaces(const cv::Mat& bgr) {
    const int side = std::max(bgr.cols, bgr.rows);
    const double scale = options_.detection_max_side_px > 0 &&
                                 side > options_.detection_max_side_px
                             ? double(options_.detection_max_side_px) / side
                             : 1.0;
    cv::Mat small;
    if (scale < 1) {
      cv::resize(bgr, small, cv::Size(), scale, scale, cv::INTER_AREA);
    } else {
      small = bgr;
    }
    std::vector<cv::Rect> faces;
    if (options_.detector == FaceDetectorKind::kDlibHog) {
      dlib::cv_image<dlib::bgr_pixel> image(small);
      dlib::array2d<unsigned char> grey;
      dlib::assign_image(grey, image);
      for (int i = 0; i < options_.detector_upsample; ++i) {
        dlib::pyramid_up(grey);
      }
      const double up = std::pow(2.0, options_.detector_upsample);
      for (const dlib::rectangle& r : hog_(grey)) {
        const cv::Rect c = ToCv(r);
        faces.emplace_back(int(c.x / up), int(c.y / up), int(c.width / up),
                           int(c.height / up));
      }
    } else {
      cv::Mat g;
      cv::cvtColor(small, g, cv::COLOR_BGR2GRAY);
      cv::equalizeHist(g, g);
      haar_.detectMultiScale(g, faces, 1.1, 4, 0, cv::Size(40, 40));
    }
    for (cv::Rect& f : faces) {
      f = cv::Rect(int(f.x / scale), int(f.y / scale), int(f.width / scale),
                   int(f.height / scale));
    }
    return faces;
  }

  FaceTrackerOptions options_;
  dlib::shape_predictor predictor_;
  dlib::frontal_face_detector hog_;
  cv::CascadeClassifier haar_;
  cv::Mat gray_, previous_gray_, previous_hist_;
  std::vector<Tracklet> tracklets_;
  std::vector<IdentityRecord> identity_distances_;
  int frame_ = 0;
  int frames_since_detection_ = 0;
  std::array<double, 4> box_from_landmarks_{{0, 0, 1, 1}};
};

}  // namespace

MarkerSequence TrackFaceLandmarksInVideo(const std::filesystem::path& video,
                                         const FaceTrackerOptions& options,
                                         const ProgressCallback& progress,
                                         FaceTrackingSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("face tracker: " + why);
  cv::VideoCapture cap;
  const video::VideoInfo info = video::OpenVideo(video, &cap);
  FaceFollower follower(options);
  const double fps = info.frame_rate > 0 ? info.frame_rate : 25.0;
  FaceTrackingSummary s;
  s.frame_rate = info.frame_rate;
  s.image_width = info.width;
  s.image_height = info.height;
  std::size_t total = info.frame_count;
  if (options.max_frames > 0 &&
      (total == 0 || total > std::size_t(options.max_frames))) {
    total = options.max_frames;
  }
  cv::Mat frame;
  while (options.max_frames == 0 || s.num_frames < options.max_frames) {
    if (!cap.read(frame) || frame.empty()) break;
    if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
    follower.Process(frame, &s);
    ++s.num_frames;
    if (progress && !progress({"landmarks " + video.filename().string(),
                               std::size_t(s.num_frames), total})) {
      break;
    }
  }
  if (s.num_frames == 0) {
    throw IoError("video '" + video.string() + "': no frames could be read");
  }
  MarkerSequence out;
  out.labels = FaceLandmarkLabels();
  for (int i = 0; i < kNumLandmarks; ++i) {
    out.descriptions.push_back("dlib/Multi-PIE 68-point landmark " +
                               std::to_string(i) + " (px)");
  }
  out.frame_rate = info.frame_rate;
  out.first_frame = 0;
  out.Allocate(s.num_frames);
  std::vector<Shape> landmarks;
  std::vector<char> found, other_faces;
  follower.Select(&landmarks, &found, &other_faces);
  for (const auto& r : follower.identity_distances()) {
    s.tracklets.push_back(
        {r.first_frame, r.last_frame, r.distance, r.followed});
  }
  std::vector<video::OneEuroFilter> filters;
  for (int i = 0; i < 2 * kNumLandmarks; ++i) {
    filters.emplace_back(options.min_cutoff_hz, options.beta,
                         options.derivative_cutoff_hz);
  }
  const double dt = 1.0 / fps;
  for (int f = 0; f < s.num_frames; ++f) {
    s.frames_other_faces += other_faces[f];
    if (!found[f]) continue;
    ++s.frames_with_face;
    // The filters restart after a frame without the face (a new shot or a
    // re-found face) so no motion is smoothed across it.
    const bool restart = f == 0 || !found[f - 1];
    for (int i = 0; i < kNumLandmarks; ++i) {
      Vec2 p = landmarks[f].row(i).transpose();
      if (options.smoothing) {
        for (int c = 0; c < 2; ++c) {
          if (restart) filters[2 * i + c].Reset();
          p[c] = filters[2 * i + c].Filter(p[c], dt);
        }
      }
      out.SetPosition(f, MarkerId(i), Vec3(p.x(), p.y(), 0));
      out.residuals(f, i) = 0;
    }
  }
  s.frames_without_face = s.num_frames - s.frames_with_face;
  out.metadata["units"] = "px";
  out.metadata["video"] = video.string();
  out.metadata["landmarks"] = "dlib 68 (Multi-PIE order)";
  s.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  if (s.frames_without_face > 0) {
    LogWarning("video '", video.string(), "': no followed face in ",
               s.frames_without_face, " of ", s.num_frames, " frames");
  }
  if (summary) *summary = s;
  return out;
}

#endif  // EXCLONE_HAVE_DLIB

}  // namespace exclone
