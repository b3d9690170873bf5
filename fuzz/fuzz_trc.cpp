// libFuzzer target: the TRC reader returns a valid sequence or throws
// IoError, and what it returns round-trips through our writer.
#include "exclone/capture/trc.h"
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
    seq = capture::ParseTrc(text, "fuzz.trc");
  } catch (const IoError&) {
    return 0;
  }
  if (!seq.Check()) std::abort();
  std::string out;
  try {
    out = capture::EncodeTrc(seq);
  } catch (const InvalidInputError&) {
    return 0;  // labels a TRC cannot hold (tabs, blanks)
  }
  const MarkerSequence back = capture::ParseTrc(out, "fuzz-roundtrip.trc");
  if (back.num_frames() != seq.num_frames() ||
      back.num_markers() != seq.num_markers())
    std::abort();
  return 0;
}
