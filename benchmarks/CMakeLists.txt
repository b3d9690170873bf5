# Google Benchmark programs; each prints JSON with --benchmark_format=json.

add_executable(clone_benchmark clone_benchmark.cpp)
target_link_libraries(clone_benchmark PRIVATE exclone::clone benchmark::benchmark
                                      nlohmann_json::nlohmann_json)
target_compile_definitions(clone_benchmark PRIVATE
  EXCLONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
exclone_set_warnings(clone_benchmark)
