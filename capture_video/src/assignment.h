// Internal: one-to-one assignment of tracks to detections.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace exclone::video {

/// Minimum-cost one-to-one matching of rows (tracks) to columns
/// (detections) where only entries ≤ 1 are allowed (cost = distance / gate).
/// Leaving a row or a column unmatched costs 1 each, so every feasible pair
/// within the gate is matched when that does not displace a better one.
/// Hungarian method (Kuhn–Munkres, O(n³)) on the square matrix augmented
/// with "unmatched" dummies. Returns, per row, the column or −1.
std::vector<int> AssignGated(const Eigen::MatrixXd& cost);

}  // namespace exclone::video
