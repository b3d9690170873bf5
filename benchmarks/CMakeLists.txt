# Google Benchmark programs; each prints JSON with --benchmark_format=json.

# Per-frame marker fit (solve/); reuses the test generators for the ICT
# marker layout and the synthetic face.
add_executable(solve_benchmark
  solve_benchmark.cpp
  ${PROJECT_SOURCE_DIR}/tests/solve/ict_take.cpp
  ${PROJECT_SOURCE_DIR}/tests/solve/synthetic_face.cpp)
target_include_directories(solve_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests/solve)
target_link_libraries(solve_benchmark PRIVATE exclone::solve benchmark::benchmark)
exclone_set_warnings(solve_benchmark)
