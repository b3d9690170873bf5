// Synthetic heads for the clone tests: a latitude–longitude ellipsoid with a
// nose bump, optionally with a mouth contact line of duplicated vertices
// (the paper's closed mouth), and analytic landmark positions.
#pragma once

#include <string>
#include <vector>

#include "exclone/clone/landmarks.h"
#include "exclone/core/mesh_topology.h"

namespace exclone::test {

struct TestHead {
  Mesh mesh;
  int rings = 0;      ///< latitude bands (nu)
  int sectors = 0;    ///< longitude sectors (nv)
  int mouth_ring = -1;  ///< ring index of the contact line, or -1
  int mouth_half_width = 0;  ///< sectors on each side of the front
  int num_original_vertices = 0;  ///< duplicates are appended after these
  /// Grid vertex id of (ring i in 1..nu−1, sector j), before duplication.
  int Id(int i, int j) const;
  /// Sector index relative to the front, in (−nv/2, nv/2].
  int SignedSector(int j) const;
  /// The lip a vertex belongs to by construction (the independent truth of
  /// the lip tests): +1 upper lip, −1 lower lip (a duplicated lower-lip
  /// copy included), 0 elsewhere and at the mouth corners.
  int LipSide(int v) const;
};

/// nu rings, nv sectors, ellipsoid semi-axes (ax, ay, az) with a Gaussian
/// nose at the front (+Z). With `mouth` the front arc of the equator ring
/// (|sector| < mouth_half_width) is duplicated: the band below uses copies.
TestHead MakeTestHead(int nu, int nv, bool mouth, int mouth_half_width = 0,
                      double ax = 8.0, double ay = 10.0, double az = 9.0);

/// The analytic surface point in direction (θ from +Y, φ from +Z toward +X).
Vec3 TestHeadPoint(double theta, double phi, double ax = 8.0, double ay = 10.0,
                   double az = 9.0);

/// ~20 named landmarks given as analytic positions (snapped), plus the mouth
/// corners "mouth_corner_right"/"mouth_corner_left" at the equator ±45°.
clone::LandmarkSet TestHeadLandmarks(const Mesh& mesh,
                                     const Eigen::Matrix3d& linear =
                                         Eigen::Matrix3d::Identity(),
                                     const Vec3& offset = Vec3::Zero());

/// A smooth motion field over the test heads (#V×3, mesh units 0.1–0.5):
/// (0.3 sin 0.3y, 0.2 cos 0.2x, 0.1 + 0.05 sin 0.4z) at each position.
Vertices SmoothMotion(const Vertices& positions);

/// A motion of n vertices (3n floats, xyz interleaved), each coordinate
/// uniform in [−0.5, 0.5) from std::mt19937(seed): the kernel tests' input.
std::vector<float> RandomMotion(int n, unsigned seed);

}  // namespace exclone::test
