// Writing and reading video files with plain RGB buffers (OpenCV stays
// private): synthetic test recordings (`exclone synth video`) and review
// sheets that show a video frame beside rendered faces.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace exclone {

/// An 8-bit RGB frame, row 0 at the top, pixels row-major (width·height·3).
struct RgbFrame {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

/// Codec chosen from the file extension: ".avi" → Motion-JPEG ("MJPG"),
/// ".mp4" → H.264 ("avc1", through OpenCV's FFmpeg backend).
/// \throws InvalidInputError for any other extension.
std::string VideoCodecForPath(const std::filesystem::path& path);

/// Encodes frames of one size to a video file, atomically: frames go to a
/// temporary file beside `path`, renamed onto it by Close(); a writer
/// destroyed without Close() removes the temporary file.
class VideoFileWriter {
 public:
  /// \param frame_rate Hz (> 0). \param quality MJPG quality 1..100.
  /// \throws InvalidInputError on an unsupported extension, a non-positive
  ///         size or rate; IoError if OpenCV cannot open the encoder.
  VideoFileWriter(const std::filesystem::path& path,
                  double frame_rate,
                  int width,
                  int height,
                  int quality = 90);
  ~VideoFileWriter();
  VideoFileWriter(const VideoFileWriter&) = delete;
  VideoFileWriter& operator=(const VideoFileWriter&) = delete;

  /// \throws InvalidInputError if the frame size differs from the writer's.
  void Write(const RgbFrame& frame);
  /// Finishes the file. \throws IoError if it cannot be renamed into place.
  void Close();
  int frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Reads frame `index` (0-based) of a video.
/// \throws IoError if the video cannot be opened or has fewer frames.
RgbFrame ReadVideoFrame(const std::filesystem::path& path, int index);

/// Draws filled circles (pixel centres, radius in px) of one colour onto a
/// frame, anti-aliased; for overlays such as tracked landmarks.
void DrawPoints(const std::vector<std::pair<double, double>>& points,
                double radius_px,
                std::uint8_t r,
                std::uint8_t g,
                std::uint8_t b,
                RgbFrame* frame);

/// Resizes a frame (area interpolation when shrinking).
RgbFrame ResizeFrame(const RgbFrame& frame, int width, int height);

}  // namespace exclone
