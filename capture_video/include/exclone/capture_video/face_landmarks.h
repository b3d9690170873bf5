// Markerless capture: 68 facial landmarks per video frame with dlib's
// shape predictor (Kazemi & Sullivan 2014, trained on iBUG 300-W), a face
// detector (dlib's HOG frontal detector or an OpenCV Haar cascade), one face
// followed through shot cuts by position and identity (face shape and
// skin colour over each shot), and
// One-Euro temporal smoothing (Casiez et al., CHI 2012).
//
// Output: a MarkerSequence of 2D landmarks labelled lm00..lm67 in the
// Multi-PIE 68-point order dlib uses (0–16 jaw, 17–26 brows, 27–35 nose,
// 36–47 eyes, 48–67 mouth), which is the order of ICT-FaceKit's
// `landmarks_multipie68` vertices, so landmark i drives that vertex list's
// entry i. Positions are pixels (x right, y down, top-left pixel centre at
// (0, 0)), z = 0. Frames in which the followed face is not found are
// invalid (NaN). Residuals are 0; camera_masks are 0.
//
// Optional at build time: without dlib, MarkerlessAvailable() is false and
// TrackFaceLandmarksInVideo throws InvalidInputError saying how to enable it.
#pragma once

#include "exclone/core/markers.h"
#include "exclone/core/progress.h"

#include <filesystem>
#include <string>
#include <vector>

namespace exclone {

enum class FaceDetectorKind {
  kDlibHog,     ///< dlib::get_frontal_face_detector (default)
  kOpenCvHaar,  ///< cv::CascadeClassifier with `haar_cascade`
};

struct FaceTrackerOptions {
  FaceDetectorKind detector = FaceDetectorKind::kDlibHog;
  /// dlib's 68-point model (Debian: libdlib-data).
  std::filesystem::path shape_predictor =
      "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
  /// Used with kOpenCvHaar (Debian: opencv-data).
  std::filesystem::path haar_cascade =
      "/usr/share/opencv4/haarcascades/haarcascade_frontalface_alt2.xml";
  /// Frames are resized so their longer side is at most this for the
  /// detector only (px; 0: full size). Landmarks use the full frame.
  int detection_max_side_px = 960;
  /// dlib HOG: pyramid up-samplings (each doubles the cost, finds faces
  /// half as large; the detector's smallest face is ~80 px).
  int detector_upsample = 0;
  /// Run the detector every N frames while the face is followed; between
  /// detections the box is carried from the previous landmarks (1: every
  /// frame). After a cut or a lost face the detector always runs.
  int redetect_interval = 1;
  /// Identity of a face (one tracklet: the face through consecutive frames
  /// of one shot) against the followed one (the largest face of the first
  /// frame with a face), over the tracklet's mean shape and median colour:
  /// sqrt((shape / identity_shape_scale)² + (colour /
  /// identity_colour_scale_lab)²), where shape is the RMS landmark distance
  /// after similarity alignment in interocular distances and colour the
  /// CIE Lab (OpenCV 8-bit) distance of the skin inside the landmarks.
  /// Tracklets above max_identity_distance are another person.
  double identity_shape_scale = 0.28;
  double identity_colour_scale_lab = 8.4;
  double max_identity_distance = 0.8;
  /// A face missed by the detector for up to this many frames continues
  /// its tracklet when found again at an overlapping box (same shot).
  int max_gap_frames = 5;
  /// A shot cut between consecutive frames: whole-frame grey-histogram
  /// Bhattacharyya distance above cut_threshold, or mean absolute grey
  /// difference above cut_mean_difference (grey levels 0..255).
  double cut_threshold = 0.35;
  double cut_mean_difference = 30;
  /// One-Euro filter: cutoff at rest (Hz), speed coefficient (1/px), cutoff
  /// of the derivative (Hz). smoothing = false returns raw landmarks.
  bool smoothing = true;
  double min_cutoff_hz = 1.0;
  double beta = 0.05;
  double derivative_cutoff_hz = 1.0;
  int max_frames = 0;  ///< stop after this many frames (0: all)
  bool Check(std::string* why = nullptr) const;
};

struct FaceTrackingSummary {
  int num_frames = 0;
  int frames_with_face = 0;     ///< the followed face was found
  int frames_without_face = 0;  ///< no face or only other faces
  int frames_other_faces = 0;   ///< faces found, none was the followed one
  int cuts = 0;                 ///< shot cuts detected
  int detector_runs = 0;
  int max_faces_in_frame = 0;
  double frame_rate = 0;  ///< Hz, from the video
  int image_width = 0, image_height = 0;
  double seconds = 0;  ///< wall time
  /// Every face tracklet: its first and last frame and its identity
  /// distance to the followed face (FaceTrackerOptions; ≤ max: followed).
  struct Tracklet {
    int first_frame = 0, last_frame = 0;
    double identity_distance = 0;
    bool followed = false;  ///< the reference or within the distance
  };
  std::vector<Tracklet> tracklets;
};

/// True when exclone was built with dlib.
bool MarkerlessAvailable();

/// "lm00" .. "lm67".
std::vector<std::string> FaceLandmarkLabels();

/// Tracks one face's 68 landmarks through a video.
/// \throws InvalidInputError without dlib (the message says how to enable
///         it) or on bad options; IoError if the video or a model file
///         cannot be read or the video has no frames.
MarkerSequence TrackFaceLandmarksInVideo(
    const std::filesystem::path& video,
    const FaceTrackerOptions& options = {},
    const ProgressCallback& progress = {},
    FaceTrackingSummary* summary = nullptr);

}  // namespace exclone
