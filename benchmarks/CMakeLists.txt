# Google Benchmark programs; each prints JSON with --benchmark_format=json.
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
exclone_add_benchmark(c3d_read_benchmark LINK_LIBS exclone::capture)

add_executable(clone_benchmark clone_benchmark.cpp)
target_link_libraries(clone_benchmark PRIVATE exclone::clone benchmark::benchmark
                                      nlohmann_json::nlohmann_json)
target_compile_definitions(clone_benchmark PRIVATE
  EXCLONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
exclone_set_warnings(clone_benchmark)
