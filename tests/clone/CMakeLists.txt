exclone_add_test(NAME clone
  SRCS
    test_heads.cpp
    landmarks_test.cpp
    rbf_morph_test.cpp
    clone_operator_test.cpp
    clone_kernels_test.cpp
    motion_gradient_test.cpp
    dense_refinement_test.cpp
    evaluate_test.cpp
    ict_clone_test.cpp
    clone_job_test.cpp
    threaded_apply_test.cpp
    target_parts_test.cpp
  LINK_LIBS exclone::clone exclone::synth nlohmann_json::nlohmann_json)

# §3 landmark search, orientation and landmark editing (own executable so it
# builds and runs apart from the cloning-operator tests).
exclone_add_test(NAME clone_landmarks
  SRCS
    landmark_search_test.cpp
  LINK_LIBS exclone::clone exclone::synth nlohmann_json::nlohmann_json)

# The fully automatic ICT → remeshed identity pipeline (two operator
# builds and 110 evaluations).
exclone_add_test(NAME clone_automatic
  SRCS
    automatic_pipeline_test.cpp
  LINK_LIBS exclone::clone)

# Lips of cloned expressions with automatic landmarks (issue 3 case 5):
# built-in heads always, ICT onto the built-in heads, MakeHuman and
# MediaPipe when ../shared/data is present (eight operator builds).
exclone_add_test(NAME clone_lips
  SRCS
    lip_gap_test.cpp
  LINK_LIBS exclone::clone exclone::synth)
