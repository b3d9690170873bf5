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
exclone_add_benchmark(interchange_benchmark LINK_LIBS exclone::interchange)
exclone_add_benchmark(c3d_read_benchmark LINK_LIBS exclone::capture)
if(EXCLONE_HAVE_VTK)
  # Run under xvfb-run -a (the viewer needs an X display).
  exclone_add_benchmark(viewer_playback_benchmark LINK_LIBS exclone::viewer)
endif()
