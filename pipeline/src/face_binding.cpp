#include "exclone/pipeline/face_binding.h"

#include <iomanip>
#include <sstream>

#include "exclone/core/errors.h"

namespace exclone::pipeline {

FaceBindingResult BindToFace(const MarkerSequence& sequence, const Mesh& source,
                             const FaceBindingOptions& options) {
  FaceBindingResult r;
  r.binding = solve::BindMarkers(sequence, source, options.binding);
  r.whole_mesh_mean_mm = r.binding.mean_distance_mm;
  if (!options.face_region || !options.binding.allowed_vertices.empty() ||
      options.binding.hints.size() >= 3) {
    return r;
  }
  r.region = clone::FindFaceRegion(source, options.region);
  std::ostringstream report;
  report << r.region.report;
  if (!r.region.found) {
    report << "; bound on the whole mesh only";
    r.report = report.str();
    return r;
  }
  solve::BindingOptions within = options.binding;
  within.allowed_vertices = r.region.vertices;
  solve::BindingResult region_binding;
  try {
    region_binding = solve::BindMarkers(sequence, source, within);
  } catch (const InvalidInputError& e) {
    // A region the binding cannot use (no whole triangle in it): the
    // whole-mesh binding stands.
    report << "; the region could not be bound to (" << e.what()
           << "): kept the whole mesh's";
    r.report = report.str();
    return r;
  }
  r.region_mean_mm = region_binding.mean_distance_mm;
  report << std::setprecision(3) << "; mean marker distance " << r.whole_mesh_mean_mm
         << " mm on the whole mesh, " << r.region_mean_mm << " mm within the region: ";
  if (r.region_mean_mm < r.whole_mesh_mean_mm) {
    r.binding = std::move(region_binding);
    r.within_region = true;
    report << "kept the region's";
  } else {
    report << "kept the whole mesh's";
  }
  r.report = report.str();
  return r;
}

}  // namespace exclone::pipeline
