# exclone::interchange — DCC file formats: mesh + blendshape import through
# Assimp, glTF 2.0 binary export (named morph targets, weight animations,
# dense animations as a PCA morph basis) through tinygltf, MDD point caches,
# and the jobs behind `exclone export|import|controls`.
# Depends on core and controls; Assimp, tinygltf and nlohmann_json are
# PRIVATE. A missing Assimp or tinygltf switches that part off (its
# functions then throw IoError saying so); MDD, PC2 and OBJ always work.
set(EXCLONE_HAVE_ASSIMP OFF)
find_package(assimp QUIET)
if(assimp_FOUND)
  set(EXCLONE_HAVE_ASSIMP ON)
else()
  message(WARNING "Assimp not found: importing FBX/DAE/glTF is switched off "
                  "(apt-get install libassimp-dev)")
endif()
# Debian ships tinygltf as a shared library with a CMake config (see
# /usr/share/doc/libtinygltf-dev/README.Debian); elsewhere we compile the
# header's implementation ourselves in src/tiny_gltf_impl.cpp, without
# images (no stb needed) and with the system nlohmann json.
set(EXCLONE_HAVE_TINYGLTF OFF)
set(tinygltf_target "")
find_package(TinyGLTF QUIET)
if(TARGET TinyGLTF)
  set(EXCLONE_HAVE_TINYGLTF ON)
  set(tinygltf_target TinyGLTF)
else()
  find_path(TINYGLTF_INCLUDE_DIR tiny_gltf.h)
  if(TINYGLTF_INCLUDE_DIR)
    set(EXCLONE_HAVE_TINYGLTF ON)
    set(EXCLONE_TINYGLTF_OWN_IMPL ON)
  else()
    message(WARNING "tinygltf not found: .glb export is switched off "
                    "(apt-get install libtinygltf-dev)")
  endif()
endif()
set(EXCLONE_HAVE_ASSIMP ${EXCLONE_HAVE_ASSIMP} PARENT_SCOPE)
set(EXCLONE_HAVE_TINYGLTF ${EXCLONE_HAVE_TINYGLTF} PARENT_SCOPE)

set(srcs
  src/dense_basis.cpp
  src/jobs.cpp
  src/mdd.cpp
  src/region_io.cpp
)
if(EXCLONE_HAVE_ASSIMP)
  list(APPEND srcs src/assimp_import.cpp)
else()
  list(APPEND srcs src/assimp_import_disabled.cpp)
endif()
if(EXCLONE_HAVE_TINYGLTF)
  list(APPEND srcs src/gltf_export.cpp)
  if(EXCLONE_TINYGLTF_OWN_IMPL)
    list(APPEND srcs src/tiny_gltf_impl.cpp)
  endif()
else()
  list(APPEND srcs src/gltf_export_disabled.cpp)
endif()

exclone_add_library(NAME interchange
  SRCS ${srcs}
  PUBLIC_LINK_LIBS exclone::core exclone::controls
  PRIVATE_LINK_LIBS nlohmann_json::nlohmann_json
)
if(EXCLONE_HAVE_ASSIMP)
  target_link_libraries(exclone_interchange PRIVATE assimp::assimp)
endif()
if(EXCLONE_HAVE_TINYGLTF)
  if(tinygltf_target)
    # The library was built with its defaults: include the header as is.
    target_link_libraries(exclone_interchange PRIVATE ${tinygltf_target})
  else()
    # Our own implementation: no image codecs (we write no textures).
    target_compile_definitions(exclone_interchange PRIVATE
      TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE
      TINYGLTF_NO_EXTERNAL_IMAGE)
    target_include_directories(exclone_interchange SYSTEM PRIVATE
      ${TINYGLTF_INCLUDE_DIR})
  endif()
endif()
