# libFuzzer targets for the capture readers (EXCLONE_BUILD_FUZZERS, clang
# only; the top-level CMakeLists instruments every target with
# -fsanitize=fuzzer-no-link,address in that configuration). Seeds are taken
# at run time from ../shared/data/mocap by scripts/fuzz-smoke; no data is
# kept in the repository.
foreach(name c3d trc csv)
  add_executable(exclone_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(exclone_fuzz_${name} PRIVATE exclone::capture)
  target_link_options(exclone_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  exclone_set_warnings(exclone_fuzz_${name})
endforeach()
add_custom_target(exclone_fuzzers DEPENDS
  exclone_fuzz_c3d exclone_fuzz_trc exclone_fuzz_csv)
