#include "exclone/capture_video/marker_tracking.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/log.h"
#include "marker_tracker.h"
#include "video_source.h"

namespace exclone {
namespace {

// ordered_json keeps the file's label order (markers are listed as written).
using json = nlohmann::ordered_json;

json ParseJsonFile(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(std::string(what) + " '" + path.string() + "': no such file");
  }
  const std::string text = ReadFileToString(path);
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw IoError(std::string(what) + " '" + path.string() +
                  "': invalid JSON at byte " + std::to_string(e.byte) + " (" +
                  e.what() + ")");
  }
}

// Reads {"label": [numbers...]} with exactly `n` finite numbers per entry.
void ReadPointObject(const json& object, std::size_t n,
                     const std::string& where,
                     std::vector<std::string>* labels,
                     std::vector<Eigen::VectorXd>* points) {
  if (!object.is_object()) throw IoError(where + ": expected a JSON object");
  for (auto it = object.begin(); it != object.end(); ++it) {
    const json& v = it.value();
    if (!v.is_array() || v.size() != n) {
      throw IoError(where + ": '" + it.key() + "' must be an array of " +
                    std::to_string(n) + " numbers");
    }
    Eigen::VectorXd p(n);
    for (std::size_t k = 0; k < n; ++k) {
      if (!v[k].is_number() || !std::isfinite(v[k].get<double>())) {
        throw IoError(where + ": '" + it.key() + "' has a non-numeric value");
      }
      p[k] = v[k].get<double>();
    }
    labels->push_back(it.key());
    points->push_back(p);
  }
  if (labels->empty()) throw IoError(where + ": no labels");
}

}  // namespace

InitialLabels ReadLabelsFile(const std::filesystem::path& path,
                             int camera_index) {
  const json j = ParseJsonFile(path, "labels file");
  const std::string where = "labels file '" + path.string() + "'";
  json entry = j;
  if (j.is_object() && j.contains("cameras")) {
    const json& cams = j["cameras"];
    if (!cams.is_array()) throw IoError(where + ": 'cameras' must be an array");
    if (camera_index < 0 || camera_index >= int(cams.size())) {
      throw IoError(where + ": has " + std::to_string(cams.size()) +
                    " cameras, video " + std::to_string(camera_index) +
                    " has no labels");
    }
    entry = cams[camera_index];
  } else if (camera_index != 0) {
    throw IoError(where + ": labels one video, but video " +
                  std::to_string(camera_index) +
                  " needs labels too (use {\"cameras\": [...]})");
  }
  if (entry.is_object() && entry.contains("frame")) {
    if (!entry["frame"].is_number_integer() || entry["frame"].get<int>() != 0) {
      throw IoError(where + ": only \"frame\": 0 is supported");
    }
  }
  const json& object =
      entry.is_object() && entry.contains("labels") ? entry["labels"] : entry;
  std::vector<std::string> labels;
  std::vector<Eigen::VectorXd> points;
  ReadPointObject(object, 2, where, &labels, &points);
  InitialLabels out;
  out.labels = labels;
  for (const auto& p : points) out.pixels.emplace_back(p[0], p[1]);
  return out;
}

MarkerMap ReadMarkerMap(const std::filesystem::path& path) {
  const json j = ParseJsonFile(path, "marker map");
  const std::string where = "marker map '" + path.string() + "'";
  const json& object =
      j.is_object() && j.contains("markers") ? j["markers"] : j;
  std::vector<std::string> labels;
  std::vector<Eigen::VectorXd> points;
  ReadPointObject(object, 3, where, &labels, &points);
  MarkerMap map;
  map.labels = labels;
  for (const auto& p : points) map.positions_in_world.emplace_back(p[0], p[1], p[2]);
  return map;
}

InitialLabels ProjectMarkerMap(const MarkerMap& map, const Camera& camera) {
  InitialLabels out;
  for (std::size_t i = 0; i < map.labels.size(); ++i) {
    bool in_front = false;
    const Vec2 p = ProjectPoint(camera, map.positions_in_world[i], &in_front);
    if (!in_front || !p.allFinite() || p.x() < 0 || p.y() < 0 ||
        p.x() > camera.image_width - 1 || p.y() > camera.image_height - 1) {
      continue;
    }
    out.labels.push_back(map.labels[i]);
    out.pixels.push_back(p);
  }
  return out;
}

MarkerSequence TrackMarkersInVideo(const std::filesystem::path& video,
                                   const MarkerTrackerOptions& options,
                                   const InitialLabels* labels,
                                   const Camera* expected_camera,
                                   const ProgressCallback& progress,
                                   TrackingSummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  video::MarkerTracker tracker(options, labels);
  cv::VideoCapture cap;
  const video::VideoInfo info = video::OpenVideo(video, &cap);
  if (expected_camera && (info.width != expected_camera->image_width ||
                          info.height != expected_camera->image_height)) {
    throw InvalidInputError(
        "video '" + video.string() + "' is " + std::to_string(info.width) +
        "x" + std::to_string(info.height) + " but its calibration (" +
        expected_camera->name + ") is " +
        std::to_string(expected_camera->image_width) + "x" +
        std::to_string(expected_camera->image_height));
  }
  std::size_t total = info.frame_count;
  if (options.max_frames > 0 && (total == 0 || total > std::size_t(options.max_frames))) {
    total = options.max_frames;
  }
  cv::Mat frame;
  while (options.max_frames == 0 || tracker.frames_done() < options.max_frames) {
    if (!cap.read(frame) || frame.empty()) break;
    tracker.Process(frame);
    if (progress && !progress({"track " + video.filename().string(),
                               std::size_t(tracker.frames_done()), total})) {
      break;
    }
  }
  if (tracker.frames_done() == 0) {
    throw IoError("video '" + video.string() + "': no frames could be read");
  }
  TrackingSummary s;
  MarkerSequence tracks = tracker.Result(info.frame_rate, &s);
  tracks.metadata["video"] = video.string();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                            start).count();
  if (s.frames_without_detections > 0) {
    LogWarning("video '", video.string(), "': ", s.frames_without_detections,
               " of ", s.num_frames, " frames have no marker blob");
  }
  if (s.labels_not_found > 0) {
    LogWarning("video '", video.string(), "': ", s.labels_not_found,
               " labels have no blob within ", options.label_gate_px,
               " px in frame 0");
  }
  if (summary) *summary = s;
  return tracks;
}

void WriteTracksCsv(const std::filesystem::path& path,
                    const MarkerSequence& tracks_2d) {
  std::string why;
  if (!tracks_2d.Check(&why)) {
    throw InvalidInputError("tracks for '" + path.string() + "': " + why);
  }
  WriteFileAtomically(
      path,
      [&](std::ostream& os) {
        os << "frame,time";
        for (const std::string& l : tracks_2d.labels) {
          os << ',' << l << "_u," << l << "_v";
        }
        os << '\n';
        char buffer[64];
        for (int f = 0; f < tracks_2d.num_frames(); ++f) {
          std::snprintf(buffer, sizeof(buffer), "%d,%.6f",
                        int(f + tracks_2d.first_frame), tracks_2d.Time(f));
          os << buffer;
          for (int m = 0; m < tracks_2d.num_markers(); ++m) {
            if (!tracks_2d.valid(f, m)) {
              os << ",,";
              continue;
            }
            const Vec3 p = tracks_2d.Position(f, MarkerId(m));
            std::snprintf(buffer, sizeof(buffer), ",%.4f,%.4f", p.x(), p.y());
            os << buffer;
          }
          os << '\n';
        }
      },
      /*binary=*/false);
}

namespace {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (char c : line) {
    if (c == ',') {
      cells.push_back(cell);
      cell.clear();
    } else if (c != '\r') {
      cell += c;
    }
  }
  cells.push_back(cell);
  return cells;
}

}  // namespace

MarkerSequence ReadTracksCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("tracks '" + path.string() + "': cannot open");
  const std::string where = "tracks '" + path.string() + "'";
  std::string line;
  if (!std::getline(in, line)) throw IoError(where + ": empty file");
  const std::vector<std::string> header = SplitCsvLine(line);
  if (header.size() < 4 || header[0] != "frame" || header[1] != "time" ||
      header.size() % 2 != 0) {
    throw IoError(where + ":1: expected frame,time,<label>_u,<label>_v,...");
  }
  MarkerSequence s;
  for (std::size_t c = 2; c < header.size(); c += 2) {
    const std::string& u = header[c];
    const std::string& v = header[c + 1];
    if (u.size() < 3 || u.substr(u.size() - 2) != "_u" || v.size() < 3 ||
        v.substr(v.size() - 2) != "_v" ||
        u.substr(0, u.size() - 2) != v.substr(0, v.size() - 2)) {
      throw IoError(where + ":1: columns '" + u + "', '" + v +
                    "' are not a <label>_u,<label>_v pair");
    }
    s.labels.push_back(u.substr(0, u.size() - 2));
  }
  s.descriptions.assign(s.labels.size(), "");
  std::vector<std::vector<std::string>> rows;
  std::vector<double> times;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> cells = SplitCsvLine(line);
    if (cells.size() != header.size()) {
      throw IoError(where + ":" + std::to_string(line_no) + ": " +
                    std::to_string(cells.size()) + " cells, the header has " +
                    std::to_string(header.size()));
    }
    rows.push_back(std::move(cells));
  }
  if (rows.empty()) throw IoError(where + ": no frames");
  s.Allocate(static_cast<int>(rows.size()));
  auto number = [&](const std::string& cell, int row) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(cell, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != cell.size() || !std::isfinite(x)) {
      throw IoError(where + ":" + std::to_string(row + 2) + ": '" + cell +
                    "' is not a number");
    }
    return x;
  };
  for (int f = 0; f < static_cast<int>(rows.size()); ++f) {
    if (f == 0) s.first_frame = static_cast<int>(number(rows[f][0], f));
    times.push_back(number(rows[f][1], f));
    for (int m = 0; m < s.num_markers(); ++m) {
      const std::string& u = rows[f][2 + 2 * m];
      const std::string& v = rows[f][3 + 2 * m];
      if (u.empty() && v.empty()) continue;
      s.SetPosition(f, MarkerId(m), Vec3(number(u, f), number(v, f), 0.0));
    }
  }
  if (times.size() >= 2 && times.back() > times.front()) {
    s.frame_rate = (times.size() - 1) / (times.back() - times.front());
  }
  return s;
}

}  // namespace exclone
