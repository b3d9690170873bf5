# exclone::core — mesh, geometry, spatial index, RBF, transforms, marker
# types and file I/O. Depends on Eigen and the standard library only.
exclone_add_library(NAME core
  SRCS
    src/aabb_tree.cpp
    src/animation.cpp
    src/atomic_file.cpp
    src/flip_repair.cpp
    src/geometry.cpp
    src/log.cpp
    src/markers.cpp
    src/mesh_parts.cpp
    src/mesh_io.cpp
    src/mesh_topology.cpp
    src/obj_io.cpp
    src/ply_io.cpp
    src/rbf.cpp
    src/transform.cpp
    src/validation.cpp
  PUBLIC_LINK_LIBS Eigen3::Eigen
  PRIVATE_LINK_LIBS Threads::Threads
)
