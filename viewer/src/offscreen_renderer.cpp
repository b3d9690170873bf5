#include "exclone/viewer/offscreen_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "scene_pipeline.h"

namespace exclone::viewer {
namespace {

using internal::Ptr;

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

void RequireDisplay() {
  std::string why;
  if (!DisplayAvailable(&why)) throw Error("cannot render: " + why);
}

Ptr<vtkRenderWindow> MakeOffscreenWindow(int width, int height,
                                         int multisamples) {
  auto window = Ptr<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(multisamples);
  window->SetSize(width, height);
  return window;
}

// VTK images have their origin bottom-left; ours top-left.
Image FromVtkImage(vtkImageData* data) {
  int dims[3];
  data->GetDimensions(dims);
  const int comps = data->GetNumberOfScalarComponents();
  Image image;
  image.width = dims[0];
  image.height = dims[1];
  image.rgb.resize(static_cast<std::size_t>(dims[0]) * dims[1] * 3);
  const auto* src = static_cast<const std::uint8_t*>(data->GetScalarPointer());
  for (int y = 0; y < dims[1]; ++y) {
    const std::uint8_t* row = src + static_cast<std::size_t>(dims[1] - 1 - y) *
                                        dims[0] * comps;
    std::uint8_t* dst = image.rgb.data() + static_cast<std::size_t>(y) * dims[0] * 3;
    for (int x = 0; x < dims[0]; ++x) {
      for (int c = 0; c < 3; ++c) {
        dst[3 * x + c] = row[comps * x + std::min(c, comps - 1)];
      }
    }
  }
  return image;
}

Image CaptureWindow(vtkRenderWindow* window) {
  auto grab = Ptr<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->ShouldRerenderOff();
  grab->Update();
  return FromVtkImage(grab->GetOutput());
}

// A strip of text on a plain background (contact sheet titles).
Image RenderText(int width, int height, const std::string& text, Rgb background,
                 int font_size) {
  auto window = MakeOffscreenWindow(width, height, 0);
  auto renderer = Ptr<vtkRenderer>::New();
  renderer->SetBackground(background.r, background.g, background.b);
  window->AddRenderer(renderer);
  auto actor = Ptr<vtkTextActor>::New();
  actor->SetInput(text.c_str());
  actor->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  actor->SetPosition(0.5, 0.5);
  actor->GetTextProperty()->SetJustificationToCentered();
  actor->GetTextProperty()->SetVerticalJustificationToCentered();
  actor->GetTextProperty()->SetFontSize(font_size);
  actor->GetTextProperty()->SetColor(0.95, 0.95, 0.95);
  renderer->AddViewProp(actor);
  window->Render();
  return CaptureWindow(window);
}

}  // namespace

namespace internal {
Image CaptureWindowImage(vtkRenderWindow* window) { return CaptureWindow(window); }
}  // namespace internal

Image::Image(int w, int h, Rgb fill) : width(w), height(h) {
  rgb.resize(static_cast<std::size_t>(w) * h * 3);
  const std::uint8_t c[3] = {
      static_cast<std::uint8_t>(std::lround(std::clamp(fill.r, 0.0, 1.0) * 255)),
      static_cast<std::uint8_t>(std::lround(std::clamp(fill.g, 0.0, 1.0) * 255)),
      static_cast<std::uint8_t>(std::lround(std::clamp(fill.b, 0.0, 1.0) * 255))};
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = c[i % 3];
}

void Image::Paste(const Image& tile, int x, int y) {
  for (int ty = 0; ty < tile.height; ++ty) {
    const int yy = y + ty;
    if (yy < 0 || yy >= height) continue;
    for (int tx = 0; tx < tile.width; ++tx) {
      const int xx = x + tx;
      if (xx < 0 || xx >= width) continue;
      std::memcpy(&rgb[(static_cast<std::size_t>(yy) * width + xx) * 3],
                  &tile.rgb[(static_cast<std::size_t>(ty) * tile.width + tx) * 3],
                  3);
    }
  }
}

void WritePng(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0) {
    throw InvalidInputError("WritePng " + path.string() + ": empty image");
  }
  auto data = Ptr<vtkImageData>::New();
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<std::uint8_t*>(data->GetScalarPointer());
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  for (int y = 0; y < image.height; ++y) {
    std::memcpy(dst + (image.height - 1 - y) * row, image.rgb.data() + y * row,
                row);
  }
  auto writer = Ptr<vtkPNGWriter>::New();
  writer->SetInputData(data);
  writer->WriteToMemoryOn();
  writer->Write();
  vtkUnsignedCharArray* bytes = writer->GetResult();
  if (bytes == nullptr || bytes->GetNumberOfTuples() == 0) {
    throw IoError(path.string() + ": PNG encoding failed");
  }
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(reinterpret_cast<const char*>(bytes->GetPointer(0)),
             static_cast<std::streamsize>(bytes->GetNumberOfTuples() *
                                          bytes->GetNumberOfComponents()));
  });
}

Image ReadPng(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(path.string() + ": no such file");
  }
  auto reader = Ptr<vtkPNGReader>::New();
  if (!reader->CanReadFile(path.string().c_str())) {
    throw IoError(path.string() + ": not a PNG file");
  }
  reader->SetFileName(path.string().c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  if (data == nullptr || data->GetScalarType() != VTK_UNSIGNED_CHAR) {
    throw IoError(path.string() + ": unsupported PNG (8-bit expected)");
  }
  return FromVtkImage(data);
}

bool RenderOptions::Check(std::string* why) const {
  if (width < 16 || height < 16 || width > 16384 || height > 16384) {
    return Fail(why, "image size must be within [16, 16384] pixels, got " +
                         std::to_string(width) + "x" + std::to_string(height));
  }
  if (!(landmark_radius > 0) || landmark_radius > 0.5) {
    return Fail(why, "landmark_radius must be in (0, 0.5]");
  }
  if (multisamples < 0 || multisamples > 16) {
    return Fail(why, "multisamples must be in [0, 16]");
  }
  return true;
}

bool PinholeView::Check(std::string* why) const {
  if (width < 16 || height < 16 || width > 16384 || height > 16384) {
    return Fail(why, "pinhole view size must be within [16, 16384] pixels");
  }
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    return Fail(why, "pinhole view focal lengths must be positive");
  }
  if (std::abs(fx - fy) > 1e-6 * fx) {
    return Fail(why, "pinhole view needs square pixels (fx = fy)");
  }
  if (!std::isfinite(cx) || !std::isfinite(cy) || !rotation.allFinite() ||
      !translation.allFinite()) {
    return Fail(why, "pinhole view has non-finite values");
  }
  if ((rotation * rotation.transpose() - Mat3::Identity()).norm() > 1e-6 ||
      rotation.determinant() < 0) {
    return Fail(why, "pinhole view rotation is not a proper rotation");
  }
  return true;
}

struct OffscreenRenderer::Impl {
  Scene scene;
  RenderOptions options;
  Ptr<vtkRenderWindow> window;
  std::unique_ptr<internal::ScenePipeline> pipeline;
  Ptr<vtkTextActor> caption;
};

OffscreenRenderer::OffscreenRenderer(Scene scene, RenderOptions options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("render options: " + why);
  if (!scene.Check(&why)) throw InvalidInputError("scene: " + why);
  RequireDisplay();
  impl_->scene = std::move(scene);
  impl_->options = options;
  impl_->window =
      MakeOffscreenWindow(options.width, options.height, options.multisamples);
  internal::PipelineOptions po;
  po.layout = options.layout;
  po.background = options.background;
  po.overlays = options.overlays;
  po.view_titles = options.view_titles;
  po.legend = options.legend;
  po.landmark_radius = options.landmark_radius;
  impl_->pipeline = std::make_unique<internal::ScenePipeline>(
      &impl_->scene, impl_->window, po);
  impl_->caption = Ptr<vtkTextActor>::New();
  impl_->caption->SetInput(options.caption.c_str());
  impl_->caption->SetDisplayPosition(8, 8);
  impl_->caption->GetTextProperty()->SetFontSize(16);
  impl_->caption->GetTextProperty()->SetColor(0.95, 0.95, 0.95);
  impl_->pipeline->overlay_renderer()->AddViewProp(impl_->caption);
}

OffscreenRenderer::~OffscreenRenderer() {
  if (impl_ && impl_->pipeline) {
    impl_->pipeline.reset();
    impl_->window->Finalize();
  }
}

Image OffscreenRenderer::Render(int frame) {
  impl_->pipeline->SetFrame(frame);
  impl_->window->Render();
  return CaptureWindow(impl_->window);
}

void OffscreenRenderer::SetCaption(const std::string& caption) {
  impl_->caption->SetInput(caption.c_str());
}

Eigen::Matrix4d OffscreenRenderer::WorldToNdc(int view) const {
  return impl_->pipeline->WorldToNdc(view);
}

PixelRect OffscreenRenderer::ViewRect(int view) const {
  return impl_->pipeline->ViewRect(view);
}

Camera OffscreenRenderer::camera() const { return impl_->pipeline->camera(); }

void OffscreenRenderer::SetPinholeCamera(const PinholeView& view) {
  std::string why;
  if (!view.Check(&why)) throw InvalidInputError(why);
  if (view.width != impl_->options.width ||
      view.height != impl_->options.height) {
    throw InvalidInputError(
        "pinhole view is " + std::to_string(view.width) + "x" +
        std::to_string(view.height) + " but the renderer draws " +
        std::to_string(impl_->options.width) + "x" +
        std::to_string(impl_->options.height));
  }
  if (impl_->scene.num_views() != 1) {
    throw InvalidInputError("a pinhole camera needs a scene with one view");
  }
  impl_->pipeline->SetPinholeCamera(view);
}

const Scene& OffscreenRenderer::scene() const { return impl_->scene; }

bool ContactSheetOptions::Check(std::string* why) const {
  if (frames.empty()) return Fail(why, "no frames chosen for the contact sheet");
  if (columns < 1) return Fail(why, "columns must be >= 1");
  if (tile_width < 16 || tile_height < 16) {
    return Fail(why, "tiles must be at least 16x16 pixels");
  }
  if (title_height < 0 || gap < 0) {
    return Fail(why, "title_height and gap must be >= 0");
  }
  const int cols = std::min<int>(columns, static_cast<int>(frames.size()));
  const long w = long(cols) * tile_width + long(cols - 1) * gap;
  if (w > 16384) return Fail(why, "contact sheet wider than 16384 pixels");
  RenderOptions tile = render;
  tile.width = tile_width;
  tile.height = tile_height;
  return tile.Check(why);
}

PixelRect ContactSheetTile(const ContactSheetOptions& options, int i) {
  const int col = i % options.columns;
  const int row = i / options.columns;
  PixelRect r;
  r.x = col * (options.tile_width + options.gap);
  r.y = options.title_height + row * (options.tile_height + options.gap);
  r.width = options.tile_width;
  r.height = options.tile_height;
  return r;
}

Image RenderContactSheet(const Scene& scene,
                         const ContactSheetOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("contact sheet: " + why);
  const int n = static_cast<int>(options.frames.size());
  const int cols = std::min(options.columns, n);
  const int rows = (n + options.columns - 1) / options.columns;
  const int width = cols * options.tile_width + (cols - 1) * options.gap;
  const int height = options.title_height + rows * options.tile_height +
                     (rows - 1) * options.gap;
  Image sheet(width, height, options.render.background);
  RenderOptions tile_options = options.render;
  tile_options.width = options.tile_width;
  tile_options.height = options.tile_height;
  tile_options.layout = ViewLayout::kStacked;
  tile_options.legend = false;  // too narrow a tile; frames carry the legend
  OffscreenRenderer renderer(scene, tile_options);
  for (int i = 0; i < n; ++i) {
    renderer.SetCaption("frame " + std::to_string(options.frames[i]));
    const Image tile = renderer.Render(options.frames[i]);
    const PixelRect r = ContactSheetTile(options, i);
    sheet.Paste(tile, r.x, r.y);
  }
  if (options.title_height > 0) {
    const Image title =
        RenderText(width, options.title_height, options.title,
                   options.render.background,
                   std::max(10, options.title_height * 11 / 20));
    sheet.Paste(title, 0, 0);
  }
  return sheet;
}

}  // namespace exclone::viewer
