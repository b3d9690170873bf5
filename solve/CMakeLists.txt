# exclone::solve — marker maps, binding, head stabilisation and the per-frame
# sparse-to-dense marker fit. Depends on core; Ceres and nlohmann-json are
# private (no ceres include in the public headers).
exclone_add_library(NAME solve
  SRCS
    src/binding.cpp
    src/blendshape_fit.cpp
    src/marker_fit.cpp
    src/marker_map.cpp
    src/monocular_fit.cpp
    src/stabilisation.cpp
    src/surface_distance.cpp
    src/take.cpp
    src/trajectory_smoothing.cpp
  PUBLIC_LINK_LIBS exclone::core
  PRIVATE_LINK_LIBS Ceres::ceres nlohmann_json::nlohmann_json
)
