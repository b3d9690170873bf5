#include "exclone/capture_video/face_landmarks.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#include "exclone/core/errors.h"
#include "exclone/core/log.h"
#include "one_euro.h"
#include "video_source.h"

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
  if (!(max_appearance_distance >= 0 && max_appearance_distance <= 1)) {
    return fail("max_appearance_distance must be in 0..1");
  }
  if (!(cut_threshold > 0 && cut_threshold <= 1)) {
    return fail("cut_threshold must be in (0, 1]");
  }
  if (!(min_cutoff_hz > 0) || !(beta >= 0) || !(derivative_cutoff_hz > 0)) {
    return fail("One-Euro parameters must be positive");
  }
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

cv::Mat HueSaturationHistogram(const cv::Mat& bgr, const cv::Rect& box) {
  const cv::Rect inside = box & cv::Rect(0, 0, bgr.cols, bgr.rows);
  cv::Mat hsv, hist;
  if (inside.area() <= 0) return hist;
  cv::cvtColor(bgr(inside), hsv, cv::COLOR_BGR2HSV);
  const int channels[] = {0, 1};
  const int bins[] = {18, 16};
  const float hue[] = {0, 180}, sat[] = {0, 256};
  const float* ranges[] = {hue, sat};
  cv::calcHist(&hsv, 1, channels, cv::Mat(), hist, 2, bins, ranges);
  cv::normalize(hist, hist, 1, 0, cv::NORM_L1);
  return hist;
}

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
  return cv::Rect(int(r.left()), int(r.top()), int(r.width()),
                  int(r.height()));
}

// Follows one face: detection, identity, landmarks, smoothing.
class FaceFollower {
 public:
  explicit FaceFollower(const FaceTrackerOptions& options)
      : options_(options) {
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
    for (int i = 0; i < 2 * kNumLandmarks; ++i) {
      filters_.emplace_back(options.min_cutoff_hz, options.beta,
                            options.derivative_cutoff_hz);
    }
  }

  /// Landmarks of the followed face in this frame (false: not found).
  bool Process(const cv::Mat& bgr, double dt, Eigen::Matrix<double, 68, 2>* out,
               FaceTrackingSummary* s) {
    cv::cvtColor(bgr, gray_, cv::COLOR_BGR2GRAY);
    const cv::Mat hist = GreyHistogram(gray_);
    const bool cut = !previous_hist_.empty() &&
                     cv::compareHist(hist, previous_hist_,
                                     cv::HISTCMP_BHATTACHARYYA) >
                         options_.cut_threshold;
    previous_hist_ = hist;
    if (cut) ++s->cuts;
    const bool carry = have_previous_ && !cut &&
                       frames_since_detection_ + 1 < options_.redetect_interval;
    cv::Rect box;
    bool found = false;
    if (carry) {
      box = CarriedBox();
      found = true;
      ++frames_since_detection_;
    } else {
      found = Detect(bgr, cut, &box, s);
      frames_since_detection_ = 0;
    }
    if (!found) {
      have_previous_ = false;
      return false;
    }
    dlib::cv_image<dlib::bgr_pixel> image(bgr);
    const dlib::full_object_detection shape = predictor_(
        image, dlib::rectangle(box.x, box.y, box.x + box.width - 1,
                               box.y + box.height - 1));
    Eigen::Matrix<double, 68, 2> raw;
    for (int i = 0; i < kNumLandmarks; ++i) {
      raw(i, 0) = double(shape.part(i).x());
      raw(i, 1) = double(shape.part(i).y());
    }
    if (!carry) {
      // Remember how the detector's box sits on the landmarks' box, so boxes
      // carried between detections look like the detector's to the model.
      const cv::Rect lm = LandmarkBox(raw);
      box_from_landmarks_ = {double(box.x - lm.x) / lm.width,
                             double(box.y - lm.y) / lm.height,
                             double(box.width) / lm.width,
                             double(box.height) / lm.height};
    }
    raw_ = raw;
    box_ = box;
    const bool restart = !have_previous_ || cut;
    have_previous_ = true;
    for (int i = 0; i < 2 * kNumLandmarks; ++i) {
      if (restart) filters_[i].Reset();
      const double v = raw(i / 2, i % 2);
      (*out)(i / 2, i % 2) =
          options_.smoothing ? filters_[i].Filter(v, dt) : v;
    }
    return true;
  }

 private:
  static cv::Rect LandmarkBox(const Eigen::Matrix<double, 68, 2>& p) {
    const Eigen::Vector2d lo = p.colwise().minCoeff(), hi = p.colwise().maxCoeff();
    return cv::Rect(int(lo.x()), int(lo.y()), std::max(1, int(hi.x() - lo.x())),
                    std::max(1, int(hi.y() - lo.y())));
  }
  cv::Rect CarriedBox() const {
    const cv::Rect lm = LandmarkBox(raw_);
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

  // Picks the followed face among this frame's detections: the one that
  // overlaps the previous box when the shot continues, otherwise the one
  // whose colours are closest to the followed face (first frame: largest).
  bool Detect(const cv::Mat& bgr, bool cut, cv::Rect* box,
              FaceTrackingSummary* s) {
    const std::vector<cv::Rect> faces = DetectFaces(bgr);
    ++s->detector_runs;
    s->max_faces_in_frame = std::max(s->max_faces_in_frame, int(faces.size()));
    if (faces.empty()) return false;
    int best = -1;
    if (appearance_.empty()) {
      best = int(std::max_element(faces.begin(), faces.end(),
                                  [](const cv::Rect& a, const cv::Rect& b) {
                                    return a.area() < b.area();
                                  }) -
                 faces.begin());
    } else {
      double best_score = 1e9;
      for (std::size_t i = 0; i < faces.size(); ++i) {
        const double distance = cv::compareHist(
            HueSaturationHistogram(bgr, faces[i]), appearance_,
            cv::HISTCMP_BHATTACHARYYA);
        const double overlap =
            have_previous_ && !cut ? Iou(faces[i], box_) : 0.0;
        if (distance > options_.max_appearance_distance && overlap < 0.3) {
          continue;
        }
        const double score = distance - overlap;
        if (score < best_score) {
          best_score = score;
          best = int(i);
        }
      }
      if (best < 0) {
        ++s->frames_other_faces;
        return false;
      }
    }
    *box = faces[best];
    const cv::Mat hist = HueSaturationHistogram(bgr, *box);
    if (appearance_.empty()) {
      appearance_ = hist;
    } else if (!hist.empty()) {
      // Slow update: lighting drifts, identity does not.
      appearance_ = 0.9 * appearance_ + 0.1 * hist;
    }
    return true;
  }

  FaceTrackerOptions options_;
  dlib::shape_predictor predictor_;
  dlib::frontal_face_detector hog_;
  cv::CascadeClassifier haar_;
  std::vector<video::OneEuroFilter> filters_;
  cv::Mat gray_, previous_hist_, appearance_;
  bool have_previous_ = false;
  int frames_since_detection_ = 0;
  cv::Rect box_;
  Eigen::Matrix<double, 68, 2> raw_;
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
  std::vector<Eigen::Matrix<double, 68, 2>> landmarks;
  std::vector<char> found;
  std::size_t total = info.frame_count;
  if (options.max_frames > 0 &&
      (total == 0 || total > std::size_t(options.max_frames))) {
    total = options.max_frames;
  }
  cv::Mat frame;
  while (options.max_frames == 0 || s.num_frames < options.max_frames) {
    if (!cap.read(frame) || frame.empty()) break;
    if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
    Eigen::Matrix<double, 68, 2> p;
    const bool ok = follower.Process(frame, 1.0 / fps, &p, &s);
    landmarks.push_back(p);
    found.push_back(ok);
    ++s.num_frames;
    (ok ? s.frames_with_face : s.frames_without_face)++;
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
  for (int f = 0; f < s.num_frames; ++f) {
    if (!found[f]) continue;
    for (int i = 0; i < kNumLandmarks; ++i) {
      out.SetPosition(f, MarkerId(i),
                      Vec3(landmarks[f](i, 0), landmarks[f](i, 1), 0));
      out.residuals(f, i) = 0;
    }
  }
  out.metadata["units"] = "px";
  out.metadata["video"] = video.string();
  out.metadata["landmarks"] = "dlib 68 (Multi-PIE order)";
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                            start).count();
  if (s.frames_without_face > 0) {
    LogWarning("video '", video.string(), "': no followed face in ",
               s.frames_without_face, " of ", s.num_frames, " frames");
  }
  if (summary) *summary = s;
  return out;
}

#endif  // EXCLONE_HAVE_DLIB

}  // namespace exclone
