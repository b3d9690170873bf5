#include "exclone/capture_video/track_session.h"

#include <cstdio>
#include <sstream>

#include "exclone/core/errors.h"
#include "exclone/core/log.h"

namespace exclone {

bool TrackSessionOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (videos.empty()) return fail("no video given");
  if (!labels.empty() && !marker_map.empty()) {
    return fail("give either a labels file or a marker map, not both");
  }
  if (markerless) {
    if (videos.size() != 1) return fail("markerless tracking takes one video");
    if (!labels.empty() || !marker_map.empty()) {
      return fail("labels and marker maps are for marker tracking");
    }
    return face.Check(why);
  }
  if (calibration.empty()) return fail("marker tracking needs a calibration");
  if (!marker_map.empty() && calibration.empty()) {
    return fail("a marker map needs the calibration to project it");
  }
  return tracker.Check(why) && triangulation.Check(why);
}

TrackSessionResult RunTrackSession(const TrackSessionOptions& options,
                                   const ProgressCallback& progress) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("track: " + why);
  TrackSessionResult result;
  CameraRig rig;
  if (!options.calibration.empty()) {
    rig = ReadCameraRig(options.calibration);
    if (rig.num_cameras() != static_cast<int>(options.videos.size())) {
      throw InvalidInputError(
          "track: calibration '" + options.calibration.string() + "' has " +
          std::to_string(rig.num_cameras()) + " cameras but " +
          std::to_string(options.videos.size()) + " videos were given");
    }
  }
  if (options.markerless) {
    result.tracks_2d.push_back(TrackFaceLandmarksInVideo(
        options.videos[0], options.face, progress, &result.face));
    if (rig.num_cameras() == 1 &&
        (result.face.image_width != rig.cameras[0].image_width ||
         result.face.image_height != rig.cameras[0].image_height)) {
      throw InvalidInputError(
          "track: video '" + options.videos[0].string() + "' is " +
          std::to_string(result.face.image_width) + "x" +
          std::to_string(result.face.image_height) +
          " but the calibration is " +
          std::to_string(rig.cameras[0].image_width) + "x" +
          std::to_string(rig.cameras[0].image_height));
    }
    result.recording = result.tracks_2d[0];
    return result;
  }
  MarkerMap map;
  if (!options.marker_map.empty()) map = ReadMarkerMap(options.marker_map);
  for (std::size_t v = 0; v < options.videos.size(); ++v) {
    const Camera& camera = rig.cameras[v];
    InitialLabels labels;
    const InitialLabels* labels_ptr = nullptr;
    if (!options.labels.empty()) {
      labels = ReadLabelsFile(options.labels, static_cast<int>(v));
      labels_ptr = &labels;
    } else if (!options.marker_map.empty()) {
      labels = ProjectMarkerMap(map, camera);
      if (labels.labels.empty()) {
        throw InvalidInputError("track: no marker of '" +
                                options.marker_map.string() +
                                "' projects into camera " + camera.name);
      }
      labels_ptr = &labels;
    }
    TrackingSummary summary;
    result.tracks_2d.push_back(TrackMarkersInVideo(
        options.videos[v], options.tracker, labels_ptr, &camera, progress,
        &summary));
    result.tracking.push_back(summary);
  }
  if (rig.num_cameras() >= 2) {
    int frames = result.tracks_2d[0].num_frames();
    for (const MarkerSequence& t : result.tracks_2d) {
      if (t.num_frames() != frames) {
        LogWarning("track: the videos have different frame counts; using "
                   "the shortest");
        break;
      }
    }
    result.recording = TriangulateTracks(rig, result.tracks_2d,
                                         options.triangulation,
                                         &result.triangulation);
    result.is_3d = true;
  } else {
    result.recording = result.tracks_2d[0];
  }
  return result;
}

std::string TrackSessionResult::BriefReport() const {
  std::ostringstream os;
  char line[256];
  for (std::size_t v = 0; v < tracking.size(); ++v) {
    const TrackingSummary& s = tracking[v];
    std::snprintf(line, sizeof(line),
                  "video %zu: %d frames %dx%d, %d tracks, %lld samples, %lld "
                  "gaps, %d re-acquired, %d frames without markers, %d labels "
                  "not found, %.1f frames/s\n",
                  v, s.num_frames, s.image_width, s.image_height, s.num_tracks,
                  static_cast<long long>(s.matched),
                  static_cast<long long>(s.gaps), s.reacquired,
                  s.frames_without_detections, s.labels_not_found,
                  s.seconds > 0 ? s.num_frames / s.seconds : 0.0);
    os << line;
  }
  if (is_3d) {
    const TriangulationSummary& t = triangulation;
    std::snprintf(line, sizeof(line),
                  "triangulated %lld samples (%d markers), %lld seen by too "
                  "few cameras, %lld rejected, %lld outlier views dropped, "
                  "RMS reprojection %.3f px\n",
                  static_cast<long long>(t.triangulated), t.num_markers,
                  static_cast<long long>(t.too_few_views),
                  static_cast<long long>(t.rejected),
                  static_cast<long long>(t.outlier_views), t.rms_error_px);
    os << line;
  }
  if (face.num_frames > 0) {
    std::snprintf(line, sizeof(line),
                  "landmarks: %d frames %dx%d, face in %d, without %d (other "
                  "faces only %d), %d cuts, %.1f frames/s\n",
                  face.num_frames, face.image_width, face.image_height,
                  face.frames_with_face, face.frames_without_face,
                  face.frames_other_faces, face.cuts,
                  face.seconds > 0 ? face.num_frames / face.seconds : 0.0);
    os << line;
    os << "face tracklets (frames: identity distance, * followed):";
    for (const FaceTrackingSummary::Tracklet& t : face.tracklets) {
      std::snprintf(line, sizeof(line), " %d-%d: %.2f%s", t.first_frame,
                    t.last_frame, t.identity_distance,
                    t.followed ? "*" : "");
      os << line;
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace exclone
