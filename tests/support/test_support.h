// Shared test helpers: where the real data lives, temporary folders, and
// an Eigen matcher that reports which entry is off (after COLMAP's
// util/eigen_matchers.h and libigl's tests/test_common.h).
#pragma once

#include <filesystem>
#include <sstream>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

namespace exclone::test {

/// ../shared/data (or $EXCLONE_SHARED_DATA); empty path when it is absent.
std::filesystem::path SharedDataDir();

/// A file under the shared data folder; empty when the folder is absent.
std::filesystem::path SharedData(const std::string& relative);

/// A fresh empty folder for this test, removed at the next run.
std::filesystem::path CreateTestDir();

/// Writes `bytes` to `path` exactly as given (binary), replacing the file;
/// for hand-made malformed inputs. Fails the current test if it cannot.
void WriteBytes(const std::filesystem::path& path, const std::string& bytes);

/// Max-abs difference of two same-shaped matrices, with where it happens.
template <typename A, typename B>
::testing::AssertionResult MatrixNear(const Eigen::MatrixBase<A>& a,
                                      const Eigen::MatrixBase<B>& b,
                                      double tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure()
           << "shape " << a.rows() << "x" << a.cols() << " vs " << b.rows()
           << "x" << b.cols();
  }
  double worst = -1;
  Eigen::Index wi = 0, wj = 0;
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double d = std::abs(double(a(i, j)) - double(b(i, j)));
      if (!(d <= worst)) {
        worst = d;
        wi = i;
        wj = j;
      }
    }
  }
  if (a.size() == 0 || worst <= tolerance) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure()
         << "max |a-b| = " << worst << " > " << tolerance << " at (" << wi
         << "," << wj << "): " << a(wi, wj) << " vs " << b(wi, wj);
}

}  // namespace exclone::test

/// Skips the test with a message when the shared data folder is absent.
#define EXCLONE_REQUIRE_SHARED_DATA()                                        \
  do {                                                                       \
    if (::exclone::test::SharedDataDir().empty())                            \
      GTEST_SKIP() << "../shared/data is absent (set EXCLONE_SHARED_DATA to " \
                      "the shared data folder to run this test)";            \
  } while (0)
