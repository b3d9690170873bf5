exclone_add_test(NAME clone
  SRCS
    test_heads.cpp
    landmarks_test.cpp
    rbf_morph_test.cpp
    clone_operator_test.cpp
    evaluate_test.cpp
    ict_clone_test.cpp
    clone_job_test.cpp
  LINK_LIBS exclone::clone nlohmann_json::nlohmann_json)
