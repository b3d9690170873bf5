# Google Benchmark programs; each prints JSON with --benchmark_format=json.

add_executable(exclone_c3d_read_benchmark c3d_read_benchmark.cpp)
target_link_libraries(exclone_c3d_read_benchmark PRIVATE exclone::capture
                                                      benchmark::benchmark)
exclone_set_warnings(exclone_c3d_read_benchmark)
