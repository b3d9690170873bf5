# exclone::capture_video — marker and face-landmark tracking in video,
# writing recordings through exclone::capture (C3D/TRC/CSV),
# camera calibration files and triangulation. OpenCV (and dlib, when found)
# stay private: public headers take paths and return exclone types.
set(EXCLONE_VIDEO_SRCS
  src/assignment.cpp
  src/blob_detector.cpp
  src/camera.cpp
  src/face_landmarks.cpp
  src/marker_tracker.cpp
  src/marker_tracking.cpp
  src/synthetic_video.cpp
  src/track_session.cpp
  src/triangulation.cpp
  src/video_io.cpp
  src/video_source.cpp
)

# dlib is optional: markerless tracking is switched off without it.
set(EXCLONE_HAVE_DLIB OFF)
set(EXCLONE_DLIB_TARGET "")
if(EXCLONE_WITH_DLIB)
  find_package(dlib CONFIG QUIET)
endif()
if(NOT EXCLONE_WITH_DLIB)
  message(STATUS "EXCLONE_WITH_DLIB=OFF: markerless face tracking is off")
elseif(TARGET dlib::dlib)
  set(EXCLONE_HAVE_DLIB ON)
  set(EXCLONE_DLIB_TARGET dlib::dlib)
else()
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(EXCLONE_DLIB QUIET IMPORTED_TARGET dlib-1)
    if(EXCLONE_DLIB_FOUND)
      set(EXCLONE_HAVE_DLIB ON)
      set(EXCLONE_DLIB_TARGET PkgConfig::EXCLONE_DLIB)
    endif()
  endif()
  if(NOT EXCLONE_HAVE_DLIB)
    find_library(EXCLONE_DLIB_LIBRARY dlib)
    find_path(EXCLONE_DLIB_INCLUDE_DIR dlib/image_processing.h)
    if(EXCLONE_DLIB_LIBRARY AND EXCLONE_DLIB_INCLUDE_DIR)
      add_library(exclone_dlib_imported UNKNOWN IMPORTED)
      set_target_properties(exclone_dlib_imported PROPERTIES
        IMPORTED_LOCATION ${EXCLONE_DLIB_LIBRARY}
        INTERFACE_INCLUDE_DIRECTORIES ${EXCLONE_DLIB_INCLUDE_DIR})
      set(EXCLONE_HAVE_DLIB ON)
      set(EXCLONE_DLIB_TARGET exclone_dlib_imported)
    endif()
  endif()
endif()
if(EXCLONE_WITH_DLIB AND NOT EXCLONE_HAVE_DLIB)
  message(STATUS "dlib not found: markerless face tracking is switched off "
                 "(apt-get install libdlib-dev libdlib-data)")
endif()
set(EXCLONE_HAVE_DLIB ${EXCLONE_HAVE_DLIB} PARENT_SCOPE)

exclone_add_library(NAME capture_video
  SRCS ${EXCLONE_VIDEO_SRCS}
  PUBLIC_LINK_LIBS exclone::core exclone::capture
  PRIVATE_LINK_LIBS
    opencv_core opencv_imgproc opencv_video opencv_videoio opencv_calib3d
    opencv_objdetect nlohmann_json::nlohmann_json ${EXCLONE_DLIB_TARGET}
)
if(EXCLONE_HAVE_DLIB)
  target_compile_definitions(exclone_capture_video PRIVATE EXCLONE_HAVE_DLIB=1)
endif()
target_include_directories(exclone_capture_video SYSTEM PRIVATE
  ${OpenCV_INCLUDE_DIRS})
