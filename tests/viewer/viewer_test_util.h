// Helpers for the viewer tests: the display guard and projections through
// the renderer's own camera matrices.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/scene.h"

/// Skips the test with a message when no X display can be opened (VTK would
/// abort the process); ctest runs this suite under `xvfb-run -a`.
#define EXCLONE_REQUIRE_DISPLAY()                                           \
  do {                                                                      \
    std::string exclone_why;                                                \
    if (!::exclone::viewer::DisplayAvailable(&exclone_why))                 \
      GTEST_SKIP() << "no display, rendering test skipped: " << exclone_why; \
  } while (0)

namespace exclone::viewer::test {

/// Pixel (x right, y down, continuous: pixel (i, j) covers [i, i+1)) where
/// world point p lands in a view: NDC from the camera's composite
/// projection matrix, then the viewport transform.
inline Eigen::Vector2d ProjectToPixel(const Eigen::Matrix4d& world_to_ndc,
                                      const PixelRect& view,
                                      const Eigen::Vector3d& p) {
  const Eigen::Vector4d h = world_to_ndc * p.homogeneous();
  const Eigen::Vector2d ndc = h.head<2>() / h.w();
  return {view.x + 0.5 * (ndc.x() + 1.0) * view.width,
          view.y + (1.0 - 0.5 * (ndc.y() + 1.0)) * view.height};
}

inline bool IsMagenta(const std::array<int, 3>& c) {
  return c[0] > 150 && c[1] < 90 && c[2] > 140;
}

}  // namespace exclone::viewer::test
