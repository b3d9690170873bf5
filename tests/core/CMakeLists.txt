exclone_add_test(NAME core
  SRCS
    aabb_tree_test.cpp
    animation_test.cpp
    geometry_test.cpp
    io_shared_data_test.cpp
    io_test.cpp
    topology_shared_data_test.cpp
    markers_test.cpp
    mesh_topology_test.cpp
    rbf_test.cpp
    transform_test.cpp
    validation_test.cpp
  LINK_LIBS exclone::core)
