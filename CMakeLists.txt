cmake_minimum_required(VERSION 3.16)
# VTK's CMake config needs the C language enabled.
project(exclone VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(EXCLONE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(EXCLONE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(EXCLONE_WITH_VTK "Build the VTK viewer (optional)" ON)
option(EXCLONE_WITH_OPENCV "Build video capture with OpenCV (optional)" ON)
option(EXCLONE_WERROR "Treat warnings in our code as errors" OFF)
set(EXCLONE_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined")
option(EXCLONE_BUILD_FUZZERS
       "Build the libFuzzer targets in fuzz/ (clang only; instruments all code)"
       OFF)
set(EXCLONE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real test data (../shared/data); tests skip without it")

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(ExcloneHelpers)

if(EXCLONE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "EXCLONE_BUILD_FUZZERS needs clang "
                        "(cmake -DCMAKE_CXX_COMPILER=clang++ ...)")
  endif()
  # Coverage instrumentation and ASan for every target of this (separate)
  # build tree, so the fuzzers see inside the libraries.
  add_compile_options(-fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
endif()
if(EXCLONE_SANITIZE)
  add_compile_options(-fsanitize=${EXCLONE_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${EXCLONE_SANITIZE})
endif()

# ---- required dependencies --------------------------------------------------
if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
endif()
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# ---- optional dependencies --------------------------------------------------
set(EXCLONE_HAVE_VTK OFF)
if(EXCLONE_WITH_VTK)
  find_package(VTK 9 QUIET COMPONENTS
    CommonCore CommonDataModel CommonColor FiltersSources FiltersCore
    RenderingCore RenderingOpenGL2 RenderingFreeType RenderingAnnotation
    InteractionStyle InteractionWidgets IOImage RenderingLabel)
  if(VTK_FOUND)
    set(EXCLONE_HAVE_VTK ON)
  else()
    message(WARNING "VTK 9 not found: the viewer is switched off "
                    "(apt-get install libvtk9-dev)")
  endif()
endif()
set(EXCLONE_HAVE_OPENCV OFF)
if(EXCLONE_WITH_OPENCV)
  find_package(OpenCV 4 QUIET COMPONENTS core imgproc video videoio calib3d
                                         features2d objdetect)
  if(OpenCV_FOUND)
    set(EXCLONE_HAVE_OPENCV ON)
  else()
    message(WARNING "OpenCV 4 not found: video capture is switched off "
                    "(apt-get install libopencv-dev)")
  endif()
endif()

if(EXCLONE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# ---- modules (dependency order) ---------------------------------------------
add_subdirectory(core)
add_subdirectory(synth)
add_subdirectory(controls)
add_subdirectory(interchange)
add_subdirectory(capture)
if(EXCLONE_HAVE_VTK)
  add_subdirectory(viewer)
endif()
add_subdirectory(apps)
if(EXCLONE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(EXCLONE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(EXCLONE_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(benchmarks)
  else()
    message(WARNING "Google Benchmark not found: benchmarks are switched off")
  endif()
endif()

# ---- configure summary ------------------------------------------------------
message(STATUS "")
message(STATUS "exclone ${PROJECT_VERSION} configuration")
message(STATUS "  build type        : ${CMAKE_BUILD_TYPE}")
message(STATUS "  core/synth/capture: ON (Eigen ${Eigen3_VERSION})")
message(STATUS "  clone             : ON")
message(STATUS "  controls          : ON")
message(STATUS "  interchange       : Assimp import ${EXCLONE_HAVE_ASSIMP}, glTF export ${EXCLONE_HAVE_TINYGLTF}")
message(STATUS "  solve             : ON (Ceres ${Ceres_VERSION})")
message(STATUS "  viewer (VTK)      : ${EXCLONE_HAVE_VTK}")
message(STATUS "  video (OpenCV)    : ${EXCLONE_HAVE_OPENCV}")
message(STATUS "  tests             : ${EXCLONE_BUILD_TESTS}")
message(STATUS "  benchmarks        : ${benchmark_FOUND}")
message(STATUS "  sanitizers        : ${EXCLONE_SANITIZE}")
message(STATUS "  shared data       : ${EXCLONE_SHARED_DATA}")
message(STATUS "")
