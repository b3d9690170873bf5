#include "assignment.h"

#include <gtest/gtest.h>

namespace exclone::video {
namespace {

TEST(AssignGated, BeatsGreedyWhenTheNearestPairIsATrap) {
  // Greedy takes (0,0) = 0.1 and leaves row 1 without a feasible column;
  // the optimum matches both rows: (0,1) + (1,0) = 0.35.
  Eigen::MatrixXd cost(2, 2);
  cost << 0.1, 0.2,
          0.15, 2.0;
  const std::vector<int> m = AssignGated(cost);
  EXPECT_EQ(m[0], 1);
  EXPECT_EQ(m[1], 0);
}

TEST(AssignGated, NeverMatchesOutsideTheGate) {
  Eigen::MatrixXd cost(3, 2);
  cost << 1.5, 3.0,
          0.4, 7.0,
          9.0, 1.01;
  const std::vector<int> m = AssignGated(cost);
  EXPECT_EQ(m[0], -1);
  EXPECT_EQ(m[1], 0);
  EXPECT_EQ(m[2], -1);
}

TEST(AssignGated, IsOneToOneAndOptimalOnRandomProblems) {
  std::srand(3);
  for (int trial = 0; trial < 50; ++trial) {
    const int rows = 1 + std::rand() % 5, cols = 1 + std::rand() % 5;
    Eigen::MatrixXd cost = (Eigen::MatrixXd::Random(rows, cols).array() + 1.0);
    const std::vector<int> m = AssignGated(cost);
    std::vector<int> seen(cols, 0);
    double total = 0;
    int matched = 0;
    for (int i = 0; i < rows; ++i) {
      if (m[i] < 0) continue;
      ASSERT_LE(cost(i, m[i]), 1.0);
      ASSERT_EQ(seen[m[i]]++, 0);
      total += cost(i, m[i]);
      ++matched;
    }
    total += (rows - matched) + (cols - matched);
    // Brute force over all partial injections rows → cols ∪ {none}.
    double best = 1e9;
    std::vector<int> a(rows, -1);
    std::function<void(int, std::vector<int>&, double, int)> search =
        [&](int i, std::vector<int>& used, double c, int k) {
          if (i == rows) {
            best = std::min(best, c + (rows - k) + (cols - k));
            return;
          }
          search(i + 1, used, c, k);
          for (int j = 0; j < cols; ++j) {
            if (used[j] || cost(i, j) > 1.0) continue;
            used[j] = 1;
            search(i + 1, used, c + cost(i, j), k + 1);
            used[j] = 0;
          }
        };
    std::vector<int> used(cols, 0);
    search(0, used, 0.0, 0);
    EXPECT_NEAR(total, best, 1e-9) << "trial " << trial;
  }
}

}  // namespace
}  // namespace exclone::video
