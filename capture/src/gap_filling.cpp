// Gap filling by cubic Hermite interpolation. For a gap between the last
// valid frame a and the next valid frame b, the curve matches p(a), p(b)
// and end tangents estimated from valid neighbours outside the gap:
//   m_a = (3p(a) − 4p(a−1) + p(a−2)) / 2  (backward, 2nd order), or
//         p(a) − p(a−1), or the chord (p(b) − p(a))/(b − a);
//   m_b = (−3p(b) + 4p(b+1) − p(b+2)) / 2, or p(b+1) − p(b), or the chord.
// The second-order differences are exact for quadratics, and a cubic
// Hermite with exact end values and slopes reproduces a quadratic exactly.
#include "exclone/capture/gap_filling.h"

#include "exclone/core/errors.h"

#include <sstream>

namespace exclone::capture {

std::vector<Gap> FindGaps(const MarkerSequence& seq, MarkerId marker) {
  std::vector<Gap> gaps;
  const int n = seq.num_frames();
  const int k = marker.value();
  if (k < 0 || k >= seq.num_markers())
    throw InvalidInputError("FindGaps: marker index " + std::to_string(k) +
                            " out of range");
  for (int f = 0; f < n;) {
    if (seq.valid(f, k)) {
      ++f;
      continue;
    }
    int e = f;
    while (e < n && !seq.valid(e, k)) ++e;
    gaps.push_back({marker, f, e - f});
    f = e;
  }
  return gaps;
}

bool GapFillOptions::Check(std::string* why) const {
  if (max_gap_frames < 0) {
    if (why) *why = "max_gap_frames must be >= 0";
    return false;
  }
  return true;
}

std::string GapFillSummary::BriefReport() const {
  std::ostringstream os;
  os << "filled " << filled.size() << " gaps (" << samples_filled
     << " samples), left " << left.size() << " gaps (" << samples_left
     << " samples)";
  return os.str();
}

GapFillSummary FillGaps(const GapFillOptions& options, MarkerSequence* seq) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("gap filling: " + why);
  if (!seq->Check(&why))
    throw InvalidInputError("gap filling: invalid marker sequence: " + why);
  GapFillSummary summary;
  const int n = seq->num_frames();
  for (int k = 0; k < seq->num_markers(); ++k) {
    const MarkerId id(k);
    for (const Gap& g : FindGaps(*seq, id)) {
      const int a = g.first_frame - 1;
      const int b = g.first_frame + g.length;
      if (a < 0 || b >= n || g.length > options.max_gap_frames) {
        summary.left.push_back(g);
        summary.samples_left += g.length;
        continue;
      }
      const double span = b - a;
      const Vec3 pa = seq->Position(a, id), pb = seq->Position(b, id);
      // Tangents in mm per frame.
      Vec3 ma = (pb - pa) / span, mb = ma;
      if (a >= 2 && seq->IsValid(a - 1, id) && seq->IsValid(a - 2, id)) {
        ma =
            (3 * pa - 4 * seq->Position(a - 1, id) + seq->Position(a - 2, id)) /
            2;
      } else if (a >= 1 && seq->IsValid(a - 1, id)) {
        ma = pa - seq->Position(a - 1, id);
      }
      if (b + 2 < n && seq->IsValid(b + 1, id) && seq->IsValid(b + 2, id)) {
        mb = (-3 * pb + 4 * seq->Position(b + 1, id) -
              seq->Position(b + 2, id)) /
             2;
      } else if (b + 1 < n && seq->IsValid(b + 1, id)) {
        mb = seq->Position(b + 1, id) - pb;
      }
      for (int f = g.first_frame; f < b; ++f) {
        const double t = (f - a) / span;
        const double t2 = t * t, t3 = t2 * t;
        const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t;
        const double h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
        const Vec3 p = h00 * pa + h10 * span * ma + h01 * pb + h11 * span * mb;
        seq->SetPosition(f, id, p);
        seq->residuals(f, k) = 0.0f;
        seq->camera_masks(f, k) = 0;
      }
      summary.filled.push_back(g);
      summary.samples_filled += g.length;
    }
  }
  return summary;
}

}  // namespace exclone::capture
