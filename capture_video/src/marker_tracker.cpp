#include "marker_tracker.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "assignment.h"
#include <opencv2/video/tracking.hpp>

namespace exclone {

bool MarkerTrackerOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!detector.Check(why)) return false;
  if (flow_window_px < 5 || flow_window_px % 2 == 0) {
    return fail("flow_window_px must be odd and >= 5");
  }
  if (flow_pyramid_levels < 0 || flow_pyramid_levels > 8) {
    return fail("flow_pyramid_levels must be in 0..8");
  }
  if (!(gate_px > 0) || !(max_gate_px >= gate_px) ||
      !(gate_growth_px_per_frame >= 0) || !(label_gate_px > 0)) {
    return fail("gates must be positive, with max_gate_px >= gate_px");
  }
  if (neighbours < 1) return fail("neighbours must be >= 1");
  if (!(max_flow_forward_backward_px > 0)) {
    return fail("max_flow_forward_backward_px must be > 0");
  }
  if (!(reacquire_ambiguity_ratio >= 1)) {
    return fail("reacquire_ambiguity_ratio must be >= 1");
  }
  if (min_track_frames < 1) return fail("min_track_frames must be >= 1");
  if (max_frames < 0) return fail("max_frames must be >= 0");
  return true;
}

namespace video {
namespace {

MarkerTrackerOptions Checked(const MarkerTrackerOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("marker tracker: " + why);
  return options;
}

}  // namespace

MarkerTracker::MarkerTracker(const MarkerTrackerOptions& options,
                             const InitialLabels* labels)
    : options_(Checked(options)), detector_(options_.detector) {
  if (labels) {
    if (labels->labels.size() != labels->pixels.size()) {
      throw InvalidInputError("marker tracker: labels and pixels differ");
    }
    labelled_ = true;
    for (std::size_t i = 0; i < labels->labels.size(); ++i) {
      // A label starts "lost since before frame 0" at its given position, so
      // frame 0 matches it with the label gate like any re-acquisition.
      StartTrack(labels->labels[i], true, labels->pixels[i], -1);
    }
  }
}

void MarkerTracker::StartTrack(const std::string& label,
                               bool labelled,
                               const Vec2& at,
                               int last_frame) {
  Track t;
  t.label = label;
  t.labelled = labelled;
  t.last = at;
  t.reckoned = at;
  t.last_frame = last_frame;
  tracks_.push_back(t);
}

// Predicts where every track should be in the current frame: optical flow
// for tracks seen in the previous frame (the dot's own texture carries it),
// constant-velocity extrapolation from the last match otherwise, with the
// gate widening while a track stays lost.
void MarkerTracker::PredictWithFlow(std::vector<Vec2>* predicted,
                                    std::vector<Vec2>* flowed,
                                    std::vector<double>* gate) {
  const int n = static_cast<int>(tracks_.size());
  predicted->resize(n);
  gate->resize(n);
  std::vector<cv::Point2f> from, to;
  std::vector<int> which;
  for (int i = 0; i < n; ++i) {
    const Track& t = tracks_[i];
    const int since = frame_ - t.last_frame;  // ≥ 1
    if (t.last_frame < 0) {
      (*predicted)[i] = t.reckoned;
      (*gate)[i] =
          options_.label_gate_px + options_.gate_growth_px_per_frame * frame_;
    } else if (since == 1) {
      (*predicted)[i] = t.last + t.velocity;
      (*gate)[i] = options_.gate_px;
    } else {
      // Lost for a while: the neighbours' motion, not the marker's own
      // velocity from before it vanished (an occluded dot keeps moving
      // with the face, and a dark feature near where it vanished does not).
      (*predicted)[i] = t.reckoned;
      (*gate)[i] =
          options_.gate_px + options_.gate_growth_px_per_frame * (since - 1);
    }
    (*gate)[i] = std::min(
        (*gate)[i], std::max(options_.max_gate_px, options_.label_gate_px));
    if (t.last_frame == frame_ - 1 && t.last_frame >= 0 &&
        !previous_pyramid_.empty()) {
      from.emplace_back(float(t.last.x()), float(t.last.y()));
      to.emplace_back(float((*predicted)[i].x()), float((*predicted)[i].y()));
      which.push_back(i);
    }
  }
  *flowed = *predicted;
  if (from.empty()) return;
  std::vector<unsigned char> status;
  std::vector<float> error;
  const cv::Size window(options_.flow_window_px, options_.flow_window_px);
  cv::calcOpticalFlowPyrLK(
      previous_pyramid_, pyramid_, from, to, status, error, window,
      options_.flow_pyramid_levels,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20,
                       0.03),
      cv::OPTFLOW_USE_INITIAL_FLOW);
  // Forward–backward check: flow that does not return to its start locked
  // onto something else (an occluding edge, a neighbouring dot).
  std::vector<cv::Point2f> back = from;
  std::vector<unsigned char> back_status;
  cv::calcOpticalFlowPyrLK(
      pyramid_, previous_pyramid_, to, back, back_status, error, window,
      options_.flow_pyramid_levels,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20,
                       0.03),
      cv::OPTFLOW_USE_INITIAL_FLOW);
  const double max_fb = options_.max_flow_forward_backward_px;
  for (std::size_t k = 0; k < which.size(); ++k) {
    if (!status[k] || !back_status[k]) continue;
    const Vec2 p(to[k].x, to[k].y);
    const Vec2 returned(back[k].x, back[k].y);
    const Vec2 start(from[k].x, from[k].y);
    if (p.allFinite() && p.x() >= 0 && p.y() >= 0 && p.x() < width_ &&
        p.y() < height_ &&
        (returned - start).squaredNorm() <= max_fb * max_fb) {
      (*flowed)[which[k]] = p;
    }
  }
}

void MarkerTracker::Assign(const std::vector<int>& rows,
                           const std::vector<Blob>& blobs,
                           const std::vector<Vec2>& predicted,
                           const std::vector<Vec2>& flowed,
                           const std::vector<double>& gate,
                           bool reacquire,
                           std::vector<char>* used,
                           std::vector<int>* match) const {
  std::vector<int> cols;
  for (int j = 0; j < static_cast<int>(blobs.size()); ++j) {
    if (!(*used)[j]) cols.push_back(j);
  }
  if (rows.empty() || cols.empty()) return;
  const double refused = 2.0;  // > 1: outside every gate
  Eigen::MatrixXd cost(rows.size(), cols.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const int i = rows[r];
    double nearest = std::numeric_limits<double>::infinity(), second = nearest;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const Vec2& at = blobs[cols[c]].center;
      // Either prediction may be right: flow fails on blurred or
      // textureless dots, and is dragged away by an occluder's edge moving
      // past the dot, where constant velocity still holds.
      const double dist =
          std::min((at - predicted[i]).norm(), (at - flowed[i]).norm());
      cost(r, c) = dist / gate[i];
      if (dist < nearest) {
        second = nearest;
        nearest = dist;
      } else if (dist < second) {
        second = dist;
      }
    }
    // Re-acquiring after a gap: two free dots near the prediction and no
    // clear favourite means the prediction cannot tell them apart; a gap is
    // better than a track that follows the wrong dot from here on.
    if (reacquire && second <= gate[i] &&
        second < options_.reacquire_ambiguity_ratio * nearest) {
      cost.row(r).setConstant(refused);
    }
  }
  const std::vector<int> m = AssignGated(cost);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (m[r] < 0) continue;
    (*match)[rows[r]] = cols[m[r]];
    (*used)[cols[m[r]]] = 1;
  }
}

void MarkerTracker::ReckonLostTracks(
    const std::vector<std::pair<int, Vec2>>& moved) {
  if (moved.empty()) return;
  const int k_max = std::min<int>(options_.neighbours, int(moved.size()));
  std::vector<std::pair<double, int>> by_distance(moved.size());
  std::vector<double> dx(k_max), dy(k_max);
  for (Track& t : tracks_) {
    if (t.last_frame == frame_) continue;
    for (std::size_t k = 0; k < moved.size(); ++k) {
      by_distance[k] = {
          (tracks_[moved[k].first].last - t.reckoned).squaredNorm(), int(k)};
    }
    std::partial_sort(by_distance.begin(), by_distance.begin() + k_max,
                      by_distance.end());
    for (int k = 0; k < k_max; ++k) {
      dx[k] = moved[by_distance[k].second].second.x();
      dy[k] = moved[by_distance[k].second].second.y();
    }
    // Median per axis: one neighbour on a wrong dot does not drag it.
    std::nth_element(dx.begin(), dx.begin() + k_max / 2, dx.end());
    std::nth_element(dy.begin(), dy.begin() + k_max / 2, dy.end());
    t.reckoned += Vec2(dx[k_max / 2], dy[k_max / 2]);
  }
}

void MarkerTracker::Process(const cv::Mat& frame) {
  if (frame.empty()) throw InvalidInputError("marker tracker: empty frame");
  if (frame_ == 0) {
    width_ = frame.cols;
    height_ = frame.rows;
  } else if (frame.cols != width_ || frame.rows != height_) {
    throw InvalidInputError("marker tracker: frame " + std::to_string(frame_) +
                            " is " + std::to_string(frame.cols) + "x" +
                            std::to_string(frame.rows) + ", frame 0 was " +
                            std::to_string(width_) + "x" +
                            std::to_string(height_));
  }
  const std::vector<Blob> blobs = detector_.Detect(frame, &gray_);
  detections_ += static_cast<std::int64_t>(blobs.size());
  if (blobs.empty()) ++frames_without_detections_;
  const cv::Size window(options_.flow_window_px, options_.flow_window_px);
  std::swap(previous_pyramid_, pyramid_);
  cv::buildOpticalFlowPyramid(gray_, pyramid_, window,
                              options_.flow_pyramid_levels, true);

  std::vector<Vec2> predicted, flowed;
  std::vector<double> gate;
  PredictWithFlow(&predicted, &flowed, &gate);
  const int n = static_cast<int>(tracks_.size());
  const int d = static_cast<int>(blobs.size());
  // Tracks seen in the previous frame have the best predictions (flow), so
  // they choose first; lost tracks and unmatched labels get what is left.
  std::vector<int> continuing, lost;
  for (int i = 0; i < n; ++i) {
    const int last = tracks_[i].last_frame;
    (last >= 0 && last == frame_ - 1 ? continuing : lost).push_back(i);
  }
  std::vector<char> used(d, 0);
  std::vector<int> match(n, -1);
  Assign(continuing, blobs, predicted, flowed, gate, false, &used, &match);
  Assign(lost, blobs, predicted, flowed, gate, true, &used, &match);
  std::vector<Sample> samples;
  std::vector<std::pair<int, Vec2>> moved;
  for (int i = 0; i < n; ++i) {
    if (match[i] < 0) continue;
    Track& t = tracks_[i];
    const Blob& b = blobs[match[i]];
    if (t.last_frame == frame_ - 1 && t.last_frame >= 0) {
      moved.emplace_back(i, b.center - t.last);
      // Smoothed so one noisy centroid does not throw the next prediction.
      t.velocity = 0.5 * t.velocity + 0.5 * (b.center - t.last);
    } else {
      if (t.last_frame >= 0) ++t.gaps_ended;
      t.velocity.setZero();
    }
    t.last = b.center;
    t.reckoned = b.center;
    t.last_frame = frame_;
    ++t.valid_frames;
    samples.push_back({i, b.center, float(b.area_px)});
  }
  ReckonLostTracks(moved);
  if (frame_ == 0 && labelled_) {
    for (const Track& t : tracks_) labels_not_found_ += t.last_frame != 0;
  }
  if (!labelled_ && options_.start_new_tracks) {
    for (int j = 0; j < d; ++j) {
      if (used[j]) continue;
      char name[16];
      std::snprintf(name, sizeof(name), "t%03d", int(tracks_.size()));
      StartTrack(name, false, blobs[j].center, frame_);
      tracks_.back().valid_frames = 1;
      samples.push_back(
          {int(tracks_.size()) - 1, blobs[j].center, float(blobs[j].area_px)});
    }
  }
  samples_.push_back(std::move(samples));
  ++frame_;
}

MarkerSequence MarkerTracker::Result(double frame_rate,
                                     TrackingSummary* summary) const {
  std::vector<int> keep(tracks_.size(), -1);
  MarkerSequence out;
  int dropped = 0, reacquired = 0;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    if (!t.labelled && t.valid_frames < options_.min_track_frames) {
      ++dropped;
      continue;
    }
    keep[i] = out.num_markers();
    out.labels.push_back(t.label);
    reacquired += t.gaps_ended;
  }
  out.descriptions.assign(out.labels.size(), "2D track (px)");
  out.frame_rate = frame_rate;
  out.first_frame = 0;
  out.Allocate(frame_);
  std::int64_t matched = 0;
  for (int f = 0; f < frame_; ++f) {
    for (const Sample& s : samples_[f]) {
      const int m = keep[s.track];
      if (m < 0) continue;
      out.SetPosition(f, MarkerId(m), Vec3(s.position.x(), s.position.y(), 0));
      out.residuals(f, m) = s.area;
      ++matched;
    }
  }
  out.metadata["units"] = "px";
  out.metadata["image_size"] =
      std::to_string(width_) + "x" + std::to_string(height_);
  if (summary) {
    summary->num_frames = frame_;
    summary->num_tracks = out.num_markers();
    summary->image_width = width_;
    summary->image_height = height_;
    summary->frame_rate = frame_rate;
    summary->detections = detections_;
    summary->matched = matched;
    summary->gaps = std::int64_t(frame_) * out.num_markers() - matched;
    summary->frames_without_detections = frames_without_detections_;
    summary->labels_not_found = labels_not_found_;
    summary->reacquired = reacquired;
    summary->tracks_dropped = dropped;
  }
  return out;
}

}  // namespace video
}  // namespace exclone
