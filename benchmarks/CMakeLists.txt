# Google Benchmark programs; each prints JSON with --benchmark_format=json.

# Per-frame marker fit (solve/); reuses the test generators for the ICT
# marker layout and the synthetic face.
add_executable(solve_benchmark
  solve_benchmark.cpp
  ${PROJECT_SOURCE_DIR}/tests/solve/ict_take.cpp
  ${PROJECT_SOURCE_DIR}/tests/solve/synthetic_face.cpp)
target_include_directories(solve_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests/solve)
target_link_libraries(solve_benchmark PRIVATE exclone::solve exclone_ict_facts
  benchmark::benchmark)
exclone_set_warnings(solve_benchmark)
# One executable per <name>.cpp, linked to the libraries it measures. Data
# comes from $EXCLONE_SHARED_DATA, else the configured EXCLONE_SHARED_DATA.
function(exclone_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "LINK_LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LINK_LIBS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE
    EXCLONE_SHARED_DATA_DEFAULT="${EXCLONE_SHARED_DATA}")
  exclone_set_warnings(${name})
endfunction()

exclone_add_benchmark(mesh_io_benchmark LINK_LIBS exclone::core)
exclone_add_benchmark(interchange_benchmark LINK_LIBS exclone::interchange)
exclone_add_benchmark(c3d_read_benchmark LINK_LIBS exclone::capture)
if(EXCLONE_HAVE_OPENCV)
  exclone_add_benchmark(tracking_benchmark
    LINK_LIBS exclone::capture_video opencv_core opencv_imgproc opencv_videoio)
  target_include_directories(tracking_benchmark PRIVATE
    ${PROJECT_SOURCE_DIR}/capture_video/src ${OpenCV_INCLUDE_DIRS})
endif()
if(EXCLONE_HAVE_VTK)
  # Run under xvfb-run -a (the viewer needs an X display). It builds the
  # scene as `exclone view` does (apps/view_scene.h), hence exclone_cli.
  add_executable(viewer_playback_benchmark viewer/viewer_playback_benchmark.cpp)
  target_link_libraries(viewer_playback_benchmark PRIVATE exclone_cli
    exclone::viewer exclone::clone exclone_ict_facts
    nlohmann_json::nlohmann_json benchmark::benchmark)
  target_compile_definitions(viewer_playback_benchmark PRIVATE
    EXCLONE_SHARED_DATA_DEFAULT="${EXCLONE_SHARED_DATA}")
  exclone_set_warnings(viewer_playback_benchmark)
endif()
exclone_add_benchmark(clone_benchmark
  LINK_LIBS exclone::clone exclone::synth exclone_ict_facts nlohmann_json::nlohmann_json)
# The threaded triad runs on the threaded Apply's worker pool (clone/src).
target_include_directories(clone_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/clone/src)
# Accuracy of the clone operator on issue 3's cases 1–4 (JSON lines; not a
# Google Benchmark: it measures errors, not time).
exclone_add_benchmark(clone_accuracy
  LINK_LIBS exclone::clone exclone::synth exclone_ict_facts nlohmann_json::nlohmann_json)

# Issue 3 case 5 / issue 4: ICT onto other faces with automatic landmarks
# (flips, lip gaps), printed as JSON.
exclone_add_benchmark(clone_targets
  LINK_LIBS exclone::clone exclone::synth nlohmann_json::nlohmann_json)
