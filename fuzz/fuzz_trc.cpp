// libFuzzer target: the TRC reader returns a valid sequence or throws
// IoError, and what it returns round-trips through our writer.
#include <cstdint>
#include <string_view>

#include "exclone/capture/trc.h"
#include "round_trip.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  using namespace exclone;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  return fuzz::CheckReaderRoundTrip(
      [&] { return capture::ParseTrc(text, "fuzz.trc"); },
      [](const MarkerSequence& s) { return capture::EncodeTrc(s); },
      [](const std::string& out) {
        return capture::ParseTrc(out, "fuzz-roundtrip.trc");
      });
}
