// Stand-in for builds without tinygltf: .glb export reports that it is off.
#include "exclone/core/errors.h"
#include "exclone/interchange/gltf_export.h"

namespace exclone::interchange {

bool HaveGltfExport() { return false; }

bool DenseAnimationOptions::Check(std::string* why) const {
  if (!(max_error > 0) || max_components < 1) {
    if (why) *why = "dense max_error and max_components must be positive";
    return false;
  }
  return true;
}

GlbExportSummary WriteGlb(const std::filesystem::path& path,
                          const GlbContent&,
                          const DenseAnimationOptions&) {
  throw IoError(path.string() +
                ": this exclone was built without tinygltf (apt-get install "
                "libtinygltf-dev and reconfigure) so it cannot write .glb");
}

}  // namespace exclone::interchange
