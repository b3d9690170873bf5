// libFuzzer target: the CSV reader (separator auto-detected) returns a
// valid sequence or throws IoError, and what it returns round-trips through
// our writer.
#include "exclone/capture/csv.h"
#include "exclone/core/errors.h"

#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  using namespace exclone;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  MarkerSequence seq;
  try {
    seq = capture::ParseCsv(text, "fuzz.csv");
  } catch (const IoError&) {
    return 0;
  }
  if (!seq.Check()) std::abort();
  std::string out;
  try {
    out = capture::EncodeCsv(seq);
  } catch (const InvalidInputError&) {
    return 0;  // labels our layout cannot hold (line breaks, blanks)
  }
  const MarkerSequence back = capture::ParseCsv(out, "fuzz-roundtrip.csv");
  if (back.num_frames() != seq.num_frames() ||
      back.num_markers() != seq.num_markers())
    std::abort();
  return 0;
}
