#include "exclone/core/markers.h"

#include <cmath>
#include <limits>
#include <sstream>

namespace exclone {

void MarkerSequence::Allocate(int num_frames) {
  const int m = num_markers();
  positions.setConstant(num_frames, 3 * m,
                        std::numeric_limits<double>::quiet_NaN());
  valid.setZero(num_frames, m);
  residuals.setConstant(num_frames, m, -1.0f);
  camera_masks.setZero(num_frames, m);
}

void MarkerSequence::SetInvalid(int frame, MarkerId marker) {
  positions.block<1, 3>(frame, 3 * marker.value())
      .setConstant(std::numeric_limits<double>::quiet_NaN());
  valid(frame, marker.value()) = 0;
  residuals(frame, marker.value()) = -1.0f;
}

std::optional<MarkerId> MarkerSequence::FindMarker(
    const std::string& label) const {
  for (int i = 0; i < num_markers(); ++i) {
    if (labels[i] == label) return MarkerId(i);
  }
  return std::nullopt;
}

int MarkerSequence::ValidCount(MarkerId marker) const {
  int n = 0;
  for (int f = 0; f < num_frames(); ++f) n += valid(f, marker.value()) != 0;
  return n;
}

std::int64_t MarkerSequence::InvalidSampleCount() const {
  std::int64_t n = 0;
  for (int f = 0; f < valid.rows(); ++f)
    for (int m = 0; m < valid.cols(); ++m) n += valid(f, m) == 0;
  return n;
}

bool MarkerSequence::Check(std::string* why) const {
  std::ostringstream os;
  const int m = num_markers();
  const int n = num_frames();
  if (positions.cols() != 3 * m) {
    os << "positions has " << positions.cols() << " columns, expected " << 3 * m;
  } else if (valid.rows() != n || valid.cols() != m) {
    os << "valid mask is " << valid.rows() << "x" << valid.cols()
       << ", expected " << n << "x" << m;
  } else if (residuals.rows() != n || residuals.cols() != m) {
    os << "residuals are " << residuals.rows() << "x" << residuals.cols()
       << ", expected " << n << "x" << m;
  } else if (camera_masks.rows() != n || camera_masks.cols() != m) {
    os << "camera masks are " << camera_masks.rows() << "x"
       << camera_masks.cols() << ", expected " << n << "x" << m;
  } else if (!descriptions.empty() &&
             static_cast<int>(descriptions.size()) != m) {
    os << descriptions.size() << " descriptions for " << m << " markers";
  } else {
    for (int f = 0; f < n && os.tellp() == 0; ++f) {
      for (int k = 0; k < m; ++k) {
        const bool finite = positions.block<1, 3>(f, 3 * k).allFinite();
        if ((valid(f, k) != 0) != finite) {
          os << "frame " << f << " marker '" << labels[k] << "' is "
             << (finite ? "invalid but finite" : "valid but not finite");
          break;
        }
      }
    }
  }
  if (os.tellp() == 0) return true;
  if (why) *why = os.str();
  return false;
}

}  // namespace exclone
