# Helpers that give every module the same shape (after COLMAP's
# cmake/CMakeHelper.cmake): one library target per module, an alias
# exclone::<name>, public headers under <module>/include, warnings on.

# Compile options for our own code only (never global CMAKE_CXX_FLAGS).
function(exclone_set_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
    if(EXCLONE_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  endif()
endfunction()

# exclone_add_library(NAME core SRCS a.cpp b.cpp
#                     PUBLIC_LINK_LIBS Eigen3::Eigen PRIVATE_LINK_LIBS ...)
function(exclone_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK_LIBS;PRIVATE_LINK_LIBS"
                        ${ARGN})
  set(target exclone_${ARG_NAME})
  add_library(${target} ${ARG_SRCS})
  add_library(exclone::${ARG_NAME} ALIAS ${target})
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_LINK_LIBS}
                                  PRIVATE ${ARG_PRIVATE_LINK_LIBS})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  exclone_set_warnings(${target})
endfunction()

# exclone_add_test(NAME core SRCS a_test.cpp LINK_LIBS exclone::core
#                  [XVFB])
# One gtest executable per module; tests are discovered one by one so ctest
# names read "core.MeshIo.ReadsQuads". XVFB marks tests that render.
function(exclone_add_test)
  cmake_parse_arguments(ARG "XVFB" "NAME" "SRCS;LINK_LIBS;INCLUDE_DIRS" ${ARGN})
  set(target exclone_${ARG_NAME}_tests)
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK_LIBS} exclone_test_support
                                          GTest::gtest GTest::gtest_main)
  target_include_directories(${target} PRIVATE ${ARG_INCLUDE_DIRS})
  exclone_set_warnings(${target})
  if(ARG_XVFB)
    # Debian's VTK renders only through X: run (and list) the tests under a
    # throwaway X server when xvfb-run exists; the tests skip themselves
    # when no display can be opened.
    find_program(EXCLONE_XVFB_RUN xvfb-run)
    if(EXCLONE_XVFB_RUN)
      set_target_properties(${target} PROPERTIES CROSSCOMPILING_EMULATOR
        "${PROJECT_SOURCE_DIR}/cmake/run_under_xvfb.sh")
    endif()
  endif()
  gtest_discover_tests(${target}
    TEST_PREFIX "${ARG_NAME}."
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "EXCLONE_SHARED_DATA=${EXCLONE_SHARED_DATA}"
               LABELS "${ARG_NAME}")
endfunction()
