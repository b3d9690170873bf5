#include "exclone/clone/face_region.h"

#include <cmath>
#include <sstream>

#include "exclone/clone/target_parts.h"
#include "exclone/core/errors.h"

namespace exclone::clone {

FaceRegion FindFaceRegion(const Mesh& mesh, const FaceRegionOptions& options) {
  if (!(options.radius_per_nose_to_head_top > 0) ||
      !std::isfinite(options.radius_per_nose_to_head_top)) {
    throw InvalidInputError("face region: radius_per_nose_to_head_top must be > 0");
  }
  FaceRegion r;
  LandmarkSearchResult s;
  try {
    s = FindLandmarks(mesh, options.landmarks);
  } catch (const InvalidInputError& e) {
    r.report = std::string("no face region (the landmark search refused the mesh: ") +
               e.what() + ")";
    return r;
  }
  const int nose = s.Find("nose_tip"), top = s.Find("head_top");
  if (nose < 0 || top < 0) {
    r.report = "no face region (the landmark search found no nose tip or head top)";
    return r;
  }
  r.centre = s.found[nose].position;
  const double size = (s.found[top].position - r.centre).norm();
  r.radius = options.radius_per_nose_to_head_top * size;
  if (!(r.radius > 0)) {
    r.report = "no face region (the nose tip is the head top)";
    return r;
  }
  // The face is on the largest part (the search ran there): eyeballs or
  // teeth inside the ball are not the face.
  const std::vector<std::vector<int>> parts = MeshParts(mesh.topology);
  if (parts.empty()) {
    r.report = "no face region (the mesh has no faces)";
    return r;
  }
  for (int v : parts.front()) {
    if ((mesh.positions.row(v).transpose() - r.centre).norm() <= r.radius) {
      r.vertices.push_back(v);
    }
  }
  r.found = !r.vertices.empty();
  std::ostringstream line;
  line << "face region: " << r.vertices.size() << " of " << mesh.num_vertices()
       << " vertices within " << r.radius << " of the nose tip (" << r.centre.x()
       << " " << r.centre.y() << " " << r.centre.z() << ")";
  r.report = line.str();
  return r;
}

}  // namespace exclone::clone
