#include "assignment.h"

#include <limits>

namespace exclone::video {
namespace {

// Hungarian method for a square cost matrix (potentials u, v and augmenting
// paths; the e-maxx formulation, 1-based internally).
std::vector<int> Hungarian(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows());
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(n + 1, 0);
  std::vector<int> p(n + 1, 0), way(n + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(n + 1, inf);
    std::vector<char> used(n + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  std::vector<int> row_to_col(n, -1);
  for (int j = 1; j <= n; ++j) {
    if (p[j] > 0) row_to_col[p[j] - 1] = j - 1;
  }
  return row_to_col;
}

}  // namespace

std::vector<int> AssignGated(const Eigen::MatrixXd& cost) {
  const int t = static_cast<int>(cost.rows());
  const int d = static_cast<int>(cost.cols());
  std::vector<int> result(t, -1);
  if (t == 0 || d == 0) return result;
  // Forbidden pairs get a cost no feasible solution can prefer (> 2·n).
  const double forbidden = 4.0 * (t + d) + 10.0;
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(t + d, d + t, forbidden);
  for (int i = 0; i < t; ++i) {
    for (int j = 0; j < d; ++j) {
      if (cost(i, j) <= 1.0) a(i, j) = cost(i, j);
    }
    a(i, d + i) = 1.0;  // track i unmatched
  }
  for (int j = 0; j < d; ++j) a(t + j, j) = 1.0;  // detection j unmatched
  a.bottomRightCorner(d, t).setZero();
  const std::vector<int> assigned = Hungarian(a);
  for (int i = 0; i < t; ++i) {
    if (assigned[i] < d && cost(i, assigned[i]) <= 1.0) {
      result[i] = assigned[i];
    }
  }
  return result;
}

}  // namespace exclone::video
