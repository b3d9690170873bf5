// The property every capture-reader fuzz target checks: the reader returns a
// MarkerSequence that satisfies Check() or throws IoError, and whatever it
// returns survives a write/read round trip through our writer with the same
// frame and marker counts. Any other outcome aborts, which libFuzzer reports.
#pragma once

#include <cstdlib>
#include <string>

#include "exclone/core/errors.h"
#include "exclone/core/markers.h"

namespace exclone::fuzz {

/// \param parse    `MarkerSequence(void)`: parses the fuzzer's input.
/// \param encode   `std::string(const MarkerSequence&)`: our writer; may throw
///                 InvalidInputError for data its format cannot hold.
/// \param reparse  `MarkerSequence(const std::string&)`: parses the writer's
///                 output.
/// \return 0, as libFuzzer expects.
template <typename Parse, typename Encode, typename Reparse>
int CheckReaderRoundTrip(Parse parse, Encode encode, Reparse reparse) {
  MarkerSequence seq;
  try {
    seq = parse();
  } catch (const IoError&) {
    return 0;
  }
  if (!seq.Check()) std::abort();
  std::string out;
  try {
    out = encode(seq);
  } catch (const InvalidInputError&) {
    return 0;  // data the format cannot hold (labels with blanks, ...)
  }
  const MarkerSequence back = reparse(out);
  if (back.num_frames() != seq.num_frames() ||
      back.num_markers() != seq.num_markers())
    std::abort();
  return 0;
}

}  // namespace exclone::fuzz
