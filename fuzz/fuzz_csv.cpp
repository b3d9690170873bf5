// libFuzzer target: the CSV reader (separator auto-detected) returns a
// valid sequence or throws IoError, and what it returns round-trips through
// our writer.
#include <cstdint>
#include <string_view>

#include "exclone/capture/csv.h"
#include "round_trip.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  using namespace exclone;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  return fuzz::CheckReaderRoundTrip(
      [&] { return capture::ParseCsv(text, "fuzz.csv"); },
      [](const MarkerSequence& s) { return capture::EncodeCsv(s); },
      [](const std::string& out) {
        return capture::ParseCsv(out, "fuzz-roundtrip.csv");
      });
}
