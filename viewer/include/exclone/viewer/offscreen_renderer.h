// Offscreen rendering of a Scene to images: PNG frames and contact sheets,
// for batch reports and for looking at results without a screen.
//
// Views are laid out side by side (left to right) or stacked (top to
// bottom); each view's camera frames the meshes of view 0 (FrameFace: from
// +Z, +Y up) and all views share it (linked cameras), so source and target
// of the same size appear at the same scale.
//
// Rendering needs an X display (Debian's VTK renders through GLX; use
// `xvfb-run -a` on a headless machine). Constructors throw instead of
// letting VTK abort when DisplayAvailable() is false.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/viewer/scene.h"

namespace exclone::viewer {

/// An 8-bit RGB image, row 0 at the top, pixels row-major.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width·height·3

  Image() = default;
  Image(int w, int h, Rgb fill = {0, 0, 0});
  std::array<int, 3> At(int x, int y) const {
    const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  /// Copies `tile` with its top-left corner at (x, y), clipped.
  void Paste(const Image& tile, int x, int y);
};

/// Writes a PNG atomically (temporary name, then rename).
/// \throws IoError naming the file.
void WritePng(const std::filesystem::path& path, const Image& image);
/// Reads a PNG (RGB or RGBA; alpha dropped). \throws IoError naming the file.
Image ReadPng(const std::filesystem::path& path);

enum class ViewLayout { kSideBySide, kStacked };

/// A view's rectangle in pixels, origin top-left.
struct PixelRect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

struct RenderOptions {
  int width = 1280;   ///< whole image, pixels
  int height = 720;
  ViewLayout layout = ViewLayout::kSideBySide;
  Rgb background{0.12, 0.13, 0.15};
  Overlays overlays;
  bool view_titles = true;  ///< draw each view's title
  bool legend = true;       ///< colour legend when a colour map is shown
  std::string caption;      ///< text in the bottom-left corner (e.g. frame)
  /// Landmark sphere radius as a fraction of the view-0 bounding box
  /// diagonal.
  double landmark_radius = 0.012;
  /// Anti-aliasing samples (0 = off; 0 keeps colours exact for tests).
  int multisamples = 0;

  bool Check(std::string* why) const;
};

/// A calibrated pinhole camera in OpenCV's convention, for rendering what a
/// real camera of a capture rig would see (synthetic test recordings):
///   p_cam = rotation · p_world + translation   (camera_from_world)
///   u = fx · X/Z + cx,  v = fy · Y/Z + cy      (pixels)
/// x right, y down, the camera looks along its +Z axis, the centre of the
/// top-left pixel at (0, 0). No lens distortion. The world frame is the
/// scene's (mesh units; the translation is in the same unit).
struct PinholeView {
  int width = 640;   ///< image size, pixels
  int height = 480;
  double fx = 800, fy = 800;  ///< focal lengths, pixels (square pixels:
                              ///< |fx − fy| ≤ 1e-6·fx)
  double cx = 319.5, cy = 239.5;  ///< principal point, pixels
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();
  /// Near and far clipping distances along +Z (world units); ≤ 0: fitted to
  /// the visible props every render.
  double near_clip = -1, far_clip = -1;

  bool Check(std::string* why) const;
};

/// Renders one scene repeatedly (one VTK pipeline, updated per frame).
class OffscreenRenderer {
 public:
  /// \throws InvalidInputError if the scene or options fail Check();
  ///         Error if no display is available (see DisplayAvailable()).
  OffscreenRenderer(Scene scene, RenderOptions options);
  ~OffscreenRenderer();
  OffscreenRenderer(const OffscreenRenderer&) = delete;
  OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

  /// Renders frame `frame` (clamped to [0, num_frames)).
  Image Render(int frame);
  /// Changes the bottom-left caption for the following renders.
  void SetCaption(const std::string& caption);

  /// Mesh coordinates of a view's meshes → normalised device coordinates
  /// ([-1, 1]², y up) as last rendered: ndc = (M·[p;1]).xyz / w. 4×4,
  /// column vectors. Includes the view's display similarity: a view whose
  /// meshes differ from view 0's in size (ratio outside [2/3, 3/2]) or
  /// place (centres more than 1/4 of view 0's box diagonal apart) is drawn
  /// scaled and moved onto view 0's box, since all views share one camera.
  Eigen::Matrix4d WorldToNdc(int view) const;
  /// Where view `view` lies in the image.
  PixelRect ViewRect(int view) const;
  /// The shared camera (after the first Render()).
  Camera camera() const;
  /// Replaces the shared camera by a calibrated pinhole (kept for the
  /// following renders, until the next call). A pixel of the rendered image
  /// then shows what `view` projects there: render with options.width ×
  /// height equal to the view's size and a single scene view.
  /// \throws InvalidInputError if view.Check() fails, the image size differs
  ///         from the view's or the scene has more than one view.
  void SetPinholeCamera(const PinholeView& view);

  const Scene& scene() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct ContactSheetOptions {
  std::vector<int> frames;  ///< frames to show, in order (non-empty)
  int columns = 4;          ///< tiles per row
  int tile_width = 320;     ///< pixels, one tile = all views stacked
  int tile_height = 480;
  std::string title;        ///< drawn in a strip above the grid
  int title_height = 40;    ///< pixels (0: no title strip)
  int gap = 4;              ///< pixels between tiles
  RenderOptions render;     ///< size and layout are set per tile

  bool Check(std::string* why) const;
};

/// Where tile i of a contact sheet lies (for tests and annotations).
PixelRect ContactSheetTile(const ContactSheetOptions& options, int i);

/// A grid of chosen frames, views stacked in each tile (source over target),
/// each tile captioned with its frame number, titled on top; image size
/// columns·tile_width + (columns−1)·gap by title_height + rows·tile_height +
/// (rows−1)·gap, background colour between tiles.
/// \throws as OffscreenRenderer; InvalidInputError if options fail Check().
Image RenderContactSheet(const Scene& scene,
                         const ContactSheetOptions& options);

}  // namespace exclone::viewer
