// libFuzzer target: the C3D reader must either return a sequence that
// satisfies MarkerSequence::Check() or throw IoError; whatever it returns
// must survive a write/read round trip through our writer.
#include "exclone/capture/c3d.h"
#include "exclone/core/errors.h"

#include <cstdint>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data,
                                      std::size_t size) {
  using namespace exclone;
  capture::C3dRecording rec;
  try {
    capture::C3dReadOptions options;
    options.recover_parameters = size > 0 && (data[size - 1] & 1);
    rec = capture::ParseC3d(data, size, "fuzz.c3d", options);
  } catch (const IoError&) {
    return 0;
  }
  if (!rec.sequence.Check()) std::abort();
  std::string bytes;
  try {
    bytes = capture::EncodeC3d(rec.sequence);
  } catch (const InvalidInputError&) {
    return 0;  // e.g. more analog values per frame than a C3D can store
  }
  const capture::C3dRecording back =
      capture::ParseC3d(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                        bytes.size(), "fuzz-roundtrip.c3d");
  if (back.sequence.num_frames() != rec.sequence.num_frames() ||
      back.sequence.num_markers() != rec.sequence.num_markers())
    std::abort();
  return 0;
}
