// Internal: opening a video with clear errors, shared by the marker and the
// face trackers.
#pragma once

#include <filesystem>

#include <opencv2/videoio.hpp>

namespace exclone::video {

struct VideoInfo {
  int width = 0, height = 0;
  int frame_count = 0;  ///< as the container claims (0: unknown)
  double frame_rate = 0;
};

/// Opens `path` and reads nothing yet.
/// \throws IoError if the file is missing or no backend can decode it.
VideoInfo OpenVideo(const std::filesystem::path& path, cv::VideoCapture* cap);

}  // namespace exclone::video
