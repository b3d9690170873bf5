#include "exclone/capture_video/video_io.h"

#include "exclone/core/errors.h"

#include <cmath>

#include "video_source.h"
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace exclone {
namespace {

cv::Mat ToBgr(const RgbFrame& frame) {
  cv::Mat rgb(frame.height, frame.width, CV_8UC3,
              const_cast<std::uint8_t*>(frame.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

RgbFrame FromBgr(const cv::Mat& bgr) {
  RgbFrame f;
  f.width = bgr.cols;
  f.height = bgr.rows;
  f.rgb.resize(static_cast<std::size_t>(f.width) * f.height * 3);
  cv::Mat rgb(f.height, f.width, CV_8UC3, f.rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return f;
}

void CheckFrame(const RgbFrame& f, const char* what) {
  if (f.width <= 0 || f.height <= 0 ||
      f.rgb.size() != static_cast<std::size_t>(f.width) * f.height * 3) {
    throw InvalidInputError(std::string(what) + ": frame buffer of " +
                            std::to_string(f.rgb.size()) +
                            " bytes does not "
                            "match its size " +
                            std::to_string(f.width) + "x" +
                            std::to_string(f.height));
  }
}

}  // namespace

std::string VideoCodecForPath(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".avi") return "MJPG";
  if (ext == ".mp4") return "avc1";
  throw InvalidInputError("video '" + path.string() +
                          "': unsupported extension (use .avi for MJPG or "
                          ".mp4 for H.264)");
}

struct VideoFileWriter::Impl {
  std::filesystem::path path, temp;
  int width = 0, height = 0;
  int frames = 0;
  cv::VideoWriter writer;
};

VideoFileWriter::VideoFileWriter(const std::filesystem::path& path,
                                 double frame_rate,
                                 int width,
                                 int height,
                                 int quality)
    : impl_(std::make_unique<Impl>()) {
  const std::string codec = VideoCodecForPath(path);
  if (!(frame_rate > 0) || width <= 0 || height <= 0) {
    throw InvalidInputError("video '" + path.string() +
                            "': frame rate and size must be positive");
  }
  impl_->path = path;
  impl_->temp = path;
  impl_->temp += ".partial" + path.extension().string();
  impl_->width = width;
  impl_->height = height;
  const int fourcc =
      cv::VideoWriter::fourcc(codec[0], codec[1], codec[2], codec[3]);
  bool ok = false;
  try {
    ok = impl_->writer.open(impl_->temp.string(), cv::CAP_FFMPEG, fourcc,
                            frame_rate, cv::Size(width, height));
    if (ok && codec == "MJPG") {
      impl_->writer.set(cv::VIDEOWRITER_PROP_QUALITY, quality);
    }
  } catch (const cv::Exception& e) {
    throw IoError("video '" + path.string() + "': cannot open a " + codec +
                  " encoder (" + e.msg + ")");
  }
  if (!ok) {
    throw IoError("video '" + path.string() + "': OpenCV cannot open a " +
                  codec + " encoder for it");
  }
}

VideoFileWriter::~VideoFileWriter() {
  if (impl_ && impl_->writer.isOpened()) {
    impl_->writer.release();
    std::error_code ec;
    std::filesystem::remove(impl_->temp, ec);
  }
}

void VideoFileWriter::Write(const RgbFrame& frame) {
  CheckFrame(frame, impl_->path.string().c_str());
  if (frame.width != impl_->width || frame.height != impl_->height) {
    throw InvalidInputError(
        "video '" + impl_->path.string() + "': frame " +
        std::to_string(frame.width) + "x" + std::to_string(frame.height) +
        " differs from the video's " + std::to_string(impl_->width) + "x" +
        std::to_string(impl_->height));
  }
  if (!impl_->writer.isOpened()) {
    throw IoError("video '" + impl_->path.string() + "': already closed");
  }
  impl_->writer.write(ToBgr(frame));
  ++impl_->frames;
}

void VideoFileWriter::Close() {
  if (!impl_->writer.isOpened()) return;
  impl_->writer.release();
  std::error_code ec;
  std::filesystem::rename(impl_->temp, impl_->path, ec);
  if (ec) {
    throw IoError(
        "video '" + impl_->path.string() +
        "': cannot rename the finished file into place: " + ec.message());
  }
}

int VideoFileWriter::frames_written() const { return impl_->frames; }

RgbFrame ReadVideoFrame(const std::filesystem::path& path, int index) {
  cv::VideoCapture cap;
  video::OpenVideo(path, &cap);
  if (index < 0) {
    throw IoError("video '" + path.string() + "': negative frame index");
  }
  cv::Mat frame;
  // Read forward instead of seeking: MJPG/H.264 seeking is not frame exact
  // in every FFmpeg build.
  for (int i = 0; i <= index; ++i) {
    if (!cap.read(frame) || frame.empty()) {
      throw IoError("video '" + path.string() + "': has only " +
                    std::to_string(i) + " frames, frame " +
                    std::to_string(index) + " asked for");
    }
  }
  if (frame.channels() == 1) cv::cvtColor(frame, frame, cv::COLOR_GRAY2BGR);
  return FromBgr(frame);
}

void DrawPoints(const std::vector<std::pair<double, double>>& points,
                double radius_px,
                std::uint8_t r,
                std::uint8_t g,
                std::uint8_t b,
                RgbFrame* frame) {
  CheckFrame(*frame, "DrawPoints");
  cv::Mat rgb(frame->height, frame->width, CV_8UC3, frame->rgb.data());
  constexpr int kShift = 4;  // sub-pixel centres
  for (const auto& [x, y] : points) {
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    cv::circle(
        rgb, cv::Point(cvRound(x * (1 << kShift)), cvRound(y * (1 << kShift))),
        cvRound(radius_px * (1 << kShift)), cv::Scalar(r, g, b), cv::FILLED,
        cv::LINE_AA, kShift);
  }
}

RgbFrame ResizeFrame(const RgbFrame& frame, int width, int height) {
  CheckFrame(frame, "ResizeFrame");
  if (width <= 0 || height <= 0) {
    throw InvalidInputError("ResizeFrame: size must be positive");
  }
  cv::Mat src(frame.height, frame.width, CV_8UC3,
              const_cast<std::uint8_t*>(frame.rgb.data()));
  RgbFrame out;
  out.width = width;
  out.height = height;
  out.rgb.resize(static_cast<std::size_t>(width) * height * 3);
  cv::Mat dst(height, width, CV_8UC3, out.rgb.data());
  cv::resize(src, dst, dst.size(), 0, 0,
             width < frame.width ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

}  // namespace exclone
