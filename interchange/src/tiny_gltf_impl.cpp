// The one translation unit that compiles tinygltf's implementation, used
// only where no tinygltf library is installed (Debian ships one). Image
// codecs are off (TINYGLTF_NO_STB_IMAGE*, set in CMakeLists.txt): exclone
// writes meshes and animations, never textures.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
