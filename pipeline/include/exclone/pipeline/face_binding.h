// Marker binding onto any source mesh, including one that is more than a
// face (a bust, a head with shoulders): solve::BindMarkers on the whole
// mesh and again within the face region the clone's landmark search finds
// (clone/face_region.h), keeping the binding whose markers lie closer to
// the surface. Two hypotheses of where the face is; a search over a
// head-sized region cannot wander onto a chin-and-neck fit that the whole
// mesh's principal axes suggest (Demosthenes, a bearded bust: upside down
// on the lower face and neck at 5.13 mm mean distance on the whole mesh,
// upright at 4.68 mm within the region). `exclone bind` and the pipeline's
// SolveRecording use it.
//
// Units and frames: as solve::BindMarkers (capture mm, the mesh's units).
#pragma once

#include <string>

#include "exclone/clone/face_region.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/solve/binding.h"

namespace exclone::pipeline {

struct FaceBindingOptions {
  solve::BindingOptions binding;
  /// Also bind within the face region and keep the closer fit (skipped
  /// when binding.allowed_vertices is set or ≥ 3 hints are given: the
  /// caller said where the face is).
  bool face_region = true;
  clone::FaceRegionOptions region;
};

struct FaceBindingResult {
  solve::BindingResult binding;  ///< the one kept
  clone::FaceRegion region;      ///< region.found = false: not tried
  /// Mean marker-to-surface distance (capture mm) of the whole-mesh and of
  /// the within-region binding (-1: not run).
  double whole_mesh_mean_mm = -1, region_mean_mm = -1;
  bool within_region = false;  ///< the kept binding is the region's
  /// One line for the user: the region, both fits, which was kept.
  std::string report;
};

/// \throws as solve::BindMarkers on the whole mesh (a region the binding
///         cannot use is reported and the whole-mesh binding kept).
FaceBindingResult BindToFace(const MarkerSequence& sequence, const Mesh& source,
                             const FaceBindingOptions& options = {});

}  // namespace exclone::pipeline
