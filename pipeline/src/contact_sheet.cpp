// Contact sheets through the optional viewer (VTK stays private to viewer/;
// EXCLONE_PIPELINE_HAVE_VIEWER is set by pipeline/CMakeLists.txt only).
#include "exclone/pipeline/contact_sheet.h"

#include <memory>

#include "exclone/core/errors.h"

#ifdef EXCLONE_PIPELINE_HAVE_VIEWER
#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/scene.h"
#endif

namespace exclone::pipeline {

bool ContactSheetAvailable(std::string* why) {
#ifdef EXCLONE_PIPELINE_HAVE_VIEWER
  return viewer::DisplayAvailable(why);
#else
  if (why) *why = "this build has no viewer (VTK)";
  return false;
#endif
}

void WriteContactSheet(const std::filesystem::path& path,
                       const std::vector<SheetView>& views,
                       const SheetLayout& layout) {
  std::string why;
  if (!ContactSheetAvailable(&why)) {
    throw Error(path.string() + ": no contact sheet: " + why);
  }
  if (views.empty() || layout.frames.empty()) {
    throw InvalidInputError(path.string() + ": contact sheet needs views and frames");
  }
#ifdef EXCLONE_PIPELINE_HAVE_VIEWER
  viewer::Scene scene;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const SheetView& v = views[i];
    viewer::SceneMesh m;
    m.name = v.title;
    m.topology = v.mesh->topology;
    m.rest_positions = v.mesh->positions;
    if (v.animation) m.animation = std::make_shared<Animation>(*v.animation);
    m.view = static_cast<int>(i);
    // The source a little cooler than the targets, so it reads as the driver.
    m.color = i == 0 ? viewer::Rgb{0.78, 0.80, 0.86} : viewer::Rgb{0.86, 0.76, 0.66};
    scene.meshes.push_back(std::move(m));
    scene.view_titles.push_back(v.title);
  }
  if (views[0].animation) scene.frame_rate = views[0].animation->frame_rate;
  viewer::ContactSheetOptions o;
  o.frames = layout.frames;
  o.columns = layout.columns;
  o.tile_width = layout.tile_width;
  o.tile_height = layout.view_height * static_cast<int>(views.size());
  o.title = layout.title;
  o.render.overlays.landmarks = false;
  o.render.overlays.landmark_labels = false;
  o.render.multisamples = 0;  // exact, reproducible pixels
  const viewer::Image sheet = viewer::RenderContactSheet(scene, o);
  viewer::WritePng(path, sheet);
#endif
}

}  // namespace exclone::pipeline
