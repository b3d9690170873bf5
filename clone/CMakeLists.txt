# exclone::clone — expression cloning (Noh & Neumann 2001, §2 and §4): one
# file per section of the paper; clone_operator.h is the public entry.
# Depends on core only (never solve).
exclone_add_library(NAME clone
  SRCS
    src/landmarks.cpp
    src/rbf_morph.cpp
    src/cylindrical_projection.cpp
    src/motion_adjustment.cpp
    src/lip_contact_line.cpp
    src/boundary_correspondence.cpp
    src/dense_refinement.cpp
    src/motion_gradient.cpp
    src/gradient_apply.cpp
    src/worker_pool.cpp
    src/clone_operator.cpp
    src/evaluate.cpp
    src/face_region.cpp
    src/target_parts.cpp
    src/landmark_search.cpp
    src/orientation.cpp
    src/clone_job.cpp
  PUBLIC_LINK_LIBS exclone::core
  PRIVATE_LINK_LIBS nlohmann_json::nlohmann_json Threads::Threads
)
