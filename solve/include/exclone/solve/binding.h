// Automatic binding of a recording's markers to the source face
// (`exclone bind`): picks the neutral frame, finds the rigid marker set,
// aligns the neutral marker cloud to the source surface by a robust
// similarity ICP and binds every marker to its closest surface point.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/transform.h"
#include "exclone/solve/marker_map.h"

namespace exclone::solve {

struct BindingOptions {
  /// The neutral frame (0-based); nullopt: the frame of least deformation.
  std::optional<int> neutral_frame;
  /// Labels of the rigid markers; empty: detected (pairwise distances that
  /// stay within rigid_tolerance_mm, standard deviation over the take).
  std::vector<std::string> rigid_labels;
  /// With rigid_labels empty: false = no rigid set at all (a take already
  /// in the head frame, e.g. from a head-mounted camera: SolveTake then
  /// does no stabilisation). A detected set whose spread is under half the
  /// face markers' is kept with a warning naming it.
  bool detect_rigid = true;
  double rigid_tolerance_mm = 1.0;
  /// Label → vertex hints (e.g. "nose_tip" → 3742). With ≥ 3 hints the ICP
  /// starts from the similarity fitted to them; otherwise from a search
  /// that does not depend on how the capture frame is turned: 1008 starts
  /// (the 24 axis-aligned turns and the 24 signed pairings of the marker
  /// cloud's and the mesh's principal axes × 3 scales × 7 placements of the
  /// cloud's centroid) run a few ICP steps each on every hardware thread,
  /// the best 24 run icp_iterations, the winner is polished (≈ 3 s for 33
  /// markers on ICT; the result does not depend on the thread count).
  std::map<std::string, VertexId> hints;
  int icp_iterations = 60;
  /// Huber scale of the ICP in mesh units relative to the marker cloud's
  /// RMS radius after scaling (robustness to markers off the mesh).
  double icp_robust_fraction = 0.05;
  /// Markers farther from the surface than this (mm, after alignment) are
  /// bound anyway but reported as far (and counted in the summary).
  double far_distance_mm = 15.0;
  /// Markers seen in fewer than this fraction of the frames (stray or
  /// unlabelled markers) get role `ignore`.
  double min_visible_fraction = 0.2;
  /// Vertices to bind to (empty: all, or on a source of several connected
  /// parts the largest part's, with a warning: markers sit on the skin,
  /// not on eyeballs or teeth). E.g. ICT's face region 0..9408.
  std::vector<int> allowed_vertices;
  bool Check(std::string* why = nullptr) const;
};

struct MarkerBindingReport {
  std::string label;
  MarkerRole role = MarkerRole::kFace;
  double distance_mm = 0;  ///< neutral marker to the surface, capture mm
  bool far = false;        ///< distance_mm > far_distance_mm
  bool never_visible = false;
  bool rarely_visible = false;  ///< below min_visible_fraction: ignored
};

struct BindingResult {
  MarkerMap map;
  int neutral_frame = 0;
  std::vector<MarkerId> rigid;
  Sim3 source_from_capture;  ///< maps neutral capture mm onto the mesh
  /// Mesh units per capture mm found by the ICP (0.1 for a cm mesh of an
  /// actor of the mesh's size).
  double scale = 0;
  /// Unit of the mesh implied by the scale, assuming a human-sized head
  /// recorded in mm: "m", "dm", "cm" or "mm" (nearest power of ten).
  std::string mesh_unit;
  /// Size of the mesh's face relative to the actor's (scale / the unit's
  /// mesh units per mm), ~1; 0.5: the actor's face is twice the mesh's.
  /// Outside [0.5, 2] the result carries a warning.
  double relative_size = 1;
  /// Unit the marker data looks like from its spread ("mm" expected; "cm"
  /// or "m" mean the recording was mislabelled: it is read in that unit,
  /// with a warning, and map.capture_mm_per_unit says so to SolveTake).
  std::string marker_unit = "mm";
  std::vector<MarkerBindingReport> markers;
  double mean_distance_mm = 0;
  double max_distance_mm = 0;
  int num_far = 0;
  double icp_rms_mm = 0;  ///< robust ICP RMS distance at convergence
  std::vector<std::string> warnings;  ///< for the caller to report (not logged)
};

/// Pairwise-distance rigid set: the largest group of markers (≥ 3, all
/// visible in ≥ 50 % of the frames) whose pairwise distances have a
/// standard deviation below tolerance_mm. Empty when none.
std::vector<MarkerId> FindRigidMarkers(const MarkerSequence& sequence,
                                       double tolerance_mm = 1.0);

/// The frame of least deformation, taken as the rest expression the actor
/// holds and returns to: with head motion removed by the rigid set (or
/// none), the frame with the most face markers visible that has the most
/// frames nearly identical to it (Gaussian density of RMS marker distances,
/// bandwidth the 5th percentile of all frame-to-frame distances; at most
/// 400 evenly spread candidate frames).
int FindNeutralFrame(const MarkerSequence& sequence,
                     const std::vector<MarkerId>& rigid);

/// Binds the markers of a recording to the source mesh (any mesh unit; the
/// capture in any frame). The recording is taken as mm as the readers
/// deliver it unless the markers' spread says m or cm (RMS radius < 2 or
/// < 20 units in the frame where most are seen): then it is read in that
/// unit, with a warning, and result.map.capture_mm_per_unit says so.
/// \throws InvalidInputError on an empty recording, a source without
///         triangles, hints naming unknown labels or vertices, fewer than 3
///         usable markers in the neutral frame.
BindingResult BindMarkers(const MarkerSequence& sequence, const Mesh& source,
                          const BindingOptions& options = {});

/// Reads a hints JSON: {"hints": {"label": vertex, ...}} or {"label": v}.
/// \throws IoError naming the file and the entry.
std::map<std::string, VertexId> ReadBindingHints(const std::string& path);

}  // namespace exclone::solve
