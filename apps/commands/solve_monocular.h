// What `exclone solve-monocular` shares with its tests.
#pragma once

#include "exclone/capture_video/camera.h"
#include "exclone/solve/monocular_fit.h"

namespace exclone::cli {

/// The solve's pinhole model of a calibrated camera: intrinsics (px),
/// the first 8 OpenCV distortion coefficients (the rest dropped), and the
/// world-to-camera rotation and translation (mm) as the camera has them.
solve::PinholeCamera ToPinhole(const Camera& camera);

}  // namespace exclone::cli
