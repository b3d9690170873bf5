#include "video_source.h"

#include <cmath>

#include "exclone/core/errors.h"

namespace exclone::video {

VideoInfo OpenVideo(const std::filesystem::path& path, cv::VideoCapture* cap) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError("video '" + path.string() + "': no such file");
  }
  if (std::filesystem::file_size(path, ec) == 0) {
    throw IoError("video '" + path.string() + "': file is empty");
  }
  bool opened = false;
  try {
    opened = cap->open(path.string(), cv::CAP_ANY);
  } catch (const cv::Exception& e) {
    throw IoError("video '" + path.string() + "': cannot open (" + e.msg + ")");
  }
  if (!opened || !cap->isOpened()) {
    throw IoError("video '" + path.string() +
                  "': cannot open or decode (not a video OpenCV's FFmpeg "
                  "backend can read?)");
  }
  VideoInfo info;
  info.width = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_WIDTH));
  info.height = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_HEIGHT));
  const double count = cap->get(cv::CAP_PROP_FRAME_COUNT);
  info.frame_count =
      std::isfinite(count) && count > 0 ? static_cast<int>(count) : 0;
  const double fps = cap->get(cv::CAP_PROP_FPS);
  info.frame_rate = std::isfinite(fps) && fps > 0 && fps < 10000 ? fps : 0.0;
  return info;
}

}  // namespace exclone::video
