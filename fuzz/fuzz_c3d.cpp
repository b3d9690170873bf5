// libFuzzer target: the C3D reader must either return a sequence that
// satisfies MarkerSequence::Check() or throw IoError; whatever it returns
// must survive a write/read round trip through our writer. The last input
// byte's low bit switches the reader's parameter-section recovery on, so
// both paths are fuzzed.
#include <cstdint>

#include "exclone/capture/c3d.h"
#include "round_trip.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  using namespace exclone;
  return fuzz::CheckReaderRoundTrip(
      [&] {
        capture::C3dReadOptions options;
        options.recover_parameters = size > 0 && (data[size - 1] & 1);
        return capture::ParseC3d(data, size, "fuzz.c3d", options).sequence;
      },
      [](const MarkerSequence& s) { return capture::EncodeC3d(s); },
      [](const std::string& bytes) {
        return capture::ParseC3d(
                   reinterpret_cast<const std::uint8_t*>(bytes.data()),
                   bytes.size(), "fuzz-roundtrip.c3d")
            .sequence;
      });
}
