# White-box tests reach the cost functors through solve/src (STYLE §3).
exclone_add_test(NAME solve
  SRCS
    binding_test.cpp
    blendshape_fit_test.cpp
    cost_functions_test.cpp
    flip_repair_test.cpp
    ict_accuracy_test.cpp
    ict_take.cpp
    marker_fit_test.cpp
    marker_map_test.cpp
    monocular_fit_test.cpp
    stabilisation_test.cpp
    surface_distance_test.cpp
    synth_recording_accuracy_test.cpp
    synthetic_face.cpp
    take_test.cpp
    trajectory_smoothing_test.cpp
    true_marker_map.cpp
  LINK_LIBS exclone::solve exclone::synth Ceres::ceres
  INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/solve/src ${CMAKE_CURRENT_SOURCE_DIR})
